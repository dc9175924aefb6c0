"""Fault measure δ (eq. 12), the two decision modes, identification, undecidable stretches."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _fdi_helpers import sim

from mares_logs.estimation import (
    DetectorConfig,
    Trace,
    detect,
    f_lambda,
    fault_measure,
    identify,
    integrate_excess,
    load_analysis_config,
    run_ekf,
)


def synthetic_trace(t, gamma, p_gamma, f_stern=None, f_bow=None, theta=None, z=None, meas_every=1):
    """A Trace with chosen γ and P_γ (the filter is not run): for detector tests."""
    N = t.size
    x = np.zeros((N, 8))
    x[:, 0] = 2.0 if z is None else z
    x[:, 1] = 0.0 if theta is None else theta
    x[:, 4:6] = gamma
    pd = np.full((N, 8), 1e-4)
    pd[:, 4], pd[:, 5] = p_gamma[:, 0, 0], p_gamma[:, 1, 1]
    inn = np.full((N, 4), np.nan)
    inn[::meas_every, :3] = 0.0
    fs = np.full(N, 3.0) if f_stern is None else f_stern
    fb = np.full(N, 3.0) if f_bow is None else f_bow
    return Trace(t=t, state_names=("z_m", "theta_rad", "w_mps", "q_rad_s", "gamma_stern", "gamma_bow",
                                   "bias_heave_n", "bias_pitch_nm"),
                 x=x, p_diag=pd, p_gamma=p_gamma, meas_names=("depth_m", "pitch_rad", "pitch_rate_rad_s",
                                                              "heave_mps"),
                 innovation=inn, innovation_var=inn.copy(), nis=np.zeros(N), nis_dof=np.full(N, 3),
                 f_stern_cmd_n=fs, f_bow_cmd_n=fb, surge_mps=np.zeros(N),
                 config={"vehicle": {"thrusters": [{"name": n, "max_forward_n": 15.0, "max_reverse_n": 15.0}
                                                     for n in ("stern", "bow")]}})


def step_gamma(t, t_fault, thruster=1, size=1.0, sd=0.1):
    g = np.zeros((t.size, 2))
    g[t >= t_fault, thruster] = size
    pg = np.zeros((t.size, 2, 2))
    pg[:, 0, 0] = pg[:, 1, 1] = sd ** 2
    return g, pg


def test_delta_is_eq12_with_sqrt_of_the_eigenvalue_sum():
    P = np.array([[0.04, 0.01], [0.01, 0.05]])
    lam = np.linalg.eigvalsh(P)
    assert fault_measure(0.8, 0.1, P) == pytest.approx(0.7 / math.sqrt(lam.sum()))
    assert f_lambda(4.0) == 2.0
    # series form, and symmetric in the two thrusters
    Ps = np.stack([P, P])
    np.testing.assert_allclose(fault_measure(np.array([0.8, 0.1]), np.array([0.1, 0.8]), Ps),
                               0.7 / math.sqrt(0.09))


def test_integrated_statistic_with_forgetting():
    t = np.arange(0, 20.0, 0.01)
    delta = np.where(t < 10, 4.0, 0.0)  # 1 above a threshold of 3 for 10 s, then nothing
    I = integrate_excess(t, delta, 3.0, forgetting_time_s=2.0)
    # dI/dt = 1 − I/τ -> I(10) ≈ τ(1 − e^{−10/τ})
    assert I[np.searchsorted(t, 9.99)] == pytest.approx(2.0 * (1 - math.exp(-10 / 2.0)), rel=0.01)
    # after: decays with e^{−Δt/τ}
    i10, i14 = np.searchsorted(t, 10.0), np.searchsorted(t, 14.0)
    assert I[i14] == pytest.approx(I[i10] * math.exp(-4 / 2.0), rel=0.02)
    assert np.all(I >= 0)


def test_threshold_mode_fires_on_a_spike_integrated_mode_does_not():
    t = np.arange(0, 30.0, 0.02)
    g, pg = step_gamma(t, 1e9)
    spike = (t > 15.0) & (t < 15.1)  # δ = 5 for 0.1 s
    g[spike, 1] = 5 * math.sqrt(0.02)
    tr = synthetic_trace(t, g, pg)
    cfg = DetectorConfig(delta_threshold=3.0, integral_threshold_s=0.3)
    assert len(detect(tr, cfg, mode="threshold").events) == 1
    assert detect(tr, cfg, mode="integrated").events == []


def test_detects_identifies_and_times_a_step_fault():
    t = np.arange(0, 40.0, 0.02)
    g, pg = step_gamma(t, 20.0, thruster=0, size=1.0, sd=0.1)
    # γ rising over 1 s like a filter's estimate
    ramp = (t >= 20.0) & (t < 21.0)
    g[ramp, 0] = t[ramp] - 20.0
    res = detect(synthetic_trace(t, g, pg), DetectorConfig())
    assert len(res.events) == 1
    e = res.events[0]
    assert e.thruster == "stern" and 20.0 <= e.detected_s < 21.5
    assert 20.0 <= e.onset_s <= e.detected_s
    assert e.gamma_stern == pytest.approx(1.0) and e.gamma_stern_ci95[0] < 1.0 < e.gamma_stern_ci95[1]
    # the paper's δ (eq. 12) beside the deciding δ_H (glr.py): with γ = [1, 0], P = 0.01 I, σ_c = 0.3
    assert e.peak_paper_delta == pytest.approx(1.0 / math.sqrt(0.02))
    S = np.diag([0.01, 0.01]) + 0.09
    Si = np.linalg.inv(S)
    assert e.peak_delta == pytest.approx((Si @ [1.0, 0.0])[0] / math.sqrt(Si[0, 0]))
    assert e.confidence > 0.99
    paper = detect(synthetic_trace(t, g, pg), DetectorConfig(measure="paper")).events[0]
    assert paper.thruster == "stern" and paper.peak_delta == pytest.approx(1.0 / math.sqrt(0.02))


def test_identification_rules():
    P = np.diag([0.01, 0.01])
    # "bow weaker" seen only through pitch looks like "stern stronger": γ_s < 0
    g = np.array([-0.4, 0.1])
    assert identify(g, P, "abs") == "stern"
    assert identify(g, P, "hypothesis") == "bow"
    assert identify(np.array([0.05, 0.9]), P, "hypothesis") == "bow"
    assert identify(np.array([1.9, 0.1]), P, "abs") == "stern"


def test_idle_thruster_is_undecidable_and_blocks_decisions():
    t = np.arange(0, 40.0, 0.02)
    g, pg = step_gamma(t, 20.0, thruster=1)
    fb = np.where(t > 15.0, 0.0, 3.0)  # bow idle from 15 s: its γ is unobservable
    res = detect(synthetic_trace(t, g, pg, f_bow=fb), DetectorConfig())
    assert res.events == []
    assert any("bow" in u.reason and "idle" in u.reason and u.start_s == pytest.approx(15.02, abs=0.03)
               for u in res.undecidable)
    assert res.undecidable_fraction() == pytest.approx(25 / 40, abs=0.01)


def test_missing_signals_and_model_validity_are_undecidable():
    t = np.arange(0, 40.0, 0.02)
    g, pg = step_gamma(t, 1e9)
    tr = synthetic_trace(t, g, pg, theta=np.where((t > 10) & (t < 12), 1.0, 0.0),
                         f_stern=np.where((t > 30) & (t < 31), 15.0, 3.0))
    tr.innovation[(t > 20) & (t < 25), 0] = np.nan  # depth sensor silent for 5 s
    reasons = [u.reason for u in detect(tr, DetectorConfig(saturation="any")).undecidable]
    assert any("no depth_m" in r for r in reasons)
    assert any("θ" in r for r in reasons)
    assert any("saturated" in r for r in reasons)


def test_end_to_end_dead_bow_detected_fast_and_healthy_quiet(vehicle):
    acfg = load_analysis_config()
    tr = run_ekf(sim(fault=("bow", "dead", 20.0)).frame, vehicle, acfg)
    res = detect(tr, acfg.detector)
    assert res.events, "dead bow thruster not detected"
    e = res.events[0]
    assert e.thruster == "bow" and 20.0 <= e.detected_s < 22.0 and e.gamma_bow > 0.6
    quiet = detect(run_ekf(sim().frame, vehicle, acfg), acfg.detector)
    assert quiet.events == []


def test_hypothesis_distances_vectorised_match_identify():
    from mares_logs.estimation.detector import hypothesis_distances

    rng = np.random.default_rng(3)
    g = rng.normal(0.5, 0.8, (50, 2))
    a = rng.normal(0, 0.1, (50, 2, 2))
    P = a @ np.swapaxes(a, 1, 2) + 1e-3 * np.eye(2)
    d2 = hypothesis_distances(g, P)
    for k in range(50):  # d_i² is the minimum over g ≥ 0 (brute force on a grid)
        Pi = np.linalg.inv(P[k])
        for i in range(2):
            e = np.eye(2)[i]
            grid = np.linspace(0, 5, 5001)
            r = g[k][None, :] - grid[:, None] * e
            assert d2[k, i] == pytest.approx(np.min(np.einsum("ni,ij,nj->n", r, Pi, r)), abs=1e-3)
        assert identify(g[k], P[k]) == ("bow" if d2[k, 1] < d2[k, 0] else "stern")


def test_identification_reads_the_whole_event_not_its_first_seconds():
    # a stuck stern commanded ≈ 0 at the onset: for 1 s the estimate looks like a reversed
    # bow, then, once the stern is commanded, like the stern (stuck_dive-like)
    t = np.arange(0, 40.0, 0.02)
    g, pg = step_gamma(t, 20.0, thruster=0, size=1.1, sd=0.1)
    early = (t >= 20.0) & (t < 21.0)
    g[early] = [0.0, 1.5]
    cfg = DetectorConfig()
    assert cfg.identify_at == "last"
    e = detect(synthetic_trace(t, g, pg), cfg).events[0]
    assert e.thruster == "stern" and e.identify_at == "last"
    assert e.identified_s == pytest.approx(t[-1])  # the event's last decidable estimate with δ > δ_thr
    # the reported γ are those of the estimate it was identified from
    assert e.gamma_stern == pytest.approx(1.1) and e.gamma_bow == pytest.approx(0.0)
    assert e.evidence_s == pytest.approx(20.0, abs=0.05)
    assert e.agreement == pytest.approx(19.0 / 20.0, abs=0.01)  # 1 s of 20 s pointed to the bow
    old = detect(synthetic_trace(t, g, pg), DetectorConfig(identify_at="window")).events[0]
    assert old.thruster == "bow" and old.identified_s < 21.0 and old.gamma_bow == pytest.approx(1.5)
    assert old.agreement == pytest.approx(1.0 / 20.0, abs=0.01)
    with pytest.raises(ValueError, match="identify_at"):
        DetectorConfig(identify_at="first")


def test_short_stuck_stern_mission_is_the_stern(vehicle):
    # a stern thruster stuck at +4 N while commanded ≈ 0 (holding 2 m at 0.5 m/s): the first
    # second of evidence points to the bow (the 2-s window rule said "bow"), the rest to the stern
    from dataclasses import replace

    from mares_logs.estimation.fdi import format_summary, run_fdi, verdict
    from mares_logs.sim import mission_from_dict, simulate

    m = {"name": "stuck", "duration_s": 30.0, "seed": 6, "initial_depth_m": 2.0, "initial_surge_mps": 0.5,
         "reference": {"t_s": [0, 20, 25], "depth_m": [2.0, 2.0, 2.5], "surge_mps": [0.5] * 3},
         "faults": [{"thruster": "stern", "kind": "stuck", "onset_s": 12.0, "stuck_force_n": 4.0}]}
    acfg = load_analysis_config()
    res = run_fdi(simulate(mission_from_dict(m)).frame, vehicle, acfg)
    assert len(res.detection.events) == 1
    e = res.detection.events[0]
    assert e.thruster == "stern" and 12.0 <= e.detected_s < 14.0
    assert e.gamma_stern > e.gamma_bow and e.agreement > 0.9
    line = verdict(res)
    assert line.startswith("FAULT on stern thruster") and f"γ_s = {e.gamma_stern:.2f}" in line
    assert f"at t={e.identified_s:.1f} s" in line and "% of" in format_summary(res)
    old = detect(res.trace, replace(acfg.detector, identify_at="window")).events[0]
    assert old.thruster == "bow", "the old rule no longer fails here: the test lost its point"
