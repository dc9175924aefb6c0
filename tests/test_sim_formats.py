"""The simulator's ROS 1 bag and CSV export (issue 20): the same mission written as MCAP,
.bag and a CSV folder gives the same frame, and `fdi` and `report` give the same verdict on
all three; the files are byte-identical run to run."""

from __future__ import annotations

import json

import numpy as np
import pytest
from _fdi_helpers import sim
from mares_analyze.main import main

from mares_logs.ingest import open_log
from mares_logs.sim.writers import write_logs


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    out = tmp_path_factory.mktemp("formats")
    res = sim(fault=("bow", "dead", 20.0))
    return res, write_logs(res, out, ("mcap", "bag", "csv"), stem="dead_bow")


def test_bag_and_csv_give_the_mcap_frame(logs):
    _, paths = logs
    frames = {k: open_log(p) for k, p in paths.items()}
    assert frames["bag"].format == "rosbag1" and frames["bag"].preset_name == "mares-mcap"
    assert frames["csv"].format == "csv" and frames["csv"].preset_name == "mares-csv"
    a = frames["mcap"].frame
    for k in ("bag", "csv"):
        b = frames[k].frame
        assert list(b.data.columns) == list(a.data.columns)
        for c in a.data.columns:
            x, y = a.data[c], b.data[c]
            if x.dtype.kind == "f":
                assert np.array_equal(x.to_numpy(), y.to_numpy(), equal_nan=True), (k, c)
            else:
                assert x.equals(y), (k, c)
        assert a.events[["t_s", "kind", "text"]].equals(b.events[["t_s", "kind", "text"]])
        assert b.meta.start_time_unix_s == a.meta.start_time_unix_s


def test_fdi_and_report_verdicts_match_the_mcap(logs, capsys, tmp_path):
    _, paths = logs
    fdi, rep = {}, {}
    for k, p in paths.items():
        assert main(["fdi", str(p), "--json", "-q"]) == 0
        d = json.loads(capsys.readouterr().out)
        d.pop("source")
        d.pop("trace_path", None)
        fdi[k] = d
        assert main(["report", str(p), "-o", str(tmp_path / f"{k}.html"), "--json", "-q"]) == 0
        r = json.loads(capsys.readouterr().out)
        rep[k] = {x: r[x] for x in ("status", "headline", "faulty_thrusters", "peak_delta")}
    assert fdi["mcap"]["status"] == "fault" and fdi["mcap"]["events"][0]["thruster"] == "bow"
    assert fdi["bag"] == fdi["mcap"] and fdi["csv"] == fdi["mcap"]
    assert rep["bag"] == rep["mcap"] == rep["csv"]
    assert rep["mcap"]["status"] == "fault"


def test_bag_and_csv_are_byte_identical_run_to_run(logs, tmp_path):
    res, paths = logs
    again = write_logs(res, tmp_path, ("bag", "csv"), stem="dead_bow")
    assert again["bag"].read_bytes() == paths["bag"].read_bytes()
    for f in sorted(paths["csv"].iterdir()):
        assert (again["csv"] / f.name).read_bytes() == f.read_bytes()


def test_sample_command_writes_them(tmp_path, capsys):
    assert main(["sample", "healthy_dive", "-o", str(tmp_path), "--format", "bag,csv", "--json", "-q"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert set(s["files"]) == {"bag", "csv"} and s["files"]["csv"]["bytes"] > 0
    assert (tmp_path / "healthy_dive.bag").is_file() and (tmp_path / "healthy_dive_csv" / "mares_depth.csv").is_file()
