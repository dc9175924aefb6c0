"""Filter-consistency bounds that fit long logs (issue 15): the χ² bounds of the mean NIS/dof use
Σ dof / τ degrees of freedom, τ the batch-means autocorrelation time of the NIS series, and a
ratio below them reads "conservative", not "NOT consistent"."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mares_logs.estimation import load_analysis_config
from mares_logs.estimation.fdi import format_summary, run_fdi
from mares_logs.estimation.measures import autocorrelation_time, chi2_ppf, nis_summary
from mares_logs.ingest import load_input
from mares_logs.vehicle import load_vehicle

SAMPLES = Path(__file__).resolve().parents[1] / "sample_logs"


def test_batch_means_recover_a_known_autocorrelation_time():
    """Independent χ²(2) NIS, each value held for k updates: the variance of their sum is k times
    that of k·n independent values, so τ ≈ k; independent values give τ ≈ 1."""
    rng = np.random.default_rng(3)
    for k in (1, 10):
        n = 40_000 // k
        nis = np.repeat(rng.chisquare(2, n), k)
        t = np.arange(nis.size) * 0.02
        tau = autocorrelation_time(t, nis, np.full(nis.size, 2.0), batch_s=40.0)
        assert tau == pytest.approx(k, rel=0.25), (k, tau)
    # and the bounds widen accordingly: χ²(Σdof/τ) instead of χ²(Σdof)
    s1 = nis_summary(nis, np.full(nis.size, 2), t=t, batch_s=40.0)
    s0 = nis_summary(nis, np.full(nis.size, 2))
    assert s0.autocorrelation_time == 1.0 and s1.autocorrelation_time > 5
    d = 2 * nis.size / s1.autocorrelation_time
    assert s1.lower == pytest.approx(float(chi2_ppf(0.005, d) / d))
    assert s1.lower < s0.lower < 1 < s0.upper < s1.upper


@pytest.fixture(scope="module")
def healthy_hour():
    """A simulated healthy hour at 50 Hz (the 1-hour benchmark's mission, no fault)."""
    from mares_logs.sim import mission_from_dict, simulate

    d = 3600.0
    m = mission_from_dict({"name": "hour", "duration_s": d, "seed": 1,
                           "reference": {"t_s": [0.0, 30.0, d / 2, d / 2 + 30], "depth_m": [0.1, 3.0, 3.0, 5.0],
                                         "surge_mps": [0.0, 0.8, 0.8, 0.8]}})
    return simulate(m).frame


def test_a_healthy_hour_is_not_called_inconsistent(healthy_hour):
    res = run_fdi(healthy_hour, load_vehicle(), load_analysis_config())
    n = res.nis
    assert res.verdict.kind == "no_fault"
    assert n.updates > 100_000 and n.autocorrelation_time >= 1.0
    # innovations slightly smaller than the filter expects (its process noise lets γ and the biases
    # move): with ~500 000 dof that was "NOT consistent"; it is conservative, not a model error
    assert n.ratio < 1.0 and n.state in ("consistent", "conservative"), (n.ratio, n.lower, n.upper)
    assert "NOT consistent" not in format_summary(res)
    assert res.verdict.model_fit.autocorrelation_time == res.model_fit.autocorrelation_time


def test_a_faulty_log_is_still_not_consistent():
    """bow_fault_hover (bow reversed at 60 s, the vehicle pitched over): over the whole log the
    innovations are far larger than the filter expects, autocorrelation or not."""
    res = run_fdi(load_input(SAMPLES / "bow_fault_hover.mcap"), load_vehicle(), load_analysis_config())
    n = res.nis
    assert res.verdict.kind == "fault"
    assert n.autocorrelation_time > 1.0 and n.state == "overconfident" and n.ratio > n.upper
    assert "NOT consistent" in format_summary(res)
