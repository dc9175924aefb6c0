"""Display-only decimation that keeps every extreme and every gap visible.

Reports draw long logs (1 h at 50 Hz is 180 000 samples per signal) with a few
thousand points per trace. Plain subsampling would hide exactly what a reader looks
for (a spike in δ, a thruster saturating), so each bucket of samples keeps its
minimum and its maximum, in time order (the "min/max" or M4-lite scheme): the drawn
envelope is the true envelope at screen resolution. Gaps in a signal (no samples for
longer than ``gap_factor`` × its typical sample interval, :func:`typical_step`) are cut with a
NaN so the line breaks instead of bridging missing data.

Each series is judged on its own sample times. The EKF's series (γ, δ, the decision statistic)
live on the trace's steps, the union of every sensor's sample times: on a multi-rate log whose
sensors sample a few µs apart (ArduSub DataFlash: five 10 Hz messages within 50 µs) the
*median* step is 42 µs and every 0.1 s step looked like a gap, so the lines broke into runs of
one or two points and drew nothing. The typical step is therefore the time-weighted median (the
step length that covers half the series' time span), which is the median for regular sampling.

Analysis code never calls this module: it is for pictures.
"""

from __future__ import annotations

import numpy as np

DEFAULT_POINTS = 4000
GAP_FACTOR = 5.0


def typical_step(t: np.ndarray) -> float:
    """The time-weighted median sample interval: the step Δ such that steps ≤ Δ cover half of the
    series' span (NaN for fewer than two distinct times)."""
    dt = np.diff(np.asarray(t, dtype=float))
    dt = np.sort(dt[dt > 0])
    if dt.size == 0:
        return float("nan")
    cum = np.cumsum(dt)
    return float(dt[np.searchsorted(cum, 0.5 * cum[-1])])


def gap_breaks(t: np.ndarray, gap_factor: float = GAP_FACTOR) -> np.ndarray:
    """Indices i where a gap lies between samples i-1 and i (Δt > gap_factor × :func:`typical_step`)."""
    t = np.asarray(t, dtype=float)
    if t.size < 3:
        return np.empty(0, dtype=int)
    step = typical_step(t)
    if not step > 0:
        return np.empty(0, dtype=int)
    return np.flatnonzero(np.diff(t) > gap_factor * step) + 1


def _minmax_segment(t: np.ndarray, y: np.ndarray, n_buckets: int) -> tuple[np.ndarray, np.ndarray]:
    n = t.size
    if n <= 2 * n_buckets:
        return t, y
    k = int(np.ceil(n / n_buckets))
    pad = (-n) % k
    yp = np.concatenate([y, np.full(pad, np.nan)]).reshape(-1, k)
    base = np.arange(yp.shape[0]) * k
    finite = np.isfinite(yp)
    any_finite = finite.any(axis=1)
    i_min = np.argmin(np.where(finite, yp, np.inf), axis=1) + base
    i_max = np.argmax(np.where(finite, yp, -np.inf), axis=1) + base
    # buckets with no finite value keep their first sample (a NaN: the line breaks there)
    i_min = np.where(any_finite, i_min, base)
    i_max = np.where(any_finite, i_max, base)
    idx = np.stack([np.minimum(i_min, i_max), np.maximum(i_min, i_max)], axis=1).ravel()
    idx = idx[np.concatenate([[True], idx[1:] != idx[:-1]])]  # min == max: keep it once
    return t[idx], y[idx]


def _segments(t: np.ndarray, gap_factor: float) -> list[slice]:
    cuts = [0, *gap_breaks(t, gap_factor).tolist(), t.size]
    return [slice(a, b) for a, b in zip(cuts[:-1], cuts[1:]) if b > a]


def minmax(t, y, max_points: int = DEFAULT_POINTS, gap_factor: float = GAP_FACTOR
           ) -> tuple[np.ndarray, np.ndarray]:
    """Decimate one signal to about ``max_points`` points, keeping per-bucket min and max.

    Returns (t, y) with NaN separators at gaps. A signal already short enough is returned
    whole (with gap separators).
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if t.size == 0:
        return t, y
    segs = _segments(t, gap_factor)
    span = float(t[-1] - t[0]) or 1.0
    total_buckets = max(1, max_points // 2)
    out_t: list[np.ndarray] = []
    out_y: list[np.ndarray] = []
    for s in segs:
        seg_span = float(t[s][-1] - t[s][0])
        nb = max(1, int(round(total_buckets * seg_span / span)))
        tt, yy = _minmax_segment(t[s], y[s], nb)
        if out_t:
            out_t.append(np.array([0.5 * (out_t[-1][-1] + tt[0])]))
            out_y.append(np.array([np.nan]))
        out_t.append(tt)
        out_y.append(yy)
    return np.concatenate(out_t), np.concatenate(out_y)


def envelope(t, lo, hi, max_points: int = DEFAULT_POINTS, gap_factor: float = GAP_FACTOR
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Decimate a band (lo ≤ hi at the same times) to a conservative step envelope.

    Each bucket contributes two points (its first and last time) carrying the bucket's
    minimum of ``lo`` and maximum of ``hi``, so the drawn band never looks narrower than
    the data. Gaps get NaN separators as in :func:`minmax`.
    """
    t = np.asarray(t, dtype=float)
    lo = np.asarray(lo, dtype=float)
    hi = np.asarray(hi, dtype=float)
    if t.size <= max_points:
        cuts = gap_breaks(t, gap_factor)
        if cuts.size == 0:
            return t, lo, hi
        tm = 0.5 * (t[cuts - 1] + t[cuts])
        return (np.insert(t, cuts, tm), np.insert(lo, cuts, np.nan), np.insert(hi, cuts, np.nan))
    span = float(t[-1] - t[0]) or 1.0
    total_buckets = max(1, max_points // 2)
    parts_t, parts_lo, parts_hi = [], [], []
    for s in _segments(t, gap_factor):
        ts, ls, hs = t[s], lo[s], hi[s]
        nb = max(1, int(round(total_buckets * float(ts[-1] - ts[0]) / span)))
        k = int(np.ceil(ts.size / nb))
        starts = np.arange(0, ts.size, k)
        ends = np.minimum(starts + k, ts.size) - 1
        with np.errstate(all="ignore"):
            bl = np.fmin.reduceat(ls, starts)
            bh = np.fmax.reduceat(hs, starts)
        tt = np.stack([ts[starts], ts[ends]], axis=1).ravel()
        if parts_t:
            parts_t.append(np.array([0.5 * (parts_t[-1][-1] + tt[0])]))
            parts_lo.append(np.array([np.nan]))
            parts_hi.append(np.array([np.nan]))
        parts_t.append(tt)
        parts_lo.append(np.repeat(bl, 2))
        parts_hi.append(np.repeat(bh, 2))
    return np.concatenate(parts_t), np.concatenate(parts_lo), np.concatenate(parts_hi)


def steps(t, labels) -> tuple[np.ndarray, np.ndarray]:
    """Keep only the samples where a categorical signal changes (and the last one)."""
    t = np.asarray(t, dtype=float)
    labels = np.asarray(labels, dtype=object)
    if t.size == 0:
        return t, labels
    keep = np.ones(t.size, dtype=bool)
    keep[1:] = labels[1:] != labels[:-1]
    keep[-1] = True
    return t[keep], labels[keep]
