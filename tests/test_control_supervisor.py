"""The in-loop supervisor's rules (issue 19): the offline detector's undecidable rules evaluated
causally, confirmation before the irreversible switch, a second fault after a wrong switch, the
depth failsafes, and the control → sim dependency direction."""

from __future__ import annotations

import ast
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from mares_logs.analysis.scenario import run_reconfiguration
from mares_logs.control.degraded_config import load_degraded_config
from mares_logs.estimation.config import load_analysis_config
from mares_logs.estimation.detector import wave_affected_mask
from mares_logs.estimation.ekf import run_ekf
from mares_logs.sim.closed_loop import simulate
from mares_logs.sim.mission import mission_from_dict, resolve_mission
from mares_logs.vehicle import load_vehicle


def _waves_x(m, k: float):
    w = m.waves
    return replace(m, waves=replace(w, heave_amplitude_n=tuple(k * a for a in w.heave_amplitude_n),
                                    pitch_amplitude_nm=tuple(k * a for a in w.pitch_amplitude_nm)))


def _messages(res) -> list[tuple[float, str]]:
    ev = res.frame.events
    ev = ev[ev["kind"] == "message"]
    return [(float(t - res.frame.t[0]), str(x)) for t, x in zip(ev["t_s"], ev["text"])]


@pytest.fixture(scope="module")
def waves_x2():
    """The paper's z_d = 0.7 m scenario with waves twice as large (issue 19's case)."""
    return _waves_x(resolve_mission("paper_bow_only_z070"), 2.0)


def test_wave_indicator_in_the_loop_is_the_offline_rule():
    """The supervisor's causal wave-affected flag against the offline detector's mask on the
    same dive's log (the offline EKF re-run on the frame): the same steps."""
    vp, acfg = load_vehicle(), load_analysis_config()
    res, _, sup = run_reconfiguration(resolve_mission("healthy_waves_shallow"))
    tr = run_ekf(res.frame, vp, acfg.ekf)
    off = wave_affected_mask(tr, acfg.detector)
    a = sup.trace.arrays()
    t = tr.t - res.frame.t[0]
    on = np.interp(t, a["t"], a["wave_affected"]) > 0.5
    assert 0.5 < off.mean() < 1.0  # the rule fires on part of the dive, so agreement means something
    assert np.mean(on == off) > 0.99


def test_wave_false_alarm_is_not_confirmed_and_the_real_fault_is(waves_x2):
    """Waves ×2: a bow alarm at ≈ 11 s (γ_b ≈ 0.3, 95 % bound below min_switch_gamma) used to
    switch to stern-only and lose the vehicle when the stern died at 20 s. Now it is logged as
    not confirmed, the stern is found after 20 s and bow-only holds the depth."""
    res, fig, sup = run_reconfiguration(waves_x2)
    msgs = _messages(res)
    assert any("not confirmed" in m for t, m in msgs if t < 20.0)
    assert sup.detection is not None and sup.detection.thruster == "stern"
    assert 20.0 < sup.detection.switched_s < 26.0
    assert [a for _, a in sup.actions if a != "dropped"] == ["bow_only"]
    assert not any(m.startswith("abort") for _, m in msgs)
    assert fig.reading.rms_m < 0.10


def test_second_fault_after_a_wrong_switch_switches_back(waves_x2):
    """Force the old behaviour (no γ bound): the wave alarm switches to stern-only; the stern
    then really dies at 20 s. The bow was never shown faulty (its evidence came in waves), so
    when the depth is lost the supervisor switches back to bow-only and the vehicle recovers."""
    cfg = load_degraded_config()
    cfg = replace(cfg, supervisor=replace(cfg.supervisor, min_switch_gamma=-10.0))
    res, fig, sup = run_reconfiguration(waves_x2, degraded=cfg)
    acts = [a for _, a in sup.actions if a != "dropped"]
    assert acts == ["stern_only", "bow_only"]
    assert sup.actions[0][0] < 20.0 < sup.actions[-1][0]
    assert any("never shown faulty" in m for _, m in _messages(res))
    z = res.truth["z"].to_numpy()
    assert z.max() < 3.0  # was 17 m with the latched supervisor
    assert fig.reading.rms_m < 0.10  # held again after the switch back


def test_second_fault_after_a_shown_fault_aborts_to_the_surface():
    """Bow dead at 10 s deep and calm: shown faulty (no waves, γ_b ≈ 1). When the stern dies
    too, nothing is left: abort, thrusters off, the vehicle floats up."""
    m = mission_from_dict(dict(
        name="two_faults", duration_s=70.0, seed=5, initial_depth_m=2.0,
        reference=dict(t_s=[0.0], depth_m=[2.0]),
        faults=[dict(thruster="bow", kind="dead", onset_s=10.0), dict(thruster="stern", kind="dead", onset_s=35.0)]))
    res, _, sup = run_reconfiguration(m)
    assert sup.shown_faulty == {"bow": True}
    assert [a for _, a in sup.actions if a != "dropped"] == ["stern_only", "abort"]
    t_abort = sup.actions[-1][0]
    assert 35.0 < t_abort < 55.0
    tm, mode = res.frame.series("mode")
    assert set(mode[tm - res.frame.t[0] > t_abort + 0.1]) == {"other"}
    tr = res.truth
    assert tr["z"].iloc[-1] < tr["z"][tr["t_s"] >= t_abort].iloc[0]  # floating up


class _Sink:
    """A controller that pushes the vehicle down with both vertical thrusters."""

    mode = "normal"

    def reset(self):
        pass

    def command(self, t, obs, ref):
        return np.array([0.0, 0.0, 8.0, 8.0])


@pytest.mark.parametrize("safety, needle, t_lo, t_hi", [
    ({"max_depth_m": 3.0}, "max_depth_m = 3", 0.0, 30.0),
    ({"max_depth_error_m": 1.0, "max_depth_error_s": 5.0}, "> 1 m for 5 s", 5.0, 30.0),
])
def test_depth_failsafes_abort_and_log_it(safety, needle, t_lo, t_hi):
    m = mission_from_dict(dict(name="sink", duration_s=60.0, initial_depth_m=1.0,
                               reference=dict(t_s=[0.0], depth_m=[1.0]), safety=safety))
    res = simulate(m, load_vehicle(), controller=_Sink())
    aborts = [(t, x) for t, x in _messages(res) if x.startswith("abort")]
    assert len(aborts) == 1 and needle in aborts[0][1] and t_lo < aborts[0][0] < t_hi
    ts, fs = res.frame.series("thrust_stern_n")
    assert np.all(fs[ts - res.frame.t[0] > aborts[0][0] + 0.05] == 0.0)
    # without the limits the same controller takes the vehicle deeper than the limit
    off = simulate(replace(m, safety=replace(m.safety, max_depth_m=None, max_depth_error_m=None)), load_vehicle(),
                   controller=_Sink())
    assert off.truth["z"].max() > 3.0 + 1.0


def test_control_does_not_import_the_simulator():
    """The dependency runs sim → control only (the supervisor types live in control)."""
    root = Path(__file__).resolve().parents[1] / "mares_logs" / "control"
    for p in root.glob("*.py"):
        for node in ast.walk(ast.parse(p.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom):
                mod = "." * node.level + (node.module or "")
                assert not mod.startswith("..sim") and not mod.startswith("mares_logs.sim"), (p.name, mod)
            elif isinstance(node, ast.Import):
                assert not any(a.name.startswith("mares_logs.sim") for a in node.names), p.name
