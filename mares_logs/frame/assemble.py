"""Build a :class:`Frame` from multi-rate signals, resolving time problems and counting them.

Every ingester ends here, so time handling is the same for all formats:

* samples with a non-finite time are dropped and counted;
* samples whose time disagrees with their neighbours in file order (a flipped time bit, a
  stray clock value: :func:`time_outliers`) are dropped and counted (``outlier_times``),
  instead of stretching the time base to days or failing the t_s bounds;
* a signal whose time goes backwards is put in time order (stable) and the backwards
  steps are counted;
* repeated timestamps within one signal keep the last sample, and the discarded ones
  are counted;
* the frame's rows are the union of all signals' sample times; a signal is NaN where
  it was not sampled (no forward fill, no resampling).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..errors import ConfigError, InputError
from .columns import COLUMN_BY_NAME, STRING_COLUMNS
from .core import Frame, FrameMeta, Provenance
from .table import Event, FrameTable
from .validate import validate

if TYPE_CHECKING:
    import pandas as pd


@dataclass
class Signal:
    """One column's samples on the log's clock (seconds, any origin)."""

    column: str
    t: np.ndarray
    values: np.ndarray
    provenance: Provenance | None = None
    #: samples already dropped by :func:`drop_time_outliers` (None: not checked yet)
    time_outliers: int | None = None


#: robust time-base check: a sample is an outlier when its time is further than
#: max(OUTLIER_MIN_S, OUTLIER_STEPS x the median step) from the median of the 2k+1 samples
#: around it in file order (k = OUTLIER_HALF_WINDOW): a single bad timestamp (or a few in a
#: row) is dropped, a real gap (every later sample agrees with its neighbours) is kept
OUTLIER_HALF_WINDOW = 3
OUTLIER_MIN_S = 5.0
OUTLIER_STEPS = 50.0
_CHUNK = 1 << 18


def time_outliers(t: np.ndarray) -> np.ndarray | None:
    """Mask of samples whose time is far from the running median of its file-order
    neighbours (None when there are too few samples to judge or none is an outlier)."""
    from numpy.lib.stride_tricks import sliding_window_view

    t = np.asarray(t, dtype=float)
    k = OUTLIER_HALF_WINDOW
    fin = np.isfinite(t)
    tf = t[fin] if not fin.all() else t
    if tf.size < 2 * k + 2:
        return None
    d = np.abs(np.diff(tf))
    d = d[d > 0]
    if not d.size:
        return None
    tol = max(OUTLIER_MIN_S, OUTLIER_STEPS * float(np.median(d)))
    pad = np.pad(tf, k, mode="reflect")
    bad = np.zeros(tf.size, dtype=bool)
    if (tf[1:] >= tf[:-1]).all():
        # time never goes back (the usual log): inside, each window is sorted already and its
        # median is the sample itself, so only the 2k samples whose windows hold reflected
        # padding can be outliers; the same answer as the loop below, without 2k+1 copies
        edge = np.r_[0:k, tf.size - k:tf.size]
        med = np.median(sliding_window_view(pad, 2 * k + 1)[edge], axis=1)
        bad[edge] = np.abs(tf[edge] - med) > tol
        return bad if bad.any() else None
    for a in range(0, tf.size, _CHUNK):
        n = min(_CHUNK, tf.size - a)
        med = np.median(sliding_window_view(pad[a:a + n + 2 * k], 2 * k + 1), axis=1)
        bad[a:a + n] = np.abs(tf[a:a + n] - med) > tol
    if not bad.any():
        return None
    if fin.all():
        return bad
    out = np.zeros(t.size, dtype=bool)
    out[np.flatnonzero(fin)[bad]] = True
    return out


def drop_time_outliers(signals: Iterable[Signal]) -> list[Signal]:
    """Each signal without its time outliers (counted in ``Signal.time_outliers``);
    signals sharing one time array keep sharing one (filtered) array."""
    masks: dict[int, np.ndarray | None] = {}
    times: dict[int, np.ndarray] = {}
    out = []
    for s in signals:
        if s.time_outliers is not None:
            out.append(s)
            continue
        key = id(s.t)
        if key not in masks:
            masks[key] = time_outliers(s.t)
        m = masks[key]
        if m is None:
            out.append(Signal(s.column, s.t, s.values, s.provenance, time_outliers=0))
            continue
        if key not in times:
            times[key] = np.asarray(s.t)[~m]
        out.append(Signal(s.column, times[key], np.asarray(s.values)[~m], s.provenance,
                          time_outliers=int(m.sum())))
    return out


def _natural(name: str) -> list:
    """thrust_m2_n before thrust_m10_n."""
    import re

    return [int(p) if p.isdigit() else p for p in re.split(r"(\d+)", name)]


@dataclass
class TimeReport:
    """What :func:`assemble` changed in one signal's timing."""

    samples_in: int = 0
    samples_out: int = 0
    nonfinite_time: int = 0
    outlier_times: int = 0
    backwards_steps: int = 0
    duplicate_times: int = 0
    nan_values: int = 0

    def to_dict(self) -> dict[str, int]:
        return dict(self.__dict__)


@dataclass
class AssemblyReport:
    per_column: dict[str, TimeReport] = field(default_factory=dict)

    def totals(self) -> dict[str, int]:
        out = {"nonfinite_time": 0, "outlier_times": 0, "backwards_steps": 0, "duplicate_times": 0}
        for r in self.per_column.values():
            for k in out:
                out[k] += getattr(r, k)
        return out


@dataclass
class _CleanTime:
    """How one time array is cleaned: the kept times, which samples they are (None: all, in
    order) and what was changed. Signals of one table share their time array (16 per-motor
    columns of SERVO_OUTPUT_RAW), so this is worked out once per array."""

    t: np.ndarray
    index: np.ndarray | None
    nonfinite_time: int = 0
    backwards_steps: int = 0
    duplicate_times: int = 0


def _clean_time(t_in: np.ndarray) -> _CleanTime:
    t = np.asarray(t_in, dtype=float)
    idx = None
    out = _CleanTime(t, None)
    finite = np.isfinite(t)
    if not finite.all():
        out.nonfinite_time = int((~finite).sum())
        idx = np.flatnonzero(finite)
        t = t[idx]
    if t.size > 1:
        back = int((t[1:] < t[:-1]).sum())
        if back:
            out.backwards_steps = back
            order = np.argsort(t, kind="stable")
            idx = order if idx is None else idx[order]
            t = t[order]
        # keep the last sample of each run of equal times
        keep = np.ones(t.size, dtype=bool)
        keep[:-1] = t[1:] != t[:-1]
        if not keep.all():
            out.duplicate_times = int((~keep).sum())
            idx = np.flatnonzero(keep) if idx is None else idx[keep]
            t = t[keep]
    out.t, out.index = t, idx
    return out


def _clean(sig: Signal, cache: dict[int, _CleanTime]) -> tuple[np.ndarray, np.ndarray, TimeReport]:
    ct = cache.get(id(sig.t))
    if ct is None:
        ct = cache[id(sig.t)] = _clean_time(sig.t)
    v = np.asarray(sig.values)
    if np.shape(sig.t)[:1] != v.shape[:1]:
        raise InputError(f"signal '{sig.column}': {np.size(sig.t)} times but {len(v)} values")
    if ct.index is not None:
        v = v[ct.index]
    rep = TimeReport(samples_in=int(np.size(sig.t)) + int(sig.time_outliers or 0),
                     outlier_times=int(sig.time_outliers or 0), nonfinite_time=ct.nonfinite_time,
                     backwards_steps=ct.backwards_steps, duplicate_times=ct.duplicate_times)
    if v.dtype.kind == "f":
        rep.nan_values = int(np.isnan(v).sum())
    rep.samples_out = int(ct.t.size)
    return ct.t, v, rep


def assemble_table(
    signals: Iterable[Signal],
    *,
    t0: float | None = None,
    events: Sequence[Event] = (),
    meta: FrameMeta | None = None,
    start_time_is_unix: bool = False,
) -> tuple[FrameTable, AssemblyReport]:
    """Merge signals into one frame's columns (not validated; no pandas).

    ``t0`` is the clock value that becomes ``t_s = 0`` (default: the earliest sample).
    When ``start_time_is_unix`` the clock is Unix time and ``t0`` is recorded as the
    frame's absolute start time. ``events`` (t_s, kind, text, source) must carry the same
    clock in ``t_s``.
    """
    cleaned: list[tuple[str, np.ndarray, np.ndarray]] = []
    report = AssemblyReport()
    provenance: dict[str, Provenance] = dict(meta.provenance) if meta else {}
    seen: set[str] = set()
    rates: dict[int, float | None] = {}  # per distinct time array (columns of one table share it)
    clean_times: dict[int, _CleanTime] = {}
    signals = drop_time_outliers(signals)  # (a list: the ids of its time arrays stay valid below)
    for sig in signals:
        if sig.column in seen:
            raise ConfigError(f"two sources map to column '{sig.column}'")
        seen.add(sig.column)
        t, v, rep = _clean(sig, clean_times)
        report.per_column[sig.column] = rep
        cleaned.append((sig.column, t, v))
        if sig.provenance is not None:
            rate = rates.get(id(t), False)
            if rate is False:
                rate = None
                if t.size > 1:
                    dt = float(np.median(np.diff(t)))
                    rate = round(1.0 / dt, 3) if dt > 0 else None
                rates[id(t)] = rate
            p = sig.provenance
            provenance[sig.column] = Provenance(p.source, p.field, rate, p.transform)
    # signals of one table share their time array (e.g. 16 per-motor columns): each
    # distinct array once, for the grid and for the sample positions in it
    distinct = {id(t): t for _, t, _ in cleaned if t.size}
    times: Sequence[np.ndarray] = list(distinct.values())
    if not times:
        raise InputError("no samples to build a frame from")
    grid = np.unique(np.concatenate(times))
    positions: dict[int, np.ndarray] = {}
    if t0 is None:
        t0 = float(grid[0])
    kinds = {"t_s": "f"}
    for name, _, v in cleaned:
        kinds[name] = "O" if name in STRING_COLUMNS or v.dtype.kind in "OUS" else "f"
    # keep declaration order for declared columns; family members (thrust_m1_n...) in
    # name order, then extensions
    ordered = [c for c in COLUMN_BY_NAME if c in kinds]
    ordered += sorted((c for c in kinds if c in COLUMN_BY_NAME and c not in ordered), key=_natural)
    ordered += [c for c in kinds if c not in COLUMN_BY_NAME]
    # every float column in one block, filled in place: pandas would otherwise copy the
    # columns into such a block (a frame with per-motor columns is mostly this block)
    floats = [c for c in ordered if kinds[c] == "f"]
    row = {c: i for i, c in enumerate(floats)}
    block = np.full((len(floats), grid.size), np.nan)
    block[row["t_s"]] = grid - t0
    texts: dict[str, np.ndarray] = {}
    for name, t, v in cleaned:
        idx = positions.get(id(t))
        if idx is None:  # (a table sampled at every grid time needs no search)
            idx = positions[id(t)] = slice(None) if t.size == grid.size else np.searchsorted(grid, t)
        if kinds[name] == "O":
            out = np.full(grid.size, None, dtype=object)
            out[idx] = v
            texts[name] = out
        else:
            block[row[name], idx] = v
    # the grid may start before t0 if a caller gave a later t0; drop negative times (counted)
    before = block[row["t_s"]] < 0
    if before.any():
        block = block[:, ~before]
        texts = {k: v[~before] for k, v in texts.items()}
    # in time order, stable, an event without a valid time last (as pandas sorts NaN)
    ev = sorted(((float(e[0]) - t0, *e[1:]) for e in events),
                key=lambda e: (math.isnan(e[0]), 0.0 if math.isnan(e[0]) else e[0]))
    base = meta or FrameMeta()
    ingest_report = dict(base.ingest_report)
    ingest_report["time"] = {k: r.to_dict() for k, r in report.per_column.items()}
    ingest_report["time_totals"] = report.totals()
    if before.any():
        ingest_report["rows_before_start"] = int(before.sum())
    table = FrameTable(
        names=tuple(ordered), floats=tuple(floats), block=block, texts=texts, events=tuple(ev),
        meta=FrameMeta(
            start_time_unix_s=t0 if start_time_is_unix else base.start_time_unix_s,
            source_path=base.source_path,
            source_format=base.source_format,
            mapping=base.mapping,
            vehicle=base.vehicle,
            provenance=provenance,
            ingest_report=ingest_report,
            extra=base.extra,
        ),
    )
    return table, report


def event_tuples(events) -> list[Event]:
    """(t_s, kind, text, source) of an events DataFrame (source "" where it has none)."""
    if events is None or not len(events):
        return []
    n = len(events)
    source = events["source"].tolist() if "source" in events else [""] * n
    return list(zip(events["t_s"].astype(float).tolist(), events["kind"].tolist(), events["text"].tolist(),
                    source))


def assemble(
    signals: Iterable[Signal],
    *,
    t0: float | None = None,
    events: pd.DataFrame | None = None,
    meta: FrameMeta | None = None,
    start_time_is_unix: bool = False,
    check: bool = True,
) -> tuple[Frame, AssemblyReport]:
    """Merge signals into one validated frame (:func:`assemble_table`, then the pandas
    :class:`Frame`); ``events`` a DataFrame with columns t_s, kind, text, source."""
    table, report = assemble_table(signals, t0=t0, events=event_tuples(events), meta=meta,
                                   start_time_is_unix=start_time_is_unix)
    frame = table.to_frame()
    if check:
        validate(frame)
    return frame, report
