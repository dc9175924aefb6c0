"""Issue 17 item 10 (part): closed pipes, FIFOs, symlink loops and non-UTF-8 TOML give a
one-line answer, never a traceback or a hang."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from _ingest_helpers import time_limit

from cli.main import main

REPO = Path(__file__).resolve().parents[1]
LOG = REPO / "sample_logs" / "healthy_dive.tlog"


def test_info_into_a_closed_pipe_stops_quietly():
    p = subprocess.Popen([sys.executable, "-m", "cli", "info", str(LOG), "--params"], cwd=REPO,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    p.stdout.close()  # like 'head -1' that already left
    _, err = p.communicate(timeout=120)
    err = err.decode()
    assert "Traceback" not in err and "BrokenPipe" not in err and "internal error" not in err, err
    assert p.returncode == 141


def _one_line_error(capsys, argv, *words):
    with time_limit(30):
        rc = main(argv)
    err = capsys.readouterr().err
    assert rc == 2, err
    assert len(err.strip().splitlines()) == 1, err
    for w in words:
        assert w in err, err


@pytest.mark.parametrize("cmd", ["info", "fdi", "ingest"])
def test_a_fifo_is_refused_not_read_forever(tmp_path, capsys, cmd):
    fifo = tmp_path / "dive.tlog"
    os.mkfifo(fifo)
    _one_line_error(capsys, [cmd, str(fifo)], "FIFO", str(fifo))


def test_a_fifo_as_config_is_refused(tmp_path, capsys):
    fifo = tmp_path / "analysis.toml"
    os.mkfifo(fifo)
    _one_line_error(capsys, ["fdi", str(LOG), "--config", str(fifo)], "FIFO")


@pytest.mark.parametrize("cmd", ["info", "report"])
def test_a_symlink_loop_is_named(tmp_path, capsys, cmd):
    a, b = tmp_path / "a.tlog", tmp_path / "b.tlog"
    a.symlink_to(b)
    b.symlink_to(a)
    _one_line_error(capsys, [cmd, str(a)], "symlink loop")


def test_a_broken_symlink_is_named(tmp_path, capsys):
    a = tmp_path / "a.tlog"
    a.symlink_to(tmp_path / "gone.tlog")
    _one_line_error(capsys, ["info", str(a)], "broken symlink")


@pytest.mark.parametrize("option", ["--vehicle", "--config"])
def test_non_utf8_toml_is_invalid_toml(tmp_path, capsys, option):
    bad = tmp_path / "bad.toml"
    bad.write_bytes(b'name = "\xff\xfe"\n')
    _one_line_error(capsys, ["fdi", str(LOG), option, str(bad)], "invalid TOML", "bad.toml")
