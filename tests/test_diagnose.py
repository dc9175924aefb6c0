"""Model-error diagnosis: recovery within the stated intervals, identifiability warnings,
the corrected vehicle file, attribution, and the command on real and simulated logs."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from _diagnose_helpers import dive

from mares_logs.analysis import (
    corrected_vehicle,
    diagnose,
    header_lines,
    load_diagnose_config,
    render_corrected,
    write_corrected_vehicle,
)
from mares_logs.analysis.config import DiagnoseConfig, FitConfig, ParameterSelection
from mares_logs.analysis.fit_data import build_fit_data
from mares_logs.analysis.identify import estimate_corrections
from mares_logs.analysis.validation import improvement
from mares_logs.errors import ConfigError
from mares_logs.estimation import load_analysis_config
from mares_logs.vehicle import load_vehicle


def _cfg(params, **fit):
    return DiagnoseConfig(fit=FitConfig(**fit), parameters=ParameterSelection(tuple(params)))


def test_recovers_buoyancy_and_lever_arm_within_interval():
    frame, _ = dive(buoyancy_n=4.0, depth_x_m=0.45)
    vp = load_vehicle()
    cfg = _cfg(("buoyancy_n", "pitch_trim_nm", "depth_x_m"))
    data = build_fit_data(frame, vp, cfg.fit)
    est = estimate_corrections(data, vp, cfg)
    b, x = est.parameters["buoyancy_n"], est.parameters["depth_x_m"]
    assert b.status == x.status == "estimated"
    assert b.ci95[0] <= 4.0 <= b.ci95[1] and abs(b.value - 4.0) < 0.3
    assert x.ci95[0] <= 0.45 <= x.ci95[1] and abs(x.value - 0.45) < 0.1
    assert b.significant and x.significant  # both differ from the file (0 N, 0.70 m)
    assert est.parameters["pitch_trim_nm"].ci95[0] <= 0.0 <= est.parameters["pitch_trim_nm"].ci95[1]


def test_identifiability_warnings_without_speed_and_with_constant_command():
    frame, _ = dive(kind="hover", duration_s=60.0, buoyancy_n=3.0)
    vp = load_vehicle()
    cfg = _cfg(("buoyancy_n", "depth_x_m", "gain_stern", "gain_bow", "heave_lift_scale", "pitch_lift_scale"))
    est = estimate_corrections(build_fit_data(frame, vp, cfg.fit), vp, cfg)
    text = " | ".join(est.warnings)
    for name in ("heave_lift_scale", "pitch_lift_scale"):
        assert est.parameters[name].status == "fixed"
        assert "no forward speed" in est.parameters[name].note
    assert "no forward speed" in text
    # holding one depth: the commands barely move, so the gains cannot be told from buoyancy
    # (either fixed as not identifiable, or warned as confounded with it)
    gains_fixed = [n for n in ("gain_stern", "gain_bow") if est.parameters[n].status == "fixed"]
    assert gains_fixed or "thruster gains and buoyancy confounded" in text, text
    x = est.parameters["depth_x_m"]
    assert x.status == "fixed" and "pitch barely varied" in x.note
    b = est.parameters["buoyancy_n"]
    assert b.status == "estimated" and b.ci95[0] <= 3.0 <= b.ci95[1]


def test_corrected_vehicle_file_loads_and_reduces_innovations(tmp_path):
    frame, _ = dive(damping=1.35, buoyancy_n=3.0)
    vp = load_vehicle()
    cfg = _cfg(("buoyancy_n", "heave_damping_scale", "pitch_damping_scale"), holdout_fraction=0.0)
    est = estimate_corrections(build_fit_data(frame, vp, cfg.fit, t_range=(0.0, 50.0)), vp, cfg)
    vals = {n: p.value for n, p in est.parameters.items()}
    assert abs(vals["pitch_damping_scale"] - 1.35) < 0.15
    vc = corrected_vehicle(vp, vals)
    text = render_corrected(open(vp.source, encoding="utf-8").read(), vp, vc, ["test header"])
    assert "# diagnose: was" in text and text.startswith("# test header")
    path = tmp_path / "corrected.toml"
    path.write_text(text, encoding="utf-8")
    loaded = load_vehicle(path)
    for k, v in vars(vc.rigid_body).items():
        assert getattr(loaded.rigid_body, k) == pytest.approx(v, rel=1e-5, abs=1e-9), k
    for k, v in vars(vc.sensors).items():
        assert getattr(loaded.sensors, k) == (v if v is None else pytest.approx(v, rel=1e-5, abs=1e-9)), k
    for k, v in vc.damping.as_dict().items():
        assert loaded.damping.as_dict()[k] == pytest.approx(v, rel=1e-5, abs=1e-9), k
    for a, b in zip(loaded.thrusters, vc.thrusters):
        assert a.gain == pytest.approx(b.gain, rel=1e-5), a.name
    # the EKF with the paper's state (where model errors hurt) on the part not fitted
    ana = load_analysis_config()
    paper = replace(ana, ekf=replace(ana.ekf, use_bias_states=False))
    imp = improvement(frame, vp, loaded, paper, (50.0, 80.0), "held-out")
    assert not isinstance(imp, str), imp
    assert imp.after.innovation_rms["depth_m"] < imp.before.innovation_rms["depth_m"]
    assert imp.after.margin > imp.before.margin


def test_attribution_dead_thruster_is_a_fault():
    frame, _ = dive(duration_s=75.0, fault=("bow", "dead", 55.0))
    cfg = replace(
        load_diagnose_config(),
        parameters=ParameterSelection(("buoyancy_n", "pitch_trim_nm")),
        fit=FitConfig(holdout_fraction=0.0),
    )
    d = diagnose(frame, load_vehicle(), load_analysis_config(), cfg)
    assert d.attribution is not None
    assert d.attribution.verdict == "thruster_fault", d.attribution.statement
    assert d.attribution.fault_thruster == "bow"
    assert 50.0 <= d.attribution.fault_onset_s <= 60.0
    assert d.fit_range_s[1] <= 56.0  # corrections only from before the fault


def test_attribution_buoyancy_error_is_model_error_and_json(tmp_path):
    frame, _ = dive(buoyancy_n=4.0)
    cfg = replace(
        load_diagnose_config(), parameters=ParameterSelection(("buoyancy_n", "pitch_trim_nm", "depth_x_m"))
    )
    d = diagnose(frame, load_vehicle(), load_analysis_config(), cfg)
    assert d.status == "ok"
    assert d.attribution.verdict == "model_error", d.attribution.statement
    p = d.parameters["buoyancy_n"]
    assert p.ci95[0] <= 4.0 <= p.ci95[1]
    blob = json.loads(json.dumps(d.to_dict(), default=str))
    assert blob["parameters"]["buoyancy_n"]["significant"] is True
    assert blob["findings"] and blob["improvement"] is not None
    out = write_corrected_vehicle(
        tmp_path / "v.toml", load_vehicle(), d.corrected_vehicle, header_lines(d, "sim")
    )
    assert load_vehicle(out).rigid_body.buoyancy_margin_n == pytest.approx(3.0 + p.value, rel=1e-5)


def test_cli_diagnose_on_frame_writes_vehicle(tmp_path, capsys):
    from mares_analyze.main import main

    from mares_logs.frame import save_frame

    frame, _ = dive(buoyancy_n=4.0)
    src = tmp_path / "dive.parquet"
    save_frame(frame, src)
    settings = tmp_path / "diag.toml"
    settings.write_text('[parameters]\nestimate = ["buoyancy_n", "pitch_trim_nm"]\n', encoding="utf-8")
    out = tmp_path / "corrected.toml"
    rc = main(["diagnose", str(src), "--settings", str(settings), "-o", str(out), "--json"])
    assert rc == 0
    d = json.loads(capsys.readouterr().out)
    assert d["corrected_vehicle_file"] == str(out)
    assert d["parameters"]["buoyancy_n"]["status"] == "estimated"
    assert load_vehicle(out).rigid_body.buoyancy_margin_n > 5.0


def test_settings_file_is_strict(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[fit]\nwindow_sec = 3\n", encoding="utf-8")
    with pytest.raises(ConfigError, match="window_sec"):
        load_diagnose_config(bad)


def test_real_ardusub_logs_say_why_not(real_logs, capsys):
    from mares_analyze.main import main

    for name in ("ardusub-sea-guided.BIN", "ardusub-small.tlog", "ardusub-bench.BIN"):
        rc = main(["diagnose", str(real_logs / name), "--quiet"])
        cap = capsys.readouterr()
        assert rc in (1, 2), name
        text = cap.out + cap.err
        assert "Traceback" not in text
        assert "NO ESTIMATES" in cap.out or cap.err.startswith("mares-analyze: error:"), text
    assert np.isfinite(1.0)


def test_report_shows_the_diagnosis():
    from mares_logs.analysis.report_hook import with_diagnosis
    from mares_logs.report import ReportInputs, render

    frame, _ = dive(buoyancy_n=4.0)
    cfg = replace(
        load_diagnose_config(),
        parameters=ParameterSelection(("buoyancy_n",)),
        fit=FitConfig(holdout_fraction=0.0),
    )
    inputs = with_diagnosis(ReportInputs(frame=frame), load_vehicle(), load_analysis_config(), cfg)
    assert inputs.diagnosis is not None and inputs.diagnosis.status == "ok"
    html = render(inputs)
    assert "buoyancy margin correction" in html and "No model-error diagnosis" not in html


def test_waves_widen_intervals_instead_of_false_precision(repo):
    """A hover in waves (unmodelled periodic loads the controller reacts to): the diagnosis must
    not claim precise gains or damping; it says why."""
    from mares_logs.ingest import load_input

    frame = load_input(repo / "sample_logs" / "bow_fault_hover.mcap")
    cfg = replace(load_diagnose_config(), fit=FitConfig(holdout_fraction=0.0))
    d = diagnose(frame, load_vehicle(), load_analysis_config(), cfg)
    assert any("unmodelled disturbances" in w for w in d.warnings), d.warnings
    for n in ("gain_stern", "gain_bow", "heave_damping_scale", "pitch_damping_scale"):
        p = d.parameters[n]
        assert p.status != "estimated" or p.ci95[1] - p.ci95[0] > 0.5, p


def test_gradual_loss_is_attributed_as_a_ramp_and_not_fitted_as_model_error(repo):
    """bow_gradual_loss: the bow loss ramps 0 → 0.8 over 30–90 s; the detector fires late (~59 s).
    The attribution must find the ramp's start, so its data are not used for the corrections."""
    from mares_logs.ingest import load_input

    frame = load_input(repo / "sample_logs" / "bow_gradual_loss.mcap")
    d = diagnose(frame, load_vehicle(), load_analysis_config(), load_diagnose_config())
    a = d.attribution
    assert a.verdict == "thruster_fault" and a.fault_thruster == "bow", a.statement
    assert a.fault_ramp_s > 0 and 20.0 <= a.fault_onset_s <= 36.0
    assert 0.6 <= a.fault_gamma <= 1.0
    assert d.status == "no_estimates" or d.fit_range_s[1] <= a.fault_onset_s + 1e-6


def test_model_that_does_not_fit_gives_no_attribution(real_logs, tmp_path):
    """A BlueROV2 sea log with (a copy of) the MARES file: residuals tens of times the sensor
    noise; the diagnosis must neither give corrections nor call a thruster fault."""
    from mares_logs.ingest import load_input

    copy = tmp_path / "not_this_vehicle.toml"
    copy.write_text(open(load_vehicle().source, encoding="utf-8").read(), encoding="utf-8")
    frame = load_input(real_logs / "ardusub-sea-guided.BIN")
    # the log gives per-motor forces (issue 12); the MARES model wants a bow/stern pair:
    # rebuild the input this test was written for (the presets' former pair sums: each
    # motor's PWM through the MARES curve, signed with the Heavy's MOT_5..8_DIRECTION
    # -1 1 1 -1, front pair = bow, rear pair = stern)
    curve = load_vehicle().thrust_curve
    data = frame.data.copy()

    def f(m):
        raw = data[f"thrust_m{m}_raw"].to_numpy(float)
        return np.where(np.isfinite(raw), np.asarray(curve.force(np.nan_to_num(raw, nan=1500.0)), float),
                        np.nan)

    data["thrust_bow_n"] = -f(5) + f(6)
    data["thrust_stern_n"] = f(7) - f(8)
    frame = replace(frame, data=data)
    d = diagnose(frame, load_vehicle(copy), load_analysis_config(), load_diagnose_config())
    assert d.status == "no_estimates" and "does not describe" in d.reason
    assert d.attribution is not None and d.attribution.verdict == "undetermined"
