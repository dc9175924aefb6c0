"""Fault measure, identification and verdict for N thrusters (detector_n, fdi_n)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mares_logs.estimation import load_analysis_config
from mares_logs.estimation.detector_n import fault_measures, hypothesis_distances
from mares_logs.estimation.fdi_n import run_fdi_n
from mares_logs.estimation.measures import fault_measure
from mares_logs.ingest import load_input
from mares_logs.vehicle import load_vehicle

SAMPLES = Path(__file__).resolve().parent.parent / "sample_logs"


def _frame(path):
    r = load_input(path)
    return getattr(r, "frame", r)


def test_two_thrusters_reduce_to_eq_12():
    rng = np.random.default_rng(0)
    g = rng.normal(0, 0.5, (200, 2))
    A = rng.normal(0, 0.1, (200, 2, 2))
    P = A @ np.swapaxes(A, 1, 2) + 0.01 * np.eye(2)
    d = fault_measures(g, P, np.ones((200, 2), bool))
    ref = fault_measure(g[:, 0], g[:, 1], P)
    np.testing.assert_allclose(d[:, 0], ref, rtol=1e-12)
    np.testing.assert_allclose(d[:, 1], ref, rtol=1e-12)


def test_an_idle_thruster_is_left_out_and_common_mode_cancels():
    g = np.array([[0.3, 0.3, 0.3, 1.3]])  # a model error moves all alike; thruster 3 is worse
    P = np.eye(4)[None] * 0.01
    d = fault_measures(g, P, np.ones((1, 4), bool))
    assert d[0, 3] == pytest.approx(1.0 / np.sqrt(0.01 + 0.03 / 9))
    assert d[0, :3].max() < d[0, 3]
    d = fault_measures(g, P, np.array([[True, True, True, False]]))  # thruster 3 idle
    assert np.isnan(d[0, 3]) and np.allclose(d[0, :3], 0.0)


def test_ambiguity_when_the_covariance_cannot_separate():
    # two thrusters whose γ are strongly anti-correlated (same column, same command): their
    # sum is known, not the split
    P = np.array([[0.05, -0.049, 0], [-0.049, 0.05, 0], [0, 0, 0.01]])
    d2 = hypothesis_distances(np.array([0.5, 0.5, 0.0]), P)
    assert abs(d2[0] - d2[1]) < 3.841 and d2[2] > d2[0]
    d2 = hypothesis_distances(np.array([1.0, 0.0, 0.0]), np.eye(3) * 0.01)
    assert np.argmin(d2) == 0 and d2[1] - d2[0] > 3.841


def test_heavy_dead_m7_is_a_fault_on_m7():
    res = run_fdi_n(_frame(SAMPLES / "heavy_dead_m7.bin"), load_vehicle("bluerov2_heavy"), load_analysis_config())
    assert not res.model_mismatch, res.mismatch_reasons
    assert [e.thruster for e in res.detection.events] == ["m7"]
    e = res.detection.events[0]
    assert e.ambiguity == ("m7",) and 44.0 < e.onset_s < e.detected_s < 47.0  # dies at 45 s
    assert e.gamma_ci95[0] < 1.0 < e.gamma_ci95[1]
    assert res.verdict.text.startswith("FAULT on m7")


def test_bluerov2_healthy_sample_has_no_fault():
    res = run_fdi_n(_frame(SAMPLES / "rov2_healthy.bin"), load_vehicle("bluerov2"), load_analysis_config())
    assert res.detection.events == [] and not res.model_mismatch
    assert res.verdict.text.startswith("no fault detected")
    assert 0.5 < res.nis_ratio < 2.0


def test_real_sea_log_is_not_called_a_fault(real_logs):
    """The sea-test Heavy log (no fault reported by its owners; uncalibrated vehicle file; the
    ingest's mixer check finds motors whose PWM contradicts the assumed MOT_n_DIRECTION): the
    verdict must say the model does not explain the data, not FAULT."""
    res = run_fdi_n(_frame(real_logs / "ardusub-sea-guided.BIN"), load_vehicle("bluerov2_heavy"),
                    load_analysis_config())
    v = res.verdict.text
    assert not v.startswith("FAULT"), v
    if res.detection.events:
        assert res.model_mismatch and any("mixer check" in r for r in res.mismatch_reasons)


def test_fdi_cli_picks_the_vehicle_the_log_names(capsys):
    import json

    from mares_analyze.main import main

    assert main(["fdi", str(SAMPLES / "heavy_dead_m7.tlog"), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["vehicle"].startswith("BlueROV2 Heavy") and out["verdict"].startswith("FAULT on m7")
    assert out["thrusters"] == [f"m{i}" for i in range(1, 9)]


def test_fdi_trace_of_the_n_thruster_filter(tmp_path, capsys):
    import pandas as pd
    from mares_analyze.main import main

    out = tmp_path / "trace.parquet"
    assert main(["fdi", str(SAMPLES / "rov2_healthy.bin"), "--trace", str(out)]) == 0
    df = pd.read_parquet(out)
    assert {"gamma_m5", "var_gamma_m6", "P_gamma_m5_m6", "innov_depth_m", "f_m1_cmd_n", "nis"} <= set(df.columns)
    assert "trace:" in capsys.readouterr().out


def test_report_shows_the_same_n_thruster_verdict_as_fdi(tmp_path, capsys):
    from mares_analyze.main import main

    log = str(SAMPLES / "heavy_dead_m7.bin")
    assert main(["fdi", log]) == 0
    fdi_line = capsys.readouterr().out.splitlines()[0]
    out = tmp_path / "r.html"
    assert main(["report", log, "-o", str(out)]) == 0
    assert fdi_line.startswith("FAULT on m7") and fdi_line.split(" (95%)")[0] in out.read_text(encoding="utf-8")


def test_report_draws_every_thruster():
    from mares_logs.report.html import _detection, _timeseries_rows
    from mares_logs.report.pipeline import analyze_log

    inputs = analyze_log(SAMPLES / "heavy_dead_m7.bin")
    rows = {r.key: r for r in _timeseries_rows(inputs, _detection(inputs))}
    assert {"thrust_any", "gamma", "delta", "statistic", "innovations", "nis"} <= set(rows)
    assert [t["name"] for t in rows["gamma"].traces] == [f"γ_m{i}" for i in range(1, 9)]
    assert len(rows["thrust_any"].traces) == 8 and all(len(t["x"]) > 100 for t in rows["gamma"].traces)
    # the detection of m7 is marked on δ, and the undecidable stretches are shaded
    marks = [t for t in rows["delta"].traces if t["name"] == "detections"]
    assert marks and marks[0]["text"] == ["m7"] and rows["delta"].shade
