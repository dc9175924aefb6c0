"""``fdi``/``report --fail-on fault|mismatch|undecidable``: documented exit codes 3, 4, 5 (README
"Exit codes") on the shipped samples: bow_fault_hover is a FAULT, healthy_dive is no fault.

Model mismatch and undecidable are produced with the stage's own rules: a stricter
``max_nis_ratio`` than the sample's pre-fault NIS/dof (1.03), and an idle force no command
reaches (every stretch idle)."""

from __future__ import annotations

import argparse
import contextlib
import io
import json
from pathlib import Path

import pytest
from mares_analyze.commands._common import fail_on_code
from mares_analyze.main import main

SAMPLES = Path(__file__).resolve().parents[1] / "sample_logs"
FAULT = str(SAMPLES / "bow_fault_hover.mcap")
HEALTHY = str(SAMPLES / "healthy_dive.mcap")
ALL = "fault,mismatch,undecidable"


def _run(argv):
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(argv)
    return code, out.getvalue()


@pytest.fixture(scope="module")
def configs(tmp_path_factory):
    d = tmp_path_factory.mktemp("fail_on")
    (d / "strict.toml").write_text("[detector]\nmax_nis_ratio = 1.01\n")
    (d / "idle.toml").write_text("[detector]\nidle_force_n = 1000.0\n")
    return {"strict": str(d / "strict.toml"), "idle": str(d / "idle.toml")}


def test_fdi_fault_sample_exits_3_only_when_asked():
    code, out = _run(["fdi", FAULT, "--fail-on", "fault"])
    assert code == 3 and out.startswith("FAULT on bow thruster")
    assert _run(["fdi", FAULT])[0] == 0
    assert _run(["fdi", FAULT, "--fail-on", "mismatch,undecidable"])[0] == 0


def test_fdi_healthy_sample_exits_0_and_json_carries_the_status():
    code, out = _run(["fdi", HEALTHY, "--fail-on", ALL, "--json"])
    assert code == 0
    assert json.loads(out)["status"] == "no_fault"


def test_fdi_model_mismatch_exits_4_and_is_not_a_fault(configs):
    code, out = _run(["fdi", FAULT, "--config", configs["strict"], "--fail-on", "mismatch", "--fail-on", "fault"])
    assert code == 4 and out.startswith("MODEL MISMATCH")
    assert _run(["fdi", FAULT, "--config", configs["strict"], "--fail-on", "fault"])[0] == 0


def test_fdi_undecidable_exits_5(configs):
    code, out = _run(["fdi", HEALTHY, "--config", configs["idle"], "--fail-on", ALL])
    assert code == 5 and out.startswith("UNDECIDABLE")


def test_report_fault_and_healthy(tmp_path):
    assert _run(["report", FAULT, "-o", str(tmp_path / "f.html"), "--quiet", "--fail-on", "fault"])[0] == 3
    assert (tmp_path / "f.html").stat().st_size > 0  # the report is still written
    assert _run(["report", HEALTHY, "-o", str(tmp_path / "h.html"), "--quiet", "--fail-on", ALL])[0] == 0


def test_fail_on_unknown_word_is_a_usage_error(capsys):
    assert main(["fdi", FAULT, "--fail-on", "faults"]) == 2
    assert "--fail-on" in capsys.readouterr().err


def test_most_serious_verdict_wins():
    args = argparse.Namespace(fail_on=[["undecidable", "mismatch"], ["fault"]])
    assert fail_on_code(args, ["no_fault", "undecidable", "model_mismatch", "fault"]) == 3
    assert fail_on_code(args, ["undecidable", "model_mismatch"]) == 4
    assert fail_on_code(args, ["not_analysed"]) == 5
    assert fail_on_code(argparse.Namespace(fail_on=[]), ["fault"]) == 0


def test_report_folder_gates_on_any_log(tmp_path):
    logs = tmp_path / "logs"
    logs.mkdir()
    for p in (FAULT, HEALTHY):
        (logs / Path(p).name).symlink_to(p)
    (logs / "broken.mcap").write_bytes(b"not a log")
    out = str(tmp_path / "out")
    assert _run(["report", str(logs), "-o", out, "--jobs", "1", "--quiet", "--fail-on", "fault"])[0] == 3
    # no asked-for verdict: the unreadable log still gives 2
    assert _run(["report", str(logs), "-o", out, "--jobs", "1", "--quiet", "--fail-on", "undecidable"])[0] == 2


def test_fdi_any_layout_rov_samples():
    """BlueROV2 Heavy with m7 dead is a FAULT (one γ per thruster); the healthy BlueROV2 is not."""
    code, out = _run(["fdi", str(SAMPLES / "heavy_dead_m7.tlog"), "--fail-on", "fault", "--json"])
    d = json.loads(out)
    assert code == 3 and d["status"] == "fault" and d["schema"] == "mares-analyze.fdi.any_layout"
    assert _run(["fdi", str(SAMPLES / "rov2_healthy.tlog"), "--fail-on", "fault,mismatch"])[0] == 0
