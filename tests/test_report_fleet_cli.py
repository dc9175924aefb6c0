"""``mares-analyze report`` on one log and on a folder (fleet index), and ``view``, end to end:
simulated dives saved as frames go through the real EKF and detector."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from _sim_helpers import small_mission
from mares_analyze.main import main

from mares_logs.frame import Signal, assemble, save_frame
from mares_logs.sim import simulate


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    d = tmp_path_factory.mktemp("logs")
    fault = small_mission(50.0, faults=[{"thruster": "bow", "kind": "dead", "onset_s": 20.0}])
    save_frame(simulate(fault).frame, d / "bow_dead.parquet")
    save_frame(simulate(small_mission(30.0)).frame, d / "sub" / "healthy.parquet")
    (d / "broken.mcap").write_bytes(b"\x89MCAP0\r\n" + b"\x00garbage" * 50)
    return d


def test_fleet_reports_every_readable_log_and_lists_the_rest(logs, tmp_path, capsys):
    out = tmp_path / "reports"
    code = main(["report", str(logs), "-o", str(out), "--jobs", "2", "--json"])
    res = json.loads(capsys.readouterr().out)
    assert code == 2  # one log could not be read: the exit code says so, the others still got reports
    assert res["reports"] == 2 and res["failed"] == 1
    by_name = {e["log"].split("/")[-1]: e for e in res["entries"]}
    assert by_name["broken.mcap"]["error"].startswith(str(logs / "broken.mcap"))
    assert by_name["bow_dead.parquet"]["summary"]["status"] == "fault"
    assert by_name["bow_dead.parquet"]["summary"]["faulty_thrusters"] == ["bow"]
    assert by_name["healthy.parquet"]["summary"]["status"] == "no_fault"
    index = (out / "index.html").read_text()
    links = re.findall(r"<a href='([^']+)'", index)
    assert sorted(links) == ["./bow_dead.parquet.html", "./sub__healthy.parquet.html"]
    assert all((out / link).exists() for link in links)
    assert "broken.mcap" in index and "Logs that could not be read (1)" in index
    assert "<script src" not in index


def test_fleet_names_are_unique_and_links_are_relative(logs, tmp_path, capsys):
    """Issue 17 item 3: 'a/b' and 'a__b' both became a__b.parquet.html (the FAULT row linked
    to the healthy report); a log named 'javascript:alert(1)' became a javascript: link."""
    import shutil
    from urllib.parse import unquote

    d = tmp_path / "logs"
    (d / "a").mkdir(parents=True)
    shutil.copy(logs / "bow_dead.parquet", d / "a" / "b.parquet")
    shutil.copy(logs / "sub" / "healthy.parquet", d / "a__b.parquet")
    shutil.copy(logs / "sub" / "healthy.parquet", d / "javascript:alert(1).parquet")
    out = tmp_path / "reports"
    assert main(["report", str(d), "-o", str(out), "--jobs", "1", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    reports = {e["log"].removeprefix(str(d) + "/"): e["report"] for e in res["entries"]}
    assert len(set(reports.values())) == 3
    index = (out / "index.html").read_text()
    rows = re.findall(r"<tr class='st-(\w+)'><td><a href='([^']+)'>([^<]+)</a>", index)
    assert len(rows) == 3
    for status, href, name in rows:
        assert href.startswith("./") and ":" not in href, href
        report = out / unquote(href)
        assert report.exists()
        want = "fault" if name == "a/b.parquet" else "no_fault"
        assert status == want, (name, status)
        assert ("FAULT on bow thruster" in report.read_text()) == (want == "fault"), (name, href)


def test_single_log_report_and_view(logs, tmp_path, capsys):
    log = logs / "bow_dead.parquet"
    assert main(["report", str(log), "-o", str(tmp_path / "r.html"), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["status"] == "fault" and s["faulty_thrusters"] == ["bow"]
    assert s["peak_delta"] > s["threshold"]
    html = (tmp_path / "r.html").read_text()
    assert "FAULT on bow thruster" in html
    assert main(["view", str(log), "-o", str(tmp_path / "r.rrd"), "--json"]) == 0
    v = json.loads(capsys.readouterr().out)
    assert (tmp_path / "r.rrd").stat().st_size > 10_000
    assert {"/nav/depth_m", "/ekf/gamma/bow", "/fdi/delta", "/fdi/events"} <= set(v["entities"])
    assert v["spawned"] is False


def test_log_without_thrusters_gets_a_report_saying_why(tmp_path, capsys):
    t = np.arange(0.0, 30.0, 0.1)
    frame, _ = assemble([Signal("depth_m", t, 1.0 + 0.1 * np.sin(t)), Signal("pitch_rad", t, 0.0 * t)])
    save_frame(frame, tmp_path / "nav_only.parquet")
    assert main(["report", str(tmp_path / "nav_only.parquet"), "-o", str(tmp_path / "n.html"), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["status"] == "not_analysed"
    html = (tmp_path / "n.html").read_text()
    assert "Fault analysis not run" in html and "thrust_stern_n" in html


def test_missing_input_is_one_line_exit_2(tmp_path, capsys):
    assert main(["report", str(tmp_path / "nope.mcap")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "nope.mcap" in err[0]
    assert main(["report", str(tmp_path), "-o", str(tmp_path / "o")]) == 2  # a folder with no logs
    assert "no logs found" in capsys.readouterr().err


def test_view_spawn_without_a_display_writes_the_file_and_says_so(logs, tmp_path, capsys, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr("sys.platform", "linux")
    out = tmp_path / "s.rrd"
    assert main(["view", str(logs / "sub" / "healthy.parquet"), "-o", str(out), "--spawn"]) == 0
    cap = capsys.readouterr()
    assert out.stat().st_size > 10_000
    assert "no display" in cap.err and str(out) in cap.err
    assert "entities" in cap.out


def test_fleet_reports_share_one_plotly_js_single_reports_inline_it(logs, tmp_path, capsys):
    """A fleet of reports does not carry plotly.js (4.8 MB) once per report; one report stays
    self-contained (opens offline from an e-mail)."""
    out = tmp_path / "fleet"
    assert main(["report", str(logs), "-o", str(out), "--jobs", "1", "--quiet"]) in (0, 2)
    js = out / "plotly.min.js"
    assert js.stat().st_size > 1_000_000
    reports = [p for p in out.glob("*.html") if p.name != "index.html"]
    assert reports
    for r in reports:
        text = r.read_text()
        assert "<script src='plotly.min.js'>" in text and len(text) < js.stat().st_size / 2
    single = tmp_path / "one.html"
    assert main(["report", str(logs / "bow_dead.parquet"), "-o", str(single), "--quiet"]) == 0
    text = single.read_text()
    assert "src='plotly.min.js'" not in text and len(text) > js.stat().st_size
