"""Time-range selection of a frame (``--start``/``--end`` of every command that reads a log)."""

from __future__ import annotations

import datetime as dt

import numpy as np

from ..errors import InputError
from .core import Frame
from .table import FrameTable


def parse_time(text: str | float | None, start_time_unix_s: float | None, what: str = "time") -> float | None:
    """Seconds since the log's start (``t_s``) from a number of seconds, or from an ISO 8601
    time (``2026-01-01T00:01:30Z``; no zone means UTC) when the log has an absolute start time."""
    if text is None or text == "":
        return None
    try:
        return float(text)
    except (TypeError, ValueError):
        pass
    try:
        when = dt.datetime.fromisoformat(str(text).replace("Z", "+00:00"))
    except ValueError:
        raise InputError(f"{what} {text!r}: expected seconds since the log's start or an ISO time "
                         "(e.g. 2026-01-01T00:01:30Z)") from None
    if start_time_unix_s is None:
        raise InputError(f"{what} {text!r}: this log has no absolute time; give seconds since its start")
    if when.tzinfo is None:
        when = when.replace(tzinfo=dt.UTC)
    return when.timestamp() - float(start_time_unix_s)


def select_time(frame: Frame | FrameTable, start: str | float | None = None,
                end: str | float | None = None) -> Frame | FrameTable:
    """The rows and events with ``start <= t_s <= end`` (times kept as in the whole log); the
    range is recorded in ``meta.extra["time_range_s"]``. An empty selection is an InputError."""
    t0 = parse_time(start, frame.meta.start_time_unix_s, "--start")
    t1 = parse_time(end, frame.meta.start_time_unix_s, "--end")
    if t0 is None and t1 is None:
        return frame
    lo = -np.inf if t0 is None else t0
    hi = np.inf if t1 is None else t1
    if not lo < hi:
        raise InputError(f"--start {start} is not before --end {end}")
    t = frame.t
    keep = (t >= lo) & (t <= hi)
    if not keep.any():
        span = f"{t[0]:.1f} to {t[-1]:.1f} s" if t.size else "no samples"
        raise InputError(f"{frame.meta.source_path or 'log'}: no samples between --start and --end "
                         f"({lo:g} to {hi:g} s; the log spans {span})")
    extra = {**frame.meta.extra, "time_range_s": [None if t0 is None else float(t0),
                                                   None if t1 is None else float(t1)]}
    if isinstance(frame, FrameTable):
        et = np.array([e[0] for e in frame.events], dtype=float)
        return frame.take(keep, (et >= lo) & (et <= hi)).with_meta(extra=extra)
    data = frame.data.loc[keep].reset_index(drop=True)
    ev = frame.events
    if len(ev):
        et = ev["t_s"].to_numpy(dtype=float)
        ev = ev.loc[(et >= lo) & (et <= hi)].reset_index(drop=True)
    return Frame(data, ev, frame.meta).with_meta(extra=extra)
