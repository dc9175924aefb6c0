"""One input option group for every command that reads a log (--mapping, --format, --vehicle,
--config, --start/--end, -O, -P, --quiet), and error messages that only suggest options the
command accepts."""

from __future__ import annotations

import contextlib
import io
import json
import re
from pathlib import Path

import numpy as np
import pytest
from mares_analyze.main import build_parser, main

from mares_logs.errors import InputError
from mares_logs.frame import load_frame, select_time
from mares_logs.ingest import load_input

SAMPLES = Path(__file__).resolve().parents[1] / "sample_logs"
FAULT = str(SAMPLES / "bow_fault_hover.mcap")
HEALTHY_TLOG = str(SAMPLES / "healthy_dive.tlog")

READERS = ("info", "ingest", "fdi", "simulate", "diagnose", "report", "view")
ANALYSING = ("fdi", "diagnose", "report", "view")  # --config is the analysis TOML
ALL_COMMANDS = READERS + ("sample", "vehicle")


def _run(argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


@pytest.mark.parametrize("cmd", READERS)
def test_every_reader_takes_the_input_group(cmd):
    args = build_parser().parse_args([cmd, "LOG", "--mapping", "m.toml", "--format", "tlog", "--vehicle", "v.toml",
                                      "--start", "10", "--end", "2026-01-01T00:01:00Z", "-O", "system=1",
                                      "-P", "surface_pressure_pa=101325", "--quiet"])
    assert (args.mapping, args.format, args.vehicle, args.start, args.end) == (
        "m.toml", "tlog", "v.toml", "10", "2026-01-01T00:01:00Z")
    assert args.decoder_option == ["system=1"] and args.param == ["surface_pressure_pa=101325"] and args.quiet
    if cmd in ANALYSING:
        assert build_parser().parse_args([cmd, "LOG", "--config", "a.toml"]).config == "a.toml"


@pytest.mark.parametrize("cmd", ALL_COMMANDS)
def test_quiet_accepted_everywhere(cmd):
    argv = [cmd] + (["LOG"] if cmd in READERS else []) + ["--quiet"]
    assert build_parser().parse_args(argv).quiet


@pytest.mark.parametrize("cmd", READERS)
def test_error_messages_suggest_only_accepted_options(cmd, tmp_path):
    bad = tmp_path / "garbage.dat"
    bad.write_bytes(bytes(range(256)) * 3)
    outs = {"ingest": "out.parquet", "report": "out.html", "view": "out.rrd"}
    argv = [cmd, str(bad)] + (["-o", str(tmp_path / outs[cmd])] if cmd in outs else [])
    code, _, err = _run(argv)
    assert code == 2 and err.count("\n") == 1, err
    suggested = set(re.findall(r"(?<![\w-])--[a-z][a-z-]+", err))
    assert "--format" in suggested, err
    parser_opts = set()
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    for action in sub.choices[cmd]._actions:
        parser_opts.update(action.option_strings)
    assert suggested <= parser_opts, (cmd, suggested - parser_opts)


def test_fdi_time_range_and_forced_format():
    code, out, _ = _run(["fdi", FAULT, "--start", "30", "--end", "100", "--format", "mcap", "--json"])
    assert code == 0
    d = json.loads(out)
    assert d["status"] == "fault" and d["events"][0]["thruster"] == "bow"
    assert 69.0 <= d["duration_s"] <= 70.0
    code, _, err = _run(["fdi", HEALTHY_TLOG, "--format", "mcap"])
    assert code == 2 and "mcap" in err.lower()


def test_ingest_time_range_iso_and_seconds_agree(tmp_path):
    a, b = tmp_path / "a.parquet", tmp_path / "b.parquet"
    assert _run(["ingest", HEALTHY_TLOG, "-o", str(a), "--start", "10", "--end", "20", "-q"])[0] == 0
    assert _run(["ingest", HEALTHY_TLOG, "-o", str(b), "--start", "2026-01-01T00:00:10Z",
                 "--end", "2026-01-01T00:00:20", "-q"])[0] == 0  # no zone: UTC
    fa, fb = load_frame(a), load_frame(b)
    assert fa.t.min() >= 10.0 and fa.t.max() <= 20.0 and fa.duration_s > 9.5
    assert np.array_equal(fa.t, fb.t)
    assert fa.meta.extra["time_range_s"] == [10.0, 20.0]
    assert (fa.events["t_s"].between(10, 20)).all()


def test_info_time_range():
    code, out, _ = _run(["info", HEALTHY_TLOG, "--start", "10", "--end", "20", "--json"])
    assert code == 0
    assert json.loads(out)["duration_s"] == pytest.approx(10.0, abs=0.1)


def test_select_time_errors():
    frame = load_input(FAULT)
    with pytest.raises(InputError, match="no samples"):
        select_time(frame, 500, 600)
    with pytest.raises(InputError, match="not before"):
        select_time(frame, 50, 40)
    with pytest.raises(InputError, match="ISO"):
        select_time(frame, "ten")
    with pytest.raises(InputError, match="no absolute time"):
        select_time(frame.with_meta(start_time_unix_s=None), "2026-01-01T00:00:10Z")
    assert select_time(frame) is frame
