"""Replay of recorded dives with a chosen controller, as recorded, and what-if."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from mares_logs.analysis.replay import load_replay_config, replay, replay_mission
from mares_logs.analysis.scenario import run_reconfiguration
from mares_logs.errors import ConfigError, MissingChannelError
from mares_logs.frame import Frame
from mares_logs.sim.closed_loop import simulate
from mares_logs.sim.mission import mission_from_dict, resolve_mission
from mares_logs.vehicle import load_vehicle

REPO = Path(__file__).resolve().parents[1]
SAMPLE = REPO / "sample_logs" / "stern_dead_transit.mcap"


@pytest.fixture(scope="module")
def vp():
    return load_vehicle()


def _healthy_cfg():
    c = load_replay_config()
    return replace(c, replay=replace(c.replay, health="healthy"))


def test_replaying_a_healthy_log_with_its_own_controller_reproduces_it(vp):
    m = mission_from_dict(dict(name="rec", duration_s=50.0, seed=11, initial_depth_m=0.5,
                               reference=dict(t_s=[0.0, 5.0, 20.0], depth_m=[0.5, 0.5, 2.0],
                                              surge_mps=[0.0, 0.0, 0.5])))
    rec = simulate(m, vp).frame
    r = replay(rec, vp, "normal", rcfg=_healthy_cfg())
    w = r.run.comparison.whole
    assert w["depth_m"].rmse < 0.04  # only the sensor noise realisation differs
    assert w["pitch_rad"].rmse < 0.01
    assert abs(w["depth_m"].steady_state_error) < 0.01
    assert len(r.run.comparison.segments) >= 2  # hold, ramp, hold
    # the simulated frame is on the recorded time axis
    assert r.run.simulated.t[0] == pytest.approx(rec.t[0])
    assert r.inputs.mission.initial_depth_m == pytest.approx(
        rec.series("depth_m")[1][0] + vp.sensors.depth_x_m * np.sin(rec.series("pitch_rad")[1][0]), abs=1e-9)


def test_as_recorded_follows_the_logged_mode_changes(vp):
    res, fig, sup = run_reconfiguration(resolve_mission("paper_bow_only_z060"))
    r = replay(res.frame, vp, "as_recorded")
    t_switch = sup.detection.switched_s + res.frame.t[0]
    sched = r.run.schedule
    assert sched[0][1] == "normal" and sched[1][1] == "bow_only"
    assert sched[1][0] == pytest.approx(t_switch, abs=0.021)
    tm, mode = r.run.simulated.series("mode")
    assert set(mode[tm > t_switch + 0.1]) == {"bow_only"}
    # the replayed bow-only segment tracks the recorded depth (waves and the buoyancy error of
    # the recorded plant are not known to the replay)
    seg = [s for s in r.run.comparison.segments if s.segment.mode == "bow_only"]
    assert seg and seg[-1].signals["depth_m"].rmse < 0.1
    # offline, the stern is idle once the recorded vehicle has switched (γ_s unobservable), so
    # the detector may not confirm the fault the in-loop detector acted on; either way the
    # replayed vehicle no longer uses the stern after the logged switch
    ts, fs = r.run.simulated.series("thrust_stern_n")
    assert np.all(fs[ts > t_switch + 0.1] == 0.0)


def test_what_if_reconfigures_at_the_supervisors_time_on_a_log_that_kept_its_controller(vp):
    """The what-if switches where the in-loop supervisor would: the detection plus its
    identification window ([detector] identify_window_s), not at the detection instant."""
    from mares_logs.estimation import load_analysis_config
    from mares_logs.ingest import load_input

    rec = load_input(SAMPLE)
    assert set(rec.series("mode")[1]) == {"normal"}  # the recorded vehicle never reconfigured
    r = replay(rec, vp, "as_recorded", what_if=True)
    det = r.inputs.detections[0]
    assert det["thruster"] == "stern"
    wait = load_analysis_config().detector.identify_window_s
    assert wait > 0
    t_sw = det["detected_s"] + wait
    wi = r.what_if
    assert wi is not None and wi.schedule[-1] == (pytest.approx(t_sw), "bow_only")
    tm, mode = wi.simulated.series("mode")
    assert set(mode[(tm > det["detected_s"] + 0.1) & (tm < t_sw - 0.1)]) == {"normal"}  # still waiting
    assert set(mode[tm > t_sw + 0.1]) == {"bow_only"}
    ts, fs = wi.simulated.series("thrust_stern_n")
    assert np.all(fs[ts > t_sw + 0.1] == 0.0)
    tu, uref = wi.simulated.series("surge_ref_mps")
    assert np.all(uref[tu > t_sw + 0.2] >= 0.8 - 1e-9)
    # configurable: at the detection instant
    rcfg = load_replay_config()
    now = replay(rec, vp, "as_recorded", what_if=True,
                 rcfg=replace(rcfg, replay=replace(rcfg.replay, what_if_switch="detection")))
    assert now.what_if.schedule[-1] == (pytest.approx(det["detected_s"]), "bow_only")
    # prediction: after the switch, depth is held near the reference (nose-sensor reading)
    td, zd = wi.simulated.series("depth_m")
    tr, zr = wi.simulated.series("depth_ref_m")
    late = td > det["detected_s"] + 25.0
    err = zd[late] - np.interp(td[late], tr, zr)
    assert np.sqrt(np.mean(err ** 2)) < 0.12
    d = r.to_dict()
    assert d["what_if"]["schedule"][-1]["mode"] == "bow_only"
    assert "what-if" in r.summary()


def test_degraded_replay_raises_the_surge_reference(vp):
    m = mission_from_dict(dict(name="rec", duration_s=20.0, initial_depth_m=1.0,
                               reference=dict(t_s=[0.0], depth_m=[1.0])))
    rec = simulate(m, vp).frame
    r = replay(rec, vp, "bow_only", rcfg=_healthy_cfg())
    tu, u = r.run.simulated.series("surge_ref_mps")
    assert np.all(u >= 0.8 - 1e-9)
    assert set(r.run.simulated.series("mode")[1]) == {"bow_only"}


def test_missing_channels_and_bad_choices_are_input_errors(vp):
    m = mission_from_dict(dict(name="rec", duration_s=5.0, initial_depth_m=1.0,
                               reference=dict(t_s=[0.0], depth_m=[1.0])))
    rec = simulate(m, vp).frame
    no_depth = Frame(rec.data.drop(columns=["depth_m"]), rec.events, rec.meta)
    with pytest.raises(MissingChannelError, match="depth_m"):
        replay_mission(no_depth, vp, _healthy_cfg())
    with pytest.raises(ConfigError, match="controller must be one of"):
        replay(rec, vp, "pid")


def test_replay_of_a_third_party_dataflash_log(real_logs, vp):
    """A BlueROV2 bench log (ArduSub DataFlash): no stern channel (the detector cannot run, noted),
    no surge speed (noted); the comparison still covers what the log has."""
    pytest.importorskip("mares_logs.ingest.dataflash", reason="DataFlash ingest not in this build")
    from mares_logs.ingest import load_input

    rec = load_input(real_logs / "ardusub-bench.BIN")
    r = replay(rec, vp, "as_recorded", what_if=True)
    assert any("detector cannot run" in n for n in r.inputs.notes)
    assert any("what-if" in n for n in r.inputs.notes) and r.what_if is None
    w = r.run.comparison.whole
    assert {"depth_m", "pitch_rad"} <= set(w) and w["depth_m"].n > 100
    assert np.isfinite(w["depth_m"].rmse)
    assert r.run.simulated.t[0] == pytest.approx(r.inputs.t0_s)


def test_replay_reports_thrust_residuals_and_a_model_fit_verdict(vp):
    """Both loops track the same reference, so depth RMSE stays small with a wrong model; the
    thrust residuals (recorded − simulated command) show it: the +5 N buoyancy sample does not
    fit (a steady residual on both thrusters), the shipped fault sample does."""
    from mares_logs.ingest import load_input

    cfg = load_replay_config()
    wrong = replay(load_input(SAMPLE.with_name("healthy_buoyancy_plus5n.mcap")), vp, "as_recorded")
    right = replay(load_input(SAMPLE), vp, "as_recorded")
    for r in (wrong, right):
        assert {x.thruster for x in r.fit.residuals} == {"stern", "bow"}
        assert r.run.comparison.whole["depth_m"].rmse < 0.05  # tracking alone cannot tell them apart
    assert wrong.fit.verdict == "does_not_fit"
    assert all(x.mean_n > cfg.fit.max_residual_mean_n for x in wrong.fit.residuals)  # more buoyancy: push down
    assert any("steady load" in reason for reason in wrong.fit.reasons)
    assert right.fit.verdict == "fits" and not right.fit.reasons
    assert all(abs(x.mean_n) < cfg.fit.max_residual_mean_n for x in right.fit.residuals)
    d = wrong.to_dict()["model_fit"]
    assert d["verdict"] == "does_not_fit" and len(d["thrust_residuals"]) == 2
    assert "model fit: DOES NOT FIT" in wrong.summary() and "thrust residual" in wrong.summary()


def test_what_if_is_refused_on_events_the_fdi_stage_does_not_trust(vp, tmp_path, capsys):
    """With a model-mismatch verdict the detector's events are not evidence: no plant fault is
    injected, no what-if is run, and the command says why with exit 1."""
    from mares_analyze.main import main

    from mares_logs.estimation import load_analysis_config
    from mares_logs.ingest import load_input

    strict = tmp_path / "strict.toml"
    # the log's pre-event NIS/dof is 1.03 (before issue 14's δ_H the onset was estimated 0.3 s late and
    # the fault's own transient raised it to 1.18): a limit just under it
    strict.write_text("[detector]\nmax_nis_ratio = 1.01\n")
    log = SAMPLE.with_name("bow_fault_hover.mcap")
    r = replay(load_input(log), vp, "as_recorded", what_if=True, analysis=load_analysis_config(strict))
    assert r.inputs.verdict.kind == "model_mismatch" and r.inputs.verdict.untrusted_events
    assert r.what_if is None and "not trusted" in r.what_if_refused
    assert r.inputs.faults == [] and r.fit.verdict == "does_not_fit"
    code = main(["simulate", str(log), "--analysis", str(strict), "--what-if", "-q"])
    err = capsys.readouterr().err
    assert code == 1 and "what-if refused" in err and "MODEL MISMATCH" in err and len(err.splitlines()) == 1
    # the shipped limit trusts the same log's event: the what-if runs
    assert main(["simulate", str(log), "--what-if", "-q", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["what_if"] is not None and out["what_if_refused"] is None
