"""CSV and Parquet tables as logs (issue 20): written by pandas with a simulated dive in
non-SI units and several time notations (seconds, milliseconds, ISO, clock-of-day across
midnight), ingested back through a mapping that declares the time column and the units;
bad rows counted; bad files one line. Also: info on an MCAP whose encoding has no decoder."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from _fdi_helpers import sim
from mares_analyze.main import main

from mares_logs.ingest import describe_log, open_log

DEG = np.pi / 180


@pytest.fixture(scope="module")
def dive():
    return sim(duration_s=30.0)


def _mapping(tmp_path, decoder: str, tables=("nav", "nav")) -> str:
    p = tmp_path / "csv.toml"
    p.write_text(f"""[mapping]
name = "lab-csv"
formats = ["csv", "parquet"]

[decoder]
{decoder}

[[column]]
name = "depth_m"
source = "{tables[0]}"
field = "depth_cm"
unit = "cm"

[[column]]
name = "pitch_rad"
source = "{tables[1]}"
field = "pitch_deg"
unit = "deg"

[[column]]
name = "pitch_rate_rad_s"
source = "{tables[1]}"
field = "q_dps"
unit = "deg/s"
""", encoding="utf-8")
    return str(p)


def _nav(res) -> tuple[pd.DataFrame, np.ndarray]:
    """Depth and attitude at the depth sensor's times, in cm and degrees."""
    d, a = res.samples["depth"], res.samples["attitude"]
    idx = np.searchsorted(a["t_ns"], d["t_ns"]).clip(0, a["t_ns"].size - 1)
    t_s = (d["t_ns"] - d["t_ns"][0]) * 1e-9
    df = pd.DataFrame({"depth_cm": d["depth_m"] * 100.0, "pitch_deg": a["pitch_rad"][idx] / DEG,
                       "q_dps": a["pitch_rate_rad_s"][idx] / DEG})
    return df, t_s, idx


def _check(fr, res, idx):
    d, a = res.samples["depth"], res.samples["attitude"]
    assert np.allclose(fr.series("depth_m")[1], d["depth_m"], atol=1e-12)
    assert np.allclose(fr.series("pitch_rad")[1], a["pitch_rad"][idx], atol=1e-12)
    assert np.allclose(fr.series("pitch_rate_rad_s")[1], a["pitch_rate_rad_s"][idx], atol=1e-12)
    t = fr.series("depth_m")[0]
    assert np.allclose(t, (d["t_ns"] - d["t_ns"][0]) * 1e-9, atol=1e-5)


@pytest.mark.parametrize("notation", ["s", "ms", "iso", "clock"])
def test_csv_round_trip_with_each_time_notation(dive, tmp_path, notation):
    df, t_s, idx = _nav(dive)
    start = pd.Timestamp("2026-03-01 23:59:50", tz="UTC")  # clock-of-day passes midnight
    if notation == "s":
        df.insert(0, "time", t_s)
        dec = 'time_column = "time"\ntime_unit = "s"'
    elif notation == "ms":
        df.insert(0, "stamp_ms", t_s * 1000.0)
        dec = 'time_column = "stamp_ms"\ntime_unit = "ms"'
    elif notation == "iso":
        df.insert(0, "when", [(start + pd.Timedelta(seconds=float(x))).isoformat() for x in t_s])
        dec = 'time_column = "when"\ntime_unit = "iso"'
    else:
        df.insert(0, "clock", [(start + pd.Timedelta(seconds=float(x))).strftime("%H:%M:%S.%f") for x in t_s])
        dec = 'time_column = "clock"\ntime_unit = "clock"\ndate = "2026-03-01"'
    p = tmp_path / "nav.csv"
    df.to_csv(p, index=False)
    res = open_log(p, mapping=_mapping(tmp_path, dec))
    assert res.format == "csv"
    _check(res.frame, dive, idx)
    if notation in ("iso", "clock"):
        assert res.frame.meta.start_time_unix_s == pytest.approx(start.timestamp(), abs=1e-6)
    if notation == "clock":
        assert any("midnight" in n for n in res.raw_report.notes)


def test_parquet_file_and_a_folder_of_tables(dive, tmp_path):
    df, t_s, idx = _nav(dive)
    df.insert(0, "t_s", t_s)  # found without a time_column: a usual name
    p = tmp_path / "nav.parquet"
    df.to_parquet(p)
    res = open_log(p, mapping=_mapping(tmp_path, ""))
    assert res.format == "parquet"
    _check(res.frame, dive, idx)
    # a folder: one table per file, the file's stem is the table name
    folder = tmp_path / "export"
    folder.mkdir()
    df[["t_s", "depth_cm"]].to_csv(folder / "baro.csv", index=False)
    df[["t_s", "pitch_deg", "q_dps"]].to_csv(folder / "ahrs.csv", index=False)
    res = open_log(folder, mapping=_mapping(tmp_path, "", ("baro", "ahrs")))
    _check(res.frame, dive, idx)
    assert {c["name"] for c in describe_log(folder)["channels"]} == {"ahrs", "baro"}


def test_bad_rows_are_counted_not_fatal(dive, tmp_path):
    df, t_s, idx = _nav(dive)
    df.insert(0, "time", [repr(float(x)) for x in t_s])
    df.loc[5, "time"] = "garbage"
    df["depth_cm"] = df["depth_cm"].astype(object)
    df.loc[7, "depth_cm"] = "n/a"
    p = tmp_path / "nav.csv"
    df.to_csv(p, index=False)
    res = open_log(p, mapping=_mapping(tmp_path, 'time_column = "time"'))
    rep = res.raw_report
    assert rep.skipped == {"non_numeric_value": 1, "bad_time": 1}
    z = res.frame.series("depth_m")[1]
    assert z.size == len(df) - 2  # the row without time, and the depth that is not a number
    assert res.mapping_report.columns[0].invalid == 1


def test_csv_problems_are_one_line(tmp_path, capsys):
    p = tmp_path / "x.csv"
    p.write_text("a,b\n1,2\n3,4\n", encoding="utf-8")
    assert main(["ingest", str(p), "-o", str(tmp_path / "o.parquet")]) != 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "x.csv" in err[0] and "time_column" in err[0]
    assert main(["info", str(p), "-O", "time_column=b", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["channels"][0]["count"] == 2 and out["channels"][0]["name"] == "x"
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["info", str(empty)]) != 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "directory" in err[0]


def test_info_lists_an_mcap_channel_whose_encoding_has_no_decoder(tmp_path, capsys):
    """Every channel is listed with its schema, encoding, count and why it was not decoded,
    as `mcap info` would, not only counted as skipped."""
    from mcap.writer import Writer

    p = tmp_path / "opaque.mcap"
    with p.open("wb") as fh:
        w = Writer(fh)
        w.start()
        sid = w.register_schema(name="acme.Sonar", encoding="acme-schema", data=b"opaque")
        cid = w.register_channel(topic="/acme/sonar", message_encoding="cbor", schema_id=sid)
        jid = w.register_channel(topic="/acme/json", message_encoding="json", schema_id=0)
        for i in range(6):
            w.add_message(cid, log_time=10**9 * (i + 1), publish_time=0, data=b"\xa1\x01\x02")
        for i in range(3):
            w.add_message(jid, log_time=10**9 * (i + 1), publish_time=0, data=b'{"x": 1}')
        w.finish()
    assert main(["info", str(p), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    ch = {c["name"]: c for c in d["channels"]}
    s = ch["/acme/sonar"]
    assert (s["count"], s["decoded"], s["decodable"], s["schema"], s["encoding"]) == (6, 0, False, "acme.Sonar", "cbor")
    assert "cbor" in s["why_not"] and s["rate_hz"] == pytest.approx(1.0) and s["t_last_s"] == pytest.approx(5.0)
    assert ch["/acme/json"]["decodable"] and ch["/acme/json"]["count"] == 3
    assert main(["info", str(p)]) == 0
    text = capsys.readouterr().out
    line = next(x for x in text.splitlines() if "/acme/sonar" in x and "NOT DECODED" in x)
    assert " 6 " in line and "acme.Sonar [cbor]" in line


def test_readme_mapping_examples_for_the_new_formats_load(tmp_path):
    """The README's ROS bag, PX4 ULog and CSV mapping examples are valid mapping files."""
    import re
    import tomllib
    from pathlib import Path

    from mares_logs.ingest.mapping import mapping_from_dict

    text = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")
    section = text.split("### Examples for ROS bags, PX4 ULog and CSV", 1)[1].split("\n### ", 1)[0]
    blocks = re.findall(r"```toml\n(.*?)```", section, flags=re.S)
    names = [mapping_from_dict(tomllib.loads(b), "README").name for b in blocks]
    assert names == ["acme-ros", "px4-mares", "lab-csv"]


def test_report_data_quality_box_lists_a_channel_not_decoded(tmp_path):
    from mcap.writer import Writer

    from mares_logs.report.sections import quality_box
    from mares_logs.report.summary import mission_summary

    p = tmp_path / "mixed.mcap"
    with p.open("wb") as fh:
        w = Writer(fh)
        w.start()
        sid = w.register_schema(name="acme.Sonar", encoding="acme-schema", data=b"opaque")
        cid = w.register_channel(topic="/acme/sonar", message_encoding="cbor", schema_id=sid)
        did = w.register_channel(topic="/mares/depth", message_encoding="json", schema_id=0)
        for i in range(20):
            t = 1_760_000_000 * 10**9 + i * 10**8
            w.add_message(did, log_time=t, publish_time=t, data=json.dumps({"depth_m": 1.0 + 0.01 * i}).encode())
            w.add_message(cid, log_time=t, publish_time=t, data=b"\xa1\x01\x02")
        w.finish()
    fr = open_log(p).frame
    html = quality_box(mission_summary(fr, {}))
    assert "2 in the file, 1 fully decoded" in html
    assert "/acme/sonar (acme.Sonar, cbor, 20 messages)" in html and "class='box warn'" in html
