"""Shipped samples: regenerating them reproduces the committed files; the CLI prints the RMS."""

from __future__ import annotations

import json

import pytest
from mares_analyze.main import main

from mares_logs.sim.mission import builtin_missions, load_mission
from mares_logs.sim.samples import SAMPLE_NAMES, regenerate_samples


def test_every_sample_is_a_builtin_mission():
    shipped = builtin_missions()
    for name in SAMPLE_NAMES:
        assert load_mission(shipped[name]).name == name


def test_regenerating_sample_logs_reproduces_the_committed_files(repo, tmp_path):
    committed = repo / "sample_logs"
    regenerate_samples(tmp_path)
    produced = sorted(p.name for p in tmp_path.iterdir())
    assert produced == sorted(p.name for p in committed.iterdir())
    for name in produced:
        assert (tmp_path / name).read_bytes() == (committed / name).read_bytes(), \
            f"{name} differs: run `mares-analyze sample --all -o sample_logs/`"


def test_sample_cli_prints_the_tracking_rms(tmp_path, capsys):
    assert main(["sample", "healthy_dive", "-o", str(tmp_path), "--formats", "mcap", "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["mission"] == "healthy_dive" and s["faults"] == []
    assert 0 < s["depth_rms_error_m"] < 0.05  # the healthy dive tracks its reference
    assert (tmp_path / "healthy_dive.mcap").exists() and not (tmp_path / "healthy_dive.tlog").exists()


@pytest.mark.parametrize("argv, msg", [
    (["sample", "no_such_mission", "-o", "x"], "no such mission"),
    (["sample", "healthy_dive", "-o", "x", "--formats", "xlsx"], "unknown format"),
    (["sample", "healthy_dive"], "-o DIR"),
])
def test_sample_cli_errors_are_one_line_exit_2(argv, msg, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert msg in err and "\n" not in err


def test_sample_cli_lists_builtins(capsys):
    assert main(["sample", "--list"]) == 0
    out = capsys.readouterr().out
    assert all(name in out for name in SAMPLE_NAMES)


def test_committed_samples_open_with_mcap_and_pymavlink_without_errors(repo):
    from mcap.reader import make_reader
    from pymavlink import mavutil

    folder = repo / "sample_logs"
    expected_truth = {"healthy_dive": [], "healthy_buoyancy_plus5n": [],
                      "bow_fault_hover": [("bow", "reversed", 60.0)],
                      "stern_dead_transit": [("stern", "dead", 40.0)],
                      "bow_gradual_loss": [("bow", "gradual", 30.0)]}
    for name in SAMPLE_NAMES:
        with open(folder / f"{name}.mcap", "rb") as f:
            reader = make_reader(f)
            n = sum(1 for _ in reader.iter_messages())
            meta = {m.name: m.metadata for m in reader.iter_metadata()}
        assert n == reader.get_summary().statistics.message_count > 0
        truth = json.loads(meta["mares.truth"]["json"])
        assert [(f["thruster"], f["kind"], f["onset_s"]) for f in truth["faults"]] == expected_truth[name]
        if name == "healthy_buoyancy_plus5n":
            assert truth["model_errors"]["buoyancy_delta_n"] == 5.0
        conn = mavutil.mavlink_connection(str(folder / f"{name}.tlog"))
        types = set()
        while (m := conn.recv_match()) is not None:
            types.add(m.get_type())
        assert "BAD_DATA" not in types and {"HEARTBEAT", "ATTITUDE", "SCALED_PRESSURE2"} <= types
