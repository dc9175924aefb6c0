"""Display decimation keeps every extreme and every gap, and bounds the point count."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mares_logs.report import decimate


def test_minmax_keeps_a_single_sample_spike_and_bounds_points():
    t = np.arange(0.0, 3600.0, 0.02)  # 1 h at 50 Hz
    y = np.sin(t / 30.0)
    y[123_457] = 25.0
    y[7] = -9.0
    tt, yy = decimate.minmax(t, y, max_points=4000)
    assert tt.size <= 4002
    assert np.nanmax(yy) == 25.0 and np.nanmin(yy) == -9.0
    assert tt[np.nanargmax(yy)] == t[123_457]
    assert np.all(np.diff(tt) > 0)


def test_gaps_break_the_line():
    t = np.concatenate([np.arange(0, 10, 0.1), np.arange(20, 30, 0.1)])
    y = np.ones_like(t)
    tt, yy = decimate.minmax(t, y, max_points=4000)
    nan_at = np.flatnonzero(np.isnan(yy))
    assert nan_at.size == 1 and 10 <= tt[nan_at[0]] <= 20
    assert decimate.gap_breaks(t).tolist() == [100]


def test_short_signal_returned_whole():
    t = np.linspace(0, 1, 50)
    y = np.cos(t)
    tt, yy = decimate.minmax(t, y, max_points=4000)
    assert np.array_equal(tt, t) and np.array_equal(yy, y)


@settings(max_examples=40, deadline=None)
@given(n=st.integers(10, 20_000), points=st.integers(4, 500), seed=st.integers(0, 10_000))
def test_envelope_is_never_narrower_than_the_data(n, points, seed):
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.5, 1.5, n))
    mid = rng.normal(size=n)
    half = rng.uniform(0, 1, n)
    tt, lo, hi = decimate.envelope(t, mid - half, mid + half, max_points=points)
    assert np.nanmin(lo) <= np.min(mid - half) and np.nanmax(hi) >= np.max(mid + half)
    if tt.size == t.size:  # short enough: returned whole
        return
    # bucket pairs (start, end) carry one bound each; every sample lies in a pair that contains it
    covered = np.zeros(n, dtype=bool)
    i = 0
    while i < tt.size - 1:
        if np.isnan(lo[i]):
            i += 1
            continue
        inside = (t >= tt[i]) & (t <= tt[i + 1])
        assert np.all(mid[inside] - half[inside] >= lo[i]) and np.all(mid[inside] + half[inside] <= hi[i])
        covered |= inside
        i += 2
    assert covered.all()


def test_steps_keep_changes_only():
    t = np.arange(6.0)
    m = np.array(["normal", "normal", "bow_only", "bow_only", "normal", "normal"], dtype=object)
    tt, mm = decimate.steps(t, m)
    assert tt.tolist() == [0, 2, 4, 5] and mm.tolist() == ["normal", "bow_only", "normal", "normal"]


def test_gaps_are_judged_on_the_series_own_typical_step_on_a_multi_rate_axis():
    """A trace on the union of five 10 Hz sensors sampled a few µs apart (ArduSub DataFlash): the
    median step is µs, so every 0.1 s step looked like a gap and the line drew nothing. The
    time-weighted typical step is 0.1 s: no gap; a real 3 s hole still is one."""
    base = np.arange(0.0, 60.0, 0.1)
    t = np.sort(np.concatenate([base + k * 1e-5 for k in range(5)]))
    assert np.median(np.diff(t)) < 1e-4
    assert decimate.typical_step(t) == pytest.approx(0.1, abs=1e-4)
    assert decimate.gap_breaks(t).size == 0
    holed = t[(t < 20.0) | (t > 23.0)]
    br = decimate.gap_breaks(holed)
    assert br.size == 1 and holed[br[0] - 1] < 20.0 < 23.0 < holed[br[0]]
    tt, yy = decimate.minmax(t, np.sin(t))  # drawn: no NaN separator inside the run
    assert np.isfinite(yy).all() and tt.size == t.size
    # regular sampling: the typical step is the median step
    reg = np.arange(0.0, 10.0, 0.02)
    assert decimate.typical_step(reg) == pytest.approx(np.median(np.diff(reg)))
