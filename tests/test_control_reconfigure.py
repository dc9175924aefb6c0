"""In-loop reconfiguration: the EKF and the detector run causally inside the simulator and the
controller switches to the one-thruster mode that does without the faulty thruster."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from mares_logs.analysis.scenario import run_reconfiguration
from mares_logs.control.reconfigure import ScheduledSupervisor, StreamingDetector
from mares_logs.control.registry import build_controllers
from mares_logs.estimation.config import DetectorConfig
from mares_logs.sim.closed_loop import simulate
from mares_logs.sim.mission import mission_from_dict, resolve_mission
from mares_logs.vehicle import VerticalModel, load_vehicle


@pytest.fixture(scope="module")
def paper_z070():
    return run_reconfiguration(resolve_mission("paper_bow_only_z070"))


def test_stern_fault_switches_to_bow_only_within_seconds_and_raises_surge(paper_z070):
    res, fig, sup = paper_z070
    det = sup.detection
    assert det is not None and det.thruster == "stern" and det.mode == "bow_only"
    assert 20.0 < det.detected_s < 20.0 + 8.0  # fault at t = 20 s
    # the switch waits for the confirmation window (no waves in it would be the same)
    assert det.switched_s == pytest.approx(det.detected_s + sup.settings.confirm_s, abs=0.021)
    tm, mode = res.frame.series("mode")
    assert set(mode[tm < det.switched_s - 0.05]) == {"normal"}
    assert set(mode[tm > det.switched_s + 0.05]) == {"bow_only"}
    ev = res.frame.events
    assert ((ev["kind"] == "mode_change") & (ev["text"] == "bow_only")).sum() == 1
    tu, uref = res.frame.series("surge_ref_mps")
    assert np.all(uref[tu > det.switched_s + 0.2] == pytest.approx(0.8))
    assert np.all(uref[tu < det.switched_s - 0.2] == 0.0)
    # after the switch the stern thruster (dead) is no longer used
    ts, fs = res.frame.series("thrust_stern_n")
    assert np.all(fs[ts > det.switched_s + 0.05] == 0.0)


def test_paper_scenario_holds_depth_with_an_oscillation_under_10_cm(paper_z070):
    """Paper, Fig. 5: bow-only at u ≈ 0.8 m/s to z_d = 0.7 m, oscillation under 10 cm."""
    res, fig, sup = paper_z070
    assert fig.surge_mean_mps == pytest.approx(0.8, abs=0.06)
    assert fig.reading.peak_to_peak_m < 0.10
    assert fig.reading.rms_m < 0.06
    assert fig.true_depth.peak_to_peak_m < 0.12
    # the nose sensor reads deeper than the CB when pitched nose-down: the true depth is shallower
    assert fig.pitch_mean_rad < 0 and fig.true_depth.mean_m < fig.reading.mean_m


def test_bow_fault_switches_to_stern_only():
    m = mission_from_dict(dict(
        name="bow_dead_hover", duration_s=45.0, seed=4, initial_depth_m=1.0,
        reference=dict(t_s=[0.0], depth_m=[1.0]),
        faults=[dict(thruster="bow", kind="dead", onset_s=12.0)]))
    res, fig, sup = run_reconfiguration(m, settle_s=15.0)
    assert sup.detection is not None and sup.detection.thruster == "bow"
    assert sup.detection.mode == "stern_only" and 12.0 < sup.detection.detected_s < 20.0
    tb, fb = res.frame.series("thrust_bow_n")
    assert np.all(fb[tb > sup.detection.switched_s + 0.05] == 0.0)


def test_healthy_mission_never_reconfigures():
    m = mission_from_dict(dict(name="healthy", duration_s=40.0, seed=2, initial_depth_m=1.0,
                               reference=dict(t_s=[0.0, 10.0, 20.0], depth_m=[1.0, 2.0, 2.0])))
    res, fig, sup = run_reconfiguration(m)
    assert sup.detection is None
    assert set(res.frame.series("mode")[1]) == {"normal"}
    assert len(sup.trace.t) == m.n_steps + 1


def test_streaming_detector_waits_for_warmup_and_skips_idle_thrusters():
    cfg = DetectorConfig(mode="threshold", delta_threshold=3.0, warmup_s=2.0, idle_force_n=0.3)
    d = StreamingDetector(cfg)
    assert not d.step(0.0, 10.0, (1.0, 1.0), ("depth_m", "pitch_rad"))
    assert not d.step(1.0, 10.0, (1.0, 1.0), ("depth_m", "pitch_rad"))  # warm-up
    assert not d.step(2.5, 10.0, (1.0, 0.1), ("depth_m", "pitch_rad"))  # bow idle: undecidable
    assert not d.step(2.55, 10.0, (1.0, 1.0), ("depth_m", "pitch_rad"), theta_rad=1.0)  # |θ| > max
    assert d.step(2.6, 10.0, (1.0, 1.0), ("depth_m", "pitch_rad"))
    # at the surface, and surface_settle_s after it (as offline)
    d = StreamingDetector(replace(cfg, surface_settle_s=5.0))
    d.step(0.0, 10.0, (1.0, 1.0), ("depth_m", "pitch_rad"))
    assert not d.step(2.58, 10.0, (1.0, 1.0), ("depth_m", "pitch_rad"), z_m=0.05)
    assert not d.step(7.5, 10.0, (1.0, 1.0), ("depth_m", "pitch_rad"), z_m=1.0)  # settling
    assert d.step(7.6, 10.0, (1.0, 1.0), ("depth_m", "pitch_rad"), z_m=1.0)
    d = StreamingDetector(cfg, vertical_limit_n=15.0)
    d.step(0.0, 10.0, (1.0, 1.0), ("depth_m", "pitch_rad"))
    assert not d.step(3.0, 10.0, (15.0, -15.0), ("depth_m", "pitch_rad"))  # both saturated
    assert d.step(3.1, 10.0, (15.0, 1.0), ("depth_m", "pitch_rad"))  # one saturated: "both" rule
    d = StreamingDetector(DetectorConfig(mode="integrated", integral_threshold_s=0.3, warmup_s=0.0))
    fired = [d.step(0.1 * k, 4.0, (1.0, 1.0), ("depth_m", "pitch_rad")) for k in range(10)]
    # ∫(δ − 3) dt grows by 0.1 per step (minus forgetting): crosses 0.3 at the 4th-5th step
    assert fired.index(True) in (4, 5)


def test_scheduled_supervisor_switches_at_the_given_times():
    vp = load_vehicle()
    ctrls = build_controllers(VerticalModel.from_params(vp))
    m = mission_from_dict(dict(name="sched", duration_s=10.0, initial_depth_m=1.0, initial_surge_mps=0.8,
                               reference=dict(t_s=[0.0], depth_m=[1.0], surge_mps=[0.8])))
    sup = ScheduledSupervisor([(3.0, "bow_only"), (6.0, "normal")], ctrls)
    res = simulate(m, vp, controller=ctrls["normal"], supervisor=sup)
    ev = res.frame.events
    ch = ev[(ev["kind"] == "mode_change") & (ev["t_s"] > res.frame.t[0])]  # not the initial mode
    assert list(ch["text"]) == ["bow_only", "normal"]
    assert np.allclose(ch["t_s"].to_numpy() - res.frame.t[0], [3.0, 6.0], atol=0.021)
    with pytest.raises(ValueError, match="no controller"):
        ScheduledSupervisor([(1.0, "other")], ctrls)
