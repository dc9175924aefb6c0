"""Validation of a :class:`Frame` against the column declaration."""

from __future__ import annotations

import numpy as np

from ..errors import FrameValidationError
from .columns import COLUMN_BY_NAME, EVENT_KINDS, REQUIRED
from .core import EXTENSION_PREFIX, Frame
from .table import EVENT_FIELDS, FrameTable


def _present(values: np.ndarray) -> np.ndarray:
    """Sampled entries: not NaN (floats), not None / NaN / pandas NA (text)."""
    if values.dtype.kind == "f":
        return ~np.isnan(values)
    if values.dtype.kind != "O":
        return np.ones(values.shape, dtype=bool)
    if set(map(type, values.tolist())) <= {str, type(None)}:  # what assembly makes: one C pass
        return np.not_equal(values, None)
    return np.fromiter((v is not None and not (isinstance(v, float) and v != v)
                        and type(v).__name__ not in ("NAType", "NaTType") for v in values),
                       dtype=bool, count=values.size)


class _Columns:
    """What validation reads of a :class:`Frame` or a :class:`FrameTable`: column names,
    each column as an array with its dtype, the events' columns and kinds."""

    def __init__(self, frame: Frame | FrameTable):
        self.names = frame.column_names
        self.values = frame.column
        if isinstance(frame, FrameTable):
            self.dtypes = {n: frame.column(n).dtype for n in self.names}
            self.event_columns = set(EVENT_FIELDS) if frame.events else set()
            self.event_kinds = {str(e[1]) for e in frame.events}
        else:  # pandas' own dtypes: an extension dtype is named as such
            self.dtypes = {n: frame.data[n].dtype for n in self.names}
            ev = frame.events
            self.event_columns = set(ev.columns) if len(ev) else set()
            self.event_kinds = set(ev["kind"].astype(str)) if len(ev) and "kind" in ev.columns else set()
        self.has_events = bool(self.event_columns)


def problems(frame: Frame | FrameTable) -> list[str]:
    """Every violation of the declaration, as human-readable strings (empty if valid)."""
    out: list[str] = []
    cols = _Columns(frame)
    names = set(cols.names)
    where = frame.meta.source_path or "frame"
    for name in REQUIRED:
        if name not in names:
            out.append(f"missing required column '{name}'")
        elif name != "t_s" and not _present(cols.values(name)).any():
            out.append(f"required column '{name}' has no samples")
    for name in cols.names:
        if name not in COLUMN_BY_NAME and not name.startswith(EXTENSION_PREFIX):
            out.append(f"unknown column '{name}' (declare it in frame/columns.py or prefix it "
                       f"'{EXTENSION_PREFIX}')")
    t_all = None
    if "t_s" in names:
        t = cols.values("t_s")
        if t.dtype != np.float64:
            out.append(f"t_s must be float64, is {t.dtype}")
        t = t_all = t.astype(float, copy=False)
        if not np.all(np.isfinite(t)):
            out.append(f"t_s has {int(np.sum(~np.isfinite(t)))} non-finite values")
        elif t.size > 1:
            d = np.diff(t)
            bad = np.flatnonzero(d <= 0)
            if bad.size:
                i = int(bad[0])
                out.append(f"t_s not strictly increasing: {bad.size} steps, first at row {i + 1} "
                           f"(t={t[i]:.6f} s then {t[i + 1]:.6f} s)")
    for name in cols.names:
        col = COLUMN_BY_NAME.get(name)
        if col is None:
            continue
        if col.dtype == "float64":
            if cols.dtypes[name].kind != "f":
                out.append(f"column '{name}' must be float64, is {cols.dtypes[name]}")
                continue
            values = cols.values(name).astype(float, copy=False)
            inf = np.isinf(values)
            if inf.any():
                out.append(f"column '{name}' has {int(inf.sum())} infinite values")
            if col.bounds is not None:
                lo, hi = col.bounds
                finite = np.isfinite(values)
                outside = finite & ((values < lo) | (values > hi))
                if outside.any():
                    i = int(np.flatnonzero(outside)[0])
                    t_at = float(t_all[i]) if t_all is not None else float("nan")
                    out.append(f"column '{name}' [{col.unit}] has {int(outside.sum())} values outside "
                               f"physical bounds [{lo}, {hi}], first {values[i]:.6g} at t={t_at:.3f} s")
        else:
            if col.allowed is not None:
                values = cols.values(name)
                present = set(values[_present(values)].tolist())  # a few distinct values in 10^5 rows
                bad_values = sorted({str(v) for v in present} - set(col.allowed))
                if bad_values:
                    out.append(f"column '{name}' has values {bad_values[:5]} not in {list(col.allowed)}")
    if cols.has_events:
        for c in ("t_s", "kind", "text"):
            if c not in cols.event_columns:
                out.append(f"events table lacks column '{c}'")
        if "kind" in cols.event_columns:
            bad_kinds = sorted(cols.event_kinds - set(EVENT_KINDS))
            if bad_kinds:
                out.append(f"events have unknown kinds {bad_kinds}")
    return [f"{where}: {p}" for p in out]


def validate(frame: Frame | FrameTable) -> Frame | FrameTable:
    """Raise :class:`FrameValidationError` listing every problem; return the frame if valid."""
    found = problems(frame)
    if found:
        more = f" (and {len(found) - 1} more)" if len(found) > 1 else ""
        raise FrameValidationError(found[0] + more, found)
    return frame
