"""Issue 17: a damaged input is never shown as clean. The single-log report carries a warning
under the verdict's headline (not only in the data-quality table) and the fleet index (HTML
and --json) flags each damaged log with its count; an intact log shows neither. Tested on the
real damaged files in ../shared/real_logs (skipped without them) and a shipped clean sample."""

from __future__ import annotations

import json
import re
import shutil

from mares_analyze.main import main

from mares_logs.ingest.damage import damage_summary
from mares_logs.report.fleet import FleetEntry, render_index

HEALTHY = "sample_logs/healthy_dive.mcap"
# the truncated ArduPlane log has no built-in mapping (it is no vehicle this tool knows): map its
# barometer and attitude so that it ingests and its truncation reaches the report
PLANE_MAPPING = """[mapping]
name = "plane-test"
formats = ["dataflash"]

[[column]]
name = "depth_m"
source = "BARO"
field = "Alt"
sign = -1.0

[[column]]
name = "pitch_rad"
source = "ATT"
field = "Pitch"
unit = "deg"
"""


def _headline_area(html: str) -> str:
    """From the verdict's headline to the end of its box (the first screen)."""
    m = re.search(r"<section id='verdict'.*?</section>", html, re.S)
    assert m, "no verdict box"
    return m.group(0)


def _report(args, capsys) -> tuple[int, dict, str]:
    code = main(["report", *args, "--json"])
    out = json.loads(capsys.readouterr().out)
    return code, out, open(out["path"], encoding="utf-8").read()


def test_badcrc_tlog_report_warns_in_headline(real_logs, tmp_path, capsys):
    code, js, html = _report([str(real_logs / "ardusub-badcrc.tlog"), "-o", str(tmp_path / "r.html")], capsys)
    assert code == 0
    assert js["damaged"] is True and js["damage_count"] == 1967 and js["truncated"] is False
    assert any("bad_crc 1967" in w for w in js["damage"])
    head = _headline_area(html)
    assert "id='input-damage'" in head and "data-damage-count='1967'" in head
    assert "INPUT DAMAGED: 1,967 damaged records" in head
    assert "bad_crc 1967" in head
    # shown once under the headline, not repeated as a caveat; still in the title and the quality box
    assert "Caveat: input damaged" not in html
    assert "[input damaged]</title>" in html
    assert re.search(r"<section id='quality' class='box warn'>", html)


def test_truncated_bin_report_warns_in_headline(real_logs, tmp_path, capsys):
    mapping = tmp_path / "plane.toml"
    mapping.write_text(PLANE_MAPPING, encoding="utf-8")
    code, js, html = _report([str(real_logs / "arduplane-truncated.BIN"), "--mapping", str(mapping),
                              "-o", str(tmp_path / "r.html")], capsys)
    assert js["status"] == "not_analysed"  # no thrusters: the warning must still be there
    assert js["damaged"] is True and js["truncated"] is True
    head = _headline_area(html)
    assert "INPUT DAMAGED" in head and "truncated" in head
    assert "reading stopped at byte 65512" in head


def test_truncated_bin_text_output_warns(real_logs, tmp_path, capsys):
    mapping = tmp_path / "plane.toml"
    mapping.write_text(PLANE_MAPPING, encoding="utf-8")
    main(["report", str(real_logs / "arduplane-truncated.BIN"), "--mapping", str(mapping),
          "-o", str(tmp_path / "r.html")])
    assert "WARNING: INPUT DAMAGED" in capsys.readouterr().out


def test_clean_sample_shows_no_damage(repo, tmp_path, capsys):
    code, js, html = _report([str(repo / HEALTHY), "-o", str(tmp_path / "r.html")], capsys)
    assert code == 0
    assert js["damaged"] is False and js["damage_count"] == 0 and js["damage"] == []
    assert "input-damage" not in html and "INPUT DAMAGED" not in html and "[input damaged]" not in html


def test_fleet_index_flags_damaged_logs(real_logs, repo, tmp_path, capsys):
    logs = tmp_path / "logs"
    logs.mkdir()
    shutil.copy(real_logs / "ardusub-badcrc.tlog", logs)
    shutil.copy(real_logs / "arduplane-truncated.BIN", logs)  # no mapping fits: listed as unreadable
    shutil.copy(repo / HEALTHY, logs)
    out = tmp_path / "out"
    main(["report", str(logs), "-o", str(out), "--jobs", "1", "--json"])
    res = json.loads(capsys.readouterr().out)
    assert res["damaged"] == 1
    by = {e["log"].split("/")[-1]: e for e in res["entries"]}
    bad = by["ardusub-badcrc.tlog"]["summary"]
    assert bad["damaged"] is True and bad["damage_count"] == 1967
    clean = by["healthy_dive.mcap"]["summary"]
    assert clean["damaged"] is False and clean["damage_count"] == 0
    trunc = by["arduplane-truncated.BIN"]
    assert trunc["error"] and "damaged file" in trunc["error"]  # never a clean row
    index = (out / "index.html").read_text()
    assert "<th>input</th>" in index and "1 with damaged input" in index
    rows = {m.group(1): m.group(0) for m in re.finditer(r"<tr class='st-[^']*'>.*?>([^<>]+)</a>.*?</tr>", index)}
    assert "DAMAGED" in rows["ardusub-badcrc.tlog"] and "1,967 skipped" in rows["ardusub-badcrc.tlog"]
    assert "data-damage-count='1967'" in rows["ardusub-badcrc.tlog"]
    assert "DAMAGED" not in rows["healthy_dive.mcap"] and ">intact<" in rows["healthy_dive.mcap"]
    failed = index[index.index("id='failed'"):]
    assert "arduplane-truncated.BIN" in failed and "damaged file" in failed
    # the results dataset carries it too, for scripts that never open the index
    import pandas as pd

    ds = pd.read_parquet(out / "results")
    dmg = ds.groupby(ds["log"].str.split("/").str[-1])[["input_damaged", "input_damage_count"]].first()
    assert bool(dmg.loc["ardusub-badcrc.tlog", "input_damaged"]) and dmg.loc["ardusub-badcrc.tlog",
                                                                                "input_damage_count"] == 1967
    assert not bool(dmg.loc["healthy_dive.mcap", "input_damaged"])
    # the damaged log's own report warns too
    assert "id='input-damage'" in (out / by["ardusub-badcrc.tlog"]["report"]).read_text()
    assert "input-damage" not in (out / by["healthy_dive.mcap"]["report"]).read_text()
    # the text output flags it as well
    main(["report", str(logs), "-o", str(out), "--jobs", "1"])
    text = capsys.readouterr().out
    assert re.search(r"ardusub-badcrc.tlog: .*\[INPUT DAMAGED: 1,967 skipped\]", text)
    assert not re.search(r"healthy_dive.mcap: .*DAMAGED", text)


def test_fleet_index_flags_truncation(real_logs, tmp_path, capsys):
    logs = tmp_path / "logs"
    logs.mkdir()
    shutil.copy(real_logs / "arduplane-truncated.BIN", logs)
    mapping = tmp_path / "plane.toml"
    mapping.write_text(PLANE_MAPPING, encoding="utf-8")
    out = tmp_path / "out"
    main(["report", str(logs), "-o", str(out), "--jobs", "1", "--mapping", str(mapping), "--json"])
    res = json.loads(capsys.readouterr().out)
    s = res["entries"][0]["summary"]
    assert res["damaged"] == 1 and s["damaged"] is True and s["truncated"] is True
    index = (out / "index.html").read_text()
    assert "DAMAGED</b> truncated" in index


# -- without the real logs ----------------------------------------------------------------

def test_damage_summary_counts():
    assert damage_summary({}) == {"damaged": False, "damage_count": 0, "truncated": False, "damage": []}
    rep = {"decode": {"skipped": {"bad_crc": 5, "unknown_msgid": 9}, "stopped_early": True, "stopped_at_byte": 10},
           "time": {"depth_m": {"outlier_times": 2}, "pitch_rad": {"outlier_times": 2}},
           "mapping": {"columns": [{"column": "depth_m", "out_of_bounds": 3}]}}
    d = damage_summary(rep)
    assert d["damaged"] and d["truncated"] and d["damage_count"] == 5 + 2 + 3  # unknown_msgid is no damage
    assert len(d["damage"]) == 4


def test_index_marks_damaged_intact_and_unchecked():
    base = {"status": "no_fault", "headline": "no fault", "duration_s": 10.0, "peak_delta": 1.0}
    entries = [FleetEntry(log="/r/a.mcap", report="a.html", summary={**base, **damage_summary({})}),
               FleetEntry(log="/r/b.tlog", report="b.html",
                          summary={**base, **damage_summary({"decode": {"skipped": {"bad_crc": 7}}})}),
               FleetEntry(log="/r/c.mcap", report="c.html", summary=dict(base))]  # a run before issue 17
    index = render_index(entries, "/r")
    rows = re.findall(r"<tr class='st-no_fault'>.*?</tr>", index)
    assert ">intact<" in rows[0] and "DAMAGED" not in rows[0]
    assert "DAMAGED</b> 7 skipped" in rows[1] and "bad_crc 7" in rows[1]
    assert "not checked" in rows[2]
    assert "1 with damaged input" in index
