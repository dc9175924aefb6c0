"""The report with the later stages' real results: the replay comparison (simulated versus
recorded) and the model-error diagnosis. Each test needs its stage in this build."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from mares_analyze.main import main

SAMPLE = Path(__file__).resolve().parents[1] / "sample_logs" / "bow_fault_hover.mcap"


def test_report_compare_renders_the_replay(tmp_path, capsys):
    pytest.importorskip("mares_logs.analysis.replay", reason="the replay stage is not in this build")
    from mares_logs.report import render
    from mares_logs.report.pipeline import analyze_log

    inputs = analyze_log(SAMPLE, compare=True)
    assert inputs.comparison is not None
    html = render(inputs)
    section = html[html.index("id='comparison'"):html.index("id='diagnosis'")]
    assert "plot-comparison" in section and "RMSE" in section and "as_recorded" in section
    assert main(["report", str(SAMPLE), "-o", str(tmp_path / "c.html"), "--compare", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["status"] == "fault"
    assert main(["view", str(SAMPLE), "-o", str(tmp_path / "c.rrd"), "--compare", "--json"]) == 0
    entities = json.loads(capsys.readouterr().out)["entities"]
    assert "/sim/nav/depth_m" in entities and "/sim_2/nav/depth_m" in entities


def test_report_diagnose_renders_the_findings():
    pytest.importorskip("mares_logs.analysis.diagnose", reason="the diagnosis stage is not in this build")
    from mares_logs.report import render
    from mares_logs.report.pipeline import analyze_log

    inputs = analyze_log(SAMPLE, diagnose=True)
    assert inputs.diagnosis is not None or inputs.skipped.get("diagnosis")
    html = render(inputs)
    section = html[html.index("id='diagnosis'"):html.index("id='log-events'")]
    assert "No model-error diagnosis was run" not in section
