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


ENDLESS = "/dev/zero"


@pytest.mark.skipif(not os.path.exists(ENDLESS), reason="needs /dev/zero")
@pytest.mark.parametrize("fmt", ["tlog", "mcap", "dataflash"])
@pytest.mark.parametrize("cmd", [["info"], ["ingest"], ["fdi"], ["ingest", "--raw", "ATTITUDE"]])
def test_a_forced_format_on_an_endless_stream_is_refused(capsys, cmd, fmt):
    """--format skips content detection; it must not skip the regular-file check (issue 17
    item 6: `info --format tlog /dev/zero` used to read until MemoryError)."""
    _one_line_error(capsys, [*cmd, "--format", fmt, ENDLESS], ENDLESS, "character device")


@pytest.mark.parametrize("fmt", ["tlog", "dataflash", "rosbag1", "ulog", "csv"])
def test_a_forced_format_on_a_fifo_is_refused(tmp_path, capsys, fmt):
    fifo = tmp_path / "dive.log"
    os.mkfifo(fifo)
    _one_line_error(capsys, ["info", "--format", fmt, str(fifo)], "FIFO", str(fifo))


@pytest.mark.skipif(not os.path.exists(ENDLESS), reason="needs /dev/zero")
def test_each_decoder_refuses_an_endless_stream_itself():
    """Called from Python, past the CLI's checks: every decoder checks too."""
    from mares_logs.errors import InputError
    from mares_logs.ingest import registry

    for dec in registry.decoders():
        with time_limit(30), pytest.raises(InputError, match="character device"):
            dec.decode(Path(ENDLESS))


def test_a_growing_tlog_is_read_up_to_its_size_when_opened(tmp_path, monkeypatch):
    """Bytes appended while the file is read (a log still being written) are not read: the
    result is the file as it was when opened, not more and not a half record."""
    from mares_logs.ingest import mavlink_bulk as mb
    from mares_logs.ingest.tlog import decode_tlog

    p = tmp_path / "growing.tlog"
    p.write_bytes(LOG.read_bytes())
    before = decode_tlog(p)
    real = mb.frame_block

    def grow(*a, **k):  # another writer appends between the reader's blocks
        with p.open("ab") as fh:
            fh.write(LOG.read_bytes()[:10_000])
        return real(*a, **k)

    monkeypatch.setattr(mb, "frame_block", grow)
    during = decode_tlog(p, block_bytes=65536)
    assert p.stat().st_size > LOG.stat().st_size + 10_000
    assert during.report.to_dict() == before.report.to_dict()
    assert {n: len(t) for n, t in during.tables.items()} == {n: len(t) for n, t in before.tables.items()}


def test_open_input_file_reads_only_the_size_at_opening(tmp_path):
    from mares_logs.paths import open_input_file, read_input_file

    p = tmp_path / "log.bin"
    p.write_bytes(b"a" * 100)
    fh, size = open_input_file(p)
    with fh:
        with p.open("ab") as w:
            w.write(b"b" * 50)
        assert size == 100 and fh.read(size) == b"a" * 100
    assert read_input_file(p) == b"a" * 100 + b"b" * 50


def test_a_damaged_ros2_schema_gives_one_line_not_the_parsers_print(real_logs, tmp_path, capsys):
    """mcap_ros2's schema parser prints the damaged schema line (NULs and all) to stderr before
    raising; ingest keeps that out of the terminal (a decode note) and the error is one line."""
    data = bytearray((real_logs / "ros2-cdr-test.mcap").read_bytes())
    data[7676:7692] = bytes(16)  # inside a Schema record of the summary section
    p = tmp_path / "schema.mcap"
    p.write_bytes(bytes(data))
    _one_line_error(capsys, ["fdi", str(p), "-q"], str(p))


def test_error_messages_are_printed_on_one_line():
    from cli.main import one_line

    assert one_line("a: bad\nline 2\x00\x00 end\r\n") == "a: bad line 2 end"
