"""``mares-analyze fdi``: summary, --json, --trace, errors; on the shipped samples too."""

from __future__ import annotations

import json

import pytest
from _fdi_helpers import sim
from mares_analyze.main import main

from mares_logs.estimation import load_analysis_config, load_trace
from mares_logs.frame import Frame, save_frame


@pytest.fixture(scope="module")
def fault_frame(tmp_path_factory):
    p = tmp_path_factory.mktemp("fdi") / "dead_bow.parquet"
    save_frame(sim(fault=("bow", "dead", 20.0)).frame, p)
    return p


def test_summary_verdict_first_then_consistency_and_hash(fault_frame, capsys, tmp_path):
    out_trace = tmp_path / "trace.parquet"
    assert main(["fdi", str(fault_frame), "--trace", str(out_trace)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("FAULT on bow thruster")
    assert any(line.startswith("filter: mean NIS/dof") for line in lines)
    assert any(line.startswith("config hash") for line in lines)
    tr = load_trace(out_trace)
    assert len(tr) > 1000 and "gamma_bow" in tr.state_names


def test_json_output(fault_frame, capsys):
    assert main(["fdi", str(fault_frame), "--json", "--mode", "threshold"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["mode"] == "threshold"
    ev = out["events"][0]
    assert ev["thruster"] == "bow" and 20.0 <= ev["detected_s"] < 22.0
    assert len(ev["gamma_bow_ci95"]) == 2 and ev["onset_s"] <= ev["detected_s"]
    assert out["nis"]["dof_total"] > 0 and len(out["config_hash"]) == 12


def test_missing_channels_and_files_exit_2(tmp_path, fault_frame, capsys):
    from mares_logs.frame import load_frame

    fr = load_frame(fault_frame)
    p = tmp_path / "no_thrust.parquet"
    save_frame(Frame(fr.data.drop(columns=["thrust_stern_n"]), fr.events, fr.meta), p)
    assert main(["fdi", str(p)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "thrust_stern_n" in err[0] and "no_thrust.parquet" in err[0]
    assert main(["fdi", str(tmp_path / "nope.mcap")]) == 2
    assert main(["fdi", str(fault_frame), "--config", str(tmp_path / "missing.toml")]) == 2


def test_bad_config_key_is_an_input_error(tmp_path, fault_frame, capsys):
    cfg = tmp_path / "a.toml"
    cfg.write_text("[detector]\ndelta_treshold = 2.0\n")
    assert main(["fdi", str(fault_frame), "--config", str(cfg)]) == 2
    assert "delta_treshold" in capsys.readouterr().err


@pytest.mark.parametrize("name,thruster", [("stern_dead_transit", "stern"), ("healthy_dive", None)])
def test_shipped_samples(repo, capsys, name, thruster):
    path = repo / "sample_logs" / f"{name}.mcap"
    assert main(["fdi", str(path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    if thruster is None:
        assert out["events"] == []
    else:
        assert [e["thruster"] for e in out["events"]] == [thruster]


def test_real_bluerov_log_is_judged_with_its_own_vehicle_and_motors(real_logs, capsys):
    # a BlueROV2 Heavy log (FRAME_CONFIG absent, 8 driven motors) is judged with the Heavy
    # vehicle file and one γ per motor, never with the MARES bow/stern pair; its mixer check
    # finds motors whose PWM contradicts the assumed MOT_n_DIRECTION, so no FAULT
    assert main(["fdi", str(real_logs / "ardusub-sea-guided.BIN"), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["vehicle"].startswith("BlueROV2 Heavy") and out["thrusters"] == [f"m{i}" for i in range(1, 9)]
    assert not out["verdict"].startswith("FAULT"), out["verdict"]


def test_samples_fit_the_model(repo, capsys):
    assert main(["fdi", str(repo / "sample_logs" / "healthy_buoyancy_plus5n.mcap"), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["model_mismatch"] is False and out["model_fit"]["ratio"] < 1.5


def _stage(events, ratio=1.0, scope="over the log"):
    """A real FdiResult around a synthetic trace, with given events and model-fit NIS ratio."""
    import numpy as np
    from _report_helpers import make_frame, make_trace

    from mares_logs.estimation import DetectionResult, NisSummary
    from mares_logs.estimation.fdi import FdiResult

    cfg = load_analysis_config()
    trace = make_trace(make_frame())
    n = trace.t.size
    det = DetectionResult(events=events, undecidable=[], t=trace.t, delta=np.zeros(n), statistic=np.zeros(n),
                          decision_threshold=0.3, decidable=np.ones(n, bool), undecidable_mask=np.zeros(n, bool),
                          config=cfg.detector)
    fit = NisSummary(1000, 3000, 3000 * ratio, ratio, 0.9, 1.1, 0.99, {})
    return FdiResult(trace=trace, detection=det, nis=fit, config=cfg, config_hash="x", model_fit=fit,
                     model_fit_scope=scope)


def _event(thruster, gamma_ci):
    from mares_logs.estimation import FaultEvent

    g = sum(gamma_ci) / 2
    other = (0.0, (-0.1, 0.1))
    gs, gb = ((g, gamma_ci), other) if thruster == "stern" else (other, (g, gamma_ci))
    return FaultEvent(thruster=thruster, onset_s=1.0, detected_s=2.0, identified_s=3.0, peak_delta=9.0, peak_s=3.0,
                      end_s=4.0, gamma_stern=gs[0], gamma_stern_ci95=gs[1], gamma_bow=gb[0], gamma_bow_ci95=gb[1],
                      confidence=0.99, mode="integrated")


def test_event_needing_a_stronger_thruster_is_a_model_mismatch():
    """A fault only removes thrust: an event whose faulty-thruster γ lies wholly below
    min_fault_gamma is reported as MODEL MISMATCH, one with γ > 0 stays a FAULT."""
    weaker = _stage([_event("stern", (0.8, 1.2))])
    assert not weaker.model_mismatch and weaker.verdict.text.startswith("FAULT on stern")
    assert weaker.verdict.kind == "fault" and [e.thruster for e in weaker.verdict.events] == ["stern"]
    stronger = _stage([_event("stern", (-1.4, -1.0))])
    assert stronger.model_mismatch and stronger.verdict.text.startswith("MODEL MISMATCH")
    # the detector's event is kept, as not trusted, never as a fault
    assert stronger.verdict.kind == "model_mismatch" and not stronger.verdict.events
    assert [e.thruster for e in stronger.verdict.untrusted_events] == ["stern"]


def test_no_nis_mismatch_without_a_clean_stretch_before_the_event():
    """An event with no stretch before it to judge the fit: the whole-log NIS contains the
    fault itself, so it must not turn the verdict into MODEL MISMATCH."""
    ev = _event("bow", (0.9, 1.1))
    assert not _stage([ev], 5.0, "over the log").model_mismatch
    assert _stage([ev], 5.0, "before the first event").model_mismatch
    assert _stage([], 5.0, "over the log").model_mismatch
