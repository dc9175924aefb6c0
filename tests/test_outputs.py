"""Issue 17, outputs: no command writes onto one of its inputs, and every file is written
atomically (temporary file in the target folder + os.replace) through mares_logs.outputs."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest
from _report_helpers import make_inputs

from cli.main import main
from mares_logs import outputs
from mares_logs.errors import OutputError

REPO = Path(__file__).resolve().parents[1]
SAMPLE = REPO / "sample_logs" / "healthy_dive.tlog"


@pytest.fixture()
def log(tmp_path):
    p = tmp_path / "dive.tlog"
    shutil.copyfile(SAMPLE, p)
    return p


@pytest.mark.parametrize("argv", [
    ["report", "{log}", "-o", "{log}"],
    ["ingest", "{log}", "-o", "{log}"],
    ["view", "{log}", "-o", "{log}"],
    ["diagnose", "{log}", "-o", "{log}"],
    ["fdi", "{log}", "--trace", "{log}"],
    ["fdi", "{log}", "--trace", "{link}"],  # a symlink to the log
    ["report", "{log}", "-o", "{hard}"],  # a hard link to the log
    ["ingest", "{log}", "-o", "{vehicle}", "--vehicle", "{vehicle}"],
    ["simulate", "{log}", "-o", "{log}"],
])
def test_no_command_writes_onto_its_input(tmp_path, log, capsys, argv):
    link = tmp_path / "link.tlog"
    link.symlink_to(log)
    hard = tmp_path / "hard.tlog"
    os.link(log, hard)
    vehicle = tmp_path / "vehicle.toml"
    shutil.copyfile(REPO / "mares_logs" / "data" / "vehicle_mares.toml", vehicle)
    before = {p: p.read_bytes() for p in (log, vehicle)}
    subst = {"log": str(log), "link": str(link), "hard": str(hard), "vehicle": str(vehicle)}
    rc = main([a.format(**subst) for a in argv])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert "refusing to write" in err and len(err.strip().splitlines()) == 1, err
    for p, b in before.items():
        assert p.read_bytes() == b, f"{p} was modified"
    assert link.is_symlink()


def test_library_writers_refuse_their_source(tmp_path, log):
    from mares_logs.ingest import open_log

    frame = open_log(log).frame
    with pytest.raises(OutputError, match="refusing"):
        from mares_logs.frame import save_frame

        save_frame(frame, log)
    assert log.read_bytes() == SAMPLE.read_bytes()


def test_failed_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path):
    target = tmp_path / "report.html"
    target.write_text("OLD")
    with pytest.raises(RuntimeError):
        with outputs.atomic_open(target, "w", encoding="utf-8") as fh:
            fh.write("half a docu")
            raise RuntimeError("killed mid-write")
    assert target.read_text() == "OLD"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report.html"]


def test_oserror_while_writing_is_a_one_line_output_error(tmp_path, monkeypatch):
    def full(*a, **k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(outputs.os, "fsync", full)
    with pytest.raises(OutputError, match="No space left on device") as ei:
        outputs.write_text(tmp_path / "x.html", "data")
    assert "x.html" in str(ei.value)
    assert list(tmp_path.iterdir()) == []


def test_written_file_has_the_usual_permissions(tmp_path):
    old = os.umask(0o022)
    try:
        p = outputs.write_bytes(tmp_path / "a.bin", b"x")
    finally:
        os.umask(old)
    assert (p.stat().st_mode & 0o777) == 0o644


@pytest.fixture()
def replaced(monkeypatch):
    """(temporary, final) of every os.replace: each writer must go through the helper."""
    calls: list[tuple[Path, Path]] = []
    real = os.replace

    def spy(src, dst, *a, **k):
        calls.append((Path(src), Path(dst)))
        return real(src, dst, *a, **k)

    monkeypatch.setattr(os, "replace", spy)
    return calls


def _check(calls, target: Path):
    hits = [src for src, dst in calls if dst == target]
    assert hits, f"{target.name} was not written through mares_logs.outputs"
    assert hits[-1].parent == target.parent and hits[-1].name.startswith(f".{target.name}.")
    assert target.exists() and not hits[-1].exists()


def test_every_writer_is_atomic(tmp_path, replaced):
    from mares_logs.frame import save_frame
    from mares_logs.report import write_report
    from mares_logs.report.rerun_rec import write_recording

    inputs = make_inputs(duration_s=30.0, rate_hz=10.0, fault_at_s=15.0)
    for target, write in (
        (tmp_path / "f.parquet", lambda p: save_frame(inputs.frame, p)),
        (tmp_path / "t.parquet", lambda p: inputs.fdi.trace.save(p)),
        (tmp_path / "r.html", lambda p: write_report(inputs, p)),
        (tmp_path / "r.rrd", lambda p: write_recording(inputs, p)),
    ):
        write(target)
        _check(replaced, target)


def test_sample_logs_fleet_index_and_vehicle_file_are_atomic(tmp_path, replaced):
    from mares_logs.analysis.vehicle_file import write_corrected_vehicle
    from mares_logs.report.fleet import write_fleet
    from mares_logs.sim.writers import write_logs
    from mares_logs.vehicle import load_vehicle

    vp = load_vehicle()
    out = write_corrected_vehicle(tmp_path / "v.toml", vp, vp, ["test"])
    _check(replaced, out)
    from mares_logs.sim.closed_loop import simulate
    from mares_logs.sim.mission import resolve_mission

    res = simulate(resolve_mission("healthy_dive"))
    for p in write_logs(res, tmp_path / "logs", ["mcap", "tlog", "bin"]).values():
        _check(replaced, p)
    fl = write_fleet([], tmp_path / "fleet", root=tmp_path)
    _check(replaced, Path(fl.index))
