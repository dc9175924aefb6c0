"""Validation of a :class:`Frame` against the column declaration."""

from __future__ import annotations

import numpy as np

from ..errors import FrameValidationError
from .columns import COLUMN_BY_NAME, EVENT_KINDS, REQUIRED
from .core import EXTENSION_PREFIX, Frame


def problems(frame: Frame) -> list[str]:
    """Every violation of the declaration, as human-readable strings (empty if valid)."""
    out: list[str] = []
    data = frame.data
    where = frame.meta.source_path or "frame"
    for name in REQUIRED:
        if name not in data.columns:
            out.append(f"missing required column '{name}'")
        elif name != "t_s" and not data[name].notna().any():
            out.append(f"required column '{name}' has no samples")
    for name in data.columns:
        if name not in COLUMN_BY_NAME and not name.startswith(EXTENSION_PREFIX):
            out.append(f"unknown column '{name}' (declare it in frame/columns.py or prefix it "
                       f"'{EXTENSION_PREFIX}')")
    if "t_s" in data.columns:
        t = data["t_s"].to_numpy()
        if t.dtype != np.float64:
            out.append(f"t_s must be float64, is {t.dtype}")
        t = t.astype(float, copy=False)
        if not np.all(np.isfinite(t)):
            out.append(f"t_s has {int(np.sum(~np.isfinite(t)))} non-finite values")
        elif t.size > 1:
            d = np.diff(t)
            bad = np.flatnonzero(d <= 0)
            if bad.size:
                i = int(bad[0])
                out.append(f"t_s not strictly increasing: {bad.size} steps, first at row {i + 1} "
                           f"(t={t[i]:.6f} s then {t[i + 1]:.6f} s)")
    for name in data.columns:
        col = COLUMN_BY_NAME.get(name)
        if col is None:
            continue
        series = data[name]
        if col.dtype == "float64":
            if series.dtype.kind != "f":
                out.append(f"column '{name}' must be float64, is {series.dtype}")
                continue
            values = series.to_numpy(dtype=float)
            inf = np.isinf(values)
            if inf.any():
                out.append(f"column '{name}' has {int(inf.sum())} infinite values")
            if col.bounds is not None:
                lo, hi = col.bounds
                finite = np.isfinite(values)
                outside = finite & ((values < lo) | (values > hi))
                if outside.any():
                    i = int(np.flatnonzero(outside)[0])
                    t_at = float(data["t_s"].iloc[i]) if "t_s" in data else float("nan")
                    out.append(f"column '{name}' [{col.unit}] has {int(outside.sum())} values outside "
                               f"physical bounds [{lo}, {hi}], first {values[i]:.6g} at t={t_at:.3f} s")
        else:
            if col.allowed is not None:
                present = series.dropna().unique()  # a few distinct values in 10^5 rows
                bad_values = sorted({str(v) for v in present} - set(col.allowed))
                if bad_values:
                    out.append(f"column '{name}' has values {bad_values[:5]} not in {list(col.allowed)}")
    ev = frame.events
    if len(ev):
        for c in ("t_s", "kind", "text"):
            if c not in ev.columns:
                out.append(f"events table lacks column '{c}'")
        if "kind" in ev.columns:
            bad_kinds = sorted(set(ev["kind"].astype(str)) - set(EVENT_KINDS))
            if bad_kinds:
                out.append(f"events have unknown kinds {bad_kinds}")
    return [f"{where}: {p}" for p in out]


def validate(frame: Frame) -> Frame:
    """Raise :class:`FrameValidationError` listing every problem; return the frame if valid."""
    found = problems(frame)
    if found:
        more = f" (and {len(found) - 1} more)" if len(found) > 1 else ""
        raise FrameValidationError(found[0] + more, found)
    return frame
