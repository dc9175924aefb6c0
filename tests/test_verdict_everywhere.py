"""One verdict, computed once (issue 15): the same log gives the same verdict string in all five
outputs: ``fdi`` text (first line), ``fdi --json`` (``verdict``), the HTML report (headline), the
fleet index and the rerun recording (``/fdi/verdict``), and the same configuration hash in fdi,
fdi --json, report (provenance and --json) and view --json."""

from __future__ import annotations

import html
import json
import re
from pathlib import Path

import pytest
from mares_analyze.main import main

SAMPLES = Path(__file__).resolve().parents[1] / "sample_logs"
#: the paper stage with a fault, a healthy one, the N-thruster stage with a fault and without
LOGS = ["bow_fault_hover.mcap", "healthy_dive.mcap", "heavy_dead_m7.bin", "rov2_healthy.tlog"]


def _rerun_verdict(path: Path) -> str:
    from rerun.chunk import RrdReader

    for chunk in RrdReader(path).stream().collect().stream().to_chunks():
        if chunk.entity_path == "/fdi/verdict" and not chunk.is_static:
            return chunk.to_record_batch().to_pydict()["TextLog:text"][0][0]
    raise AssertionError("no /fdi/verdict in the recording")


def _outputs(log: Path, tmp: Path, capsys) -> dict[str, str]:
    out: dict[str, str] = {}
    hashes: dict[str, str] = {}
    assert main(["fdi", str(log), "-q"]) == 0
    text = capsys.readouterr().out
    out["fdi"] = text.splitlines()[0]
    hashes["fdi"] = re.search(r"config hash:? ([0-9a-f]{12})", text).group(1)
    assert main(["fdi", str(log), "--json", "-q"]) == 0
    js = json.loads(capsys.readouterr().out)
    out["fdi --json"] = js["verdict"]
    assert js["verdict_detail"]["text"] == js["verdict"] and js["verdict_detail"]["kind"] == js["status"]
    hashes["fdi --json"] = js["config_hash"]
    page = tmp / f"{log.name}.html"
    assert main(["report", str(log), "-o", str(page), "--json", "-q"]) == 0
    rep = json.loads(capsys.readouterr().out)
    m = re.search(r"<h2 class='verdict-text'>(.*?)</h2>", page.read_text(encoding="utf-8"), re.S)
    out["report"] = html.unescape(m.group(1))
    assert rep["headline"] == out["report"] and rep["verdict"]["text"] == out["report"]
    hashes["report --json"] = rep["config_hash"]
    prov = re.search(r"<th>configuration hash</th><td><code>([0-9a-f]+)</code>", page.read_text(encoding="utf-8"))
    hashes["report provenance"] = prov.group(1)
    rrd = tmp / f"{log.name}.rrd"
    assert main(["view", str(log), "-o", str(rrd), "--json", "-q"]) == 0
    view = json.loads(capsys.readouterr().out)
    out["rerun"] = _rerun_verdict(rrd)
    assert view["headline"] == out["rerun"]
    hashes["view --json"] = view["config_hash"]
    return out, hashes


@pytest.fixture(scope="module")
def fleet_index(tmp_path_factory):
    d = tmp_path_factory.mktemp("fleet_logs")
    for name in LOGS:
        (d / name).symlink_to(SAMPLES / name)
    out = tmp_path_factory.mktemp("fleet_out")
    assert main(["report", str(d), "-o", str(out), "--jobs", "1", "-q"]) == 0
    return html.unescape((out / "index.html").read_text(encoding="utf-8"))


@pytest.mark.parametrize("name", LOGS)
def test_the_same_verdict_string_in_all_five_outputs(name, fleet_index, tmp_path, capsys):
    outs, hashes = _outputs(SAMPLES / name, tmp_path, capsys)
    first = outs["fdi"]
    assert all(v == first for v in outs.values()), outs
    assert first in fleet_index, (name, first)
    assert len(set(hashes.values())) == 1, hashes  # one configuration hash for the run, everywhere


def test_the_verdicts_differ_between_logs_so_the_comparison_means_something(fleet_index):
    from mares_logs.pipeline import run_pipeline

    texts = {n: run_pipeline(SAMPLES / n).verdict.text for n in LOGS}
    assert len(set(texts.values())) == len(LOGS), texts
    assert texts["bow_fault_hover.mcap"].startswith("FAULT on bow thruster")
    assert texts["heavy_dead_m7.bin"].startswith("FAULT on m7")
    assert texts["healthy_dive.mcap"].startswith("no fault detected")


def test_config_hash_does_not_depend_on_the_install_path(tmp_path):
    """The same configuration read from another folder (another install) has the same hash."""
    import shutil

    from mares_logs.config import packaged_data
    from mares_logs.estimation import load_analysis_config
    from mares_logs.ingest import load_input
    from mares_logs.pipeline import fdi_stage
    from mares_logs.vehicle import load_vehicle

    for name in ("analysis.toml", "vehicle_mares.toml"):
        shutil.copy(packaged_data(name), tmp_path / name)
    frame = load_input(SAMPLES / "healthy_dive.mcap")
    here = fdi_stage(frame, load_vehicle(), load_analysis_config())
    there = fdi_stage(frame, load_vehicle(tmp_path / "vehicle_mares.toml"),
                      load_analysis_config(tmp_path / "analysis.toml"))
    assert there.trace.config["vehicle_source"] != here.trace.config["vehicle_source"]  # recorded, different
    assert there.config_hash == here.config_hash
    # and a changed value changes it
    (tmp_path / "analysis.toml").write_text((tmp_path / "analysis.toml").read_text().replace(
        "delta_threshold = 3.0", "delta_threshold = 3.5"))
    other = fdi_stage(frame, load_vehicle(), load_analysis_config(tmp_path / "analysis.toml"))
    assert other.config_hash != here.config_hash
