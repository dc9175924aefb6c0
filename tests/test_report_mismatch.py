"""The report shows the FDI stage's MODEL MISMATCH verdict (``FdiResult.model_mismatch``): a log
on which the filter is grossly inconsistent before any event gets "model mismatch", not "FAULT",
in the HTML report, the fleet index, ``--json`` and the rerun recording; a real fault still
reads FAULT.

The real BlueROV2 log ardusub-sea-guided.BIN with the MARES vehicle file is the mismatch case
(the stage flags it: its event needs a thruster stronger than modelled, or the filter is
inconsistent before it); sample_logs/bow_fault_hover.mcap is the real fault.
The cheap single-log cases re-run the sample log with a stricter ``max_nis_ratio`` (below its
measured pre-fault NIS/dof), so the stage's own rule flags it."""

from __future__ import annotations

import contextlib
import io
import json
import re
from pathlib import Path

import pytest
from mares_analyze.main import main

from mares_logs.report import write_report
from mares_logs.report.pipeline import analyze_log
from mares_logs.report.rerun_rec import write_recording

SAMPLE = Path(__file__).resolve().parents[1] / "sample_logs" / "bow_fault_hover.mcap"
SEA = "ardusub-sea-guided.BIN"


def _verdict_section(html: str) -> str:
    m = re.search(r"<section id='verdict'.*?</section>", html, re.S)
    assert m, "the report has a verdict section"
    return m.group(0)


@pytest.fixture(scope="module")
def fleet(real_logs, tmp_path_factory):
    """``mares-analyze report DIR --json`` over a folder holding the real mismatch log (a link,
    never a copy) and the sample log with a real fault."""
    d = tmp_path_factory.mktemp("fleet_logs")
    (d / SEA).symlink_to(real_logs / SEA)
    (d / SAMPLE.name).symlink_to(SAMPLE)
    out = tmp_path_factory.mktemp("fleet_out")
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(["report", str(d), "-o", str(out), "--jobs", "1", "--json", "--quiet"])
    res = json.loads(buf.getvalue())
    assert code == 0, res
    by_name = {Path(e["log"]).name: e for e in res["entries"]}
    return out, by_name


def test_real_bluerov_log_is_a_model_mismatch_not_fault(fleet):
    """The ArduSub sea log is judged with the Heavy's vehicle file and one γ per motor
    (issue 13): every γ near 1 and PWMs that contradict the assumed MOT_n_DIRECTION give
    MODEL MISMATCH with its reasons, never a fault."""
    out, by = fleet
    s = by[SEA]["summary"]
    assert s["status"] == "model_mismatch", s
    assert s.get("faulty_thrusters", []) == []
    assert s["headline"].startswith("MODEL MISMATCH")
    html = (out / by[SEA]["report"]).read_text()
    assert "mixer check" in html and "m1, m2, m3, m4, m5, m6, m7, m8" in html


def test_sample_log_with_a_real_fault_still_reads_fault(fleet):
    out, by = fleet
    s = by[SAMPLE.name]["summary"]
    assert s["status"] == "fault" and s["model_mismatch"] is False
    assert s["faulty_thrusters"] == ["bow"]
    assert s["headline"].startswith("FAULT on bow thruster")
    assert s["model_fit"]["mismatch"] is False and s["model_fit"]["ratio"] <= s["model_fit"]["limit"]
    box = _verdict_section((out / by[SAMPLE.name]["report"]).read_text())
    assert "data-status='fault'" in box and "untrusted" not in box and "MODEL MISMATCH" not in box


def test_fleet_index_shows_both_verdicts(fleet):
    out, by = fleet
    index = (out / "index.html").read_text()
    rows = {Path(e["log"]).name: re.search(rf"<tr class='st-(\w+)'><td><a href='./{re.escape(e['report'])}'>"
                                           r".*?</tr>", index, re.S) for e in by.values()}
    sea, bow = rows[SEA], rows[SAMPLE.name]
    # the ArduSub log is judged per motor with the Heavy's file: a model mismatch, not a fault
    assert sea and sea.group(1) == "model_mismatch"
    assert "FAULT" not in sea.group(0) and "<td>—</td>" in sea.group(0)  # no faulty thruster named
    assert bow and bow.group(1) == "fault"
    assert "data-sort='fault'><b>FAULT</b>" in bow.group(0) and "<td>bow</td>" in bow.group(0)
    assert "1 FAULT" in index


@pytest.fixture(scope="module")
def strict(tmp_path_factory):
    """The sample log with max_nis_ratio set below its measured pre-fault NIS/dof (1.03)."""
    d = tmp_path_factory.mktemp("strict")
    cfg = d / "strict.toml"
    cfg.write_text("[detector]\nmax_nis_ratio = 1.01\n")
    return cfg, analyze_log(SAMPLE, analysis=cfg)


def test_report_inputs_carry_the_stage_result(strict):
    _, inputs = strict
    assert inputs.fdi is not None and inputs.fdi.model_mismatch
    assert inputs.verdict is inputs.fdi.verdict  # the report renders the stage's own verdict
    fit = inputs.verdict.model_fit
    assert fit.mismatch and fit.nis_ratio == inputs.fdi.model_fit.ratio and fit.limit == 1.01
    assert inputs.fdi.nis_mismatch and inputs.fdi.implausible_events == []  # the NIS reason alone: γ_b ≈ 2
    assert len(inputs.verdict.reasons) == 1 and "mean NIS/dof" in inputs.verdict.reasons[0]
    assert fit.scope == "before the first event"
    assert inputs.fdi.detection.events  # the detector did flag the bow, but the verdict does not trust it


def test_report_of_inputs_shows_the_stage_verdict(strict, tmp_path):
    _, inputs = strict
    summ = write_report(inputs, tmp_path / "r.html")
    assert summ.status == "model_mismatch" and summ.faulty_thrusters == []
    assert summ.model_fit["ratio"] == inputs.fdi.model_fit.ratio
    box = _verdict_section((tmp_path / "r.html").read_text())
    assert "(before the first event, " in box and "model mismatch above 1.01" in box
    assert "Reason: mean NIS/dof" in box and "push harder" not in box


def test_rerun_recording_carries_the_verdict(strict, tmp_path):
    _, inputs = strict
    from rerun.chunk import RrdReader

    path = tmp_path / "dive.rrd"
    counts = write_recording(inputs, path)
    texts: dict[str, list[str]] = {}
    levels: dict[str, list[str]] = {}
    for chunk in RrdReader(path).stream().collect().stream().to_chunks():
        if chunk.entity_path in ("/fdi/verdict", "/fdi/events") and not chunk.is_static:
            d = chunk.to_record_batch().to_pydict()
            texts.setdefault(chunk.entity_path, []).extend(t[0] for t in d["TextLog:text"])
            levels.setdefault(chunk.entity_path, []).extend(x[0] for x in d["TextLog:level"])
    assert texts["/fdi/verdict"][0].startswith("MODEL MISMATCH")
    assert counts["/fdi/verdict"] == len(texts["/fdi/verdict"]) >= 3
    assert set(levels["/fdi/verdict"]) == {"WARN"}
    assert any("mean NIS/dof" in t for t in texts["/fdi/verdict"])
    events = texts["/fdi/events"]
    assert events and all(t.startswith("NOT TRUSTED (model mismatch)") for t in events)


def test_report_and_view_json_carry_the_verdict(strict, tmp_path, capsys):
    cfg, _ = strict
    code = main(["report", str(SAMPLE), "--config", str(cfg), "-o", str(tmp_path / "r.html"), "--json",
                 "--quiet"])
    rep = json.loads(capsys.readouterr().out)
    assert code == 0 and rep["status"] == "model_mismatch" and rep["model_mismatch"] is True
    assert rep["faulty_thrusters"] == [] and rep["model_fit"]["limit"] == 1.01
    code = main(["view", str(SAMPLE), "--config", str(cfg), "-o", str(tmp_path / "v.rrd"), "--json"])
    view = json.loads(capsys.readouterr().out)
    assert code == 0 and view["status"] == "model_mismatch" and view["headline"] == rep["headline"]
    assert view["model_fit"] == rep["model_fit"]
    # the shipped limit: the same log is a fault, in both outputs
    code = main(["view", str(SAMPLE), "-o", str(tmp_path / "w.rrd"), "--json"])
    assert code == 0 and json.loads(capsys.readouterr().out)["status"] == "fault"
