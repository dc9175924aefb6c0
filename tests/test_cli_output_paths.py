"""Issue 16: ``-o`` of ``report``, ``view`` and ``diagnose`` is checked before the log is read, as
``ingest``/``simulate`` do: a wrong extension (or a file where a folder is needed, or one of the
inputs) is one line naming the path and what is expected, exit code 2, and nothing is written.

The log given with a wrong ``-o`` is garbage: had the command read it, the error would be about
its format, not about ``-o``."""

from __future__ import annotations

import contextlib
import io
from pathlib import Path

import pytest
from mares_analyze.main import main

SAMPLES = Path(__file__).resolve().parents[1] / "sample_logs"
MCAP = SAMPLES / "healthy_dive.mcap"


def _run(argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main([str(a) for a in argv])
    return code, out.getvalue(), err.getvalue()


def _files(d: Path) -> dict[str, bytes]:
    return {str(p.relative_to(d)): (p.read_bytes() if p.is_file() else b"<dir>") for p in sorted(d.rglob("*"))}


@pytest.fixture()
def garbage(tmp_path):
    bad = tmp_path / "dive.mcap"
    bad.write_bytes(bytes(range(256)) * 3)
    return bad


def _refused(tmp_path, argv, *expected):
    before = _files(tmp_path)
    code, out, err = _run(argv)
    assert code == 2, (code, out, err)
    assert err.count("\n") == 1 and err.startswith("mares-analyze: error: "), err
    for word in expected:
        assert word in err, err
    assert "format" not in err.lower(), err  # the (garbage) log was not read
    assert _files(tmp_path) == before, "something was written"
    return err


@pytest.mark.parametrize("cmd,name,expected", [
    ("view", "dive.mp4", ["'.mp4'", "rerun recording", "use .rrd"]),
    ("view", "dive", ["'(none)'", "use .rrd"]),
    ("view", "dive.RRD.html", ["'.html'", "use .rrd"]),
    ("diagnose", "corrected.json", ["'.json'", "corrected vehicle file", "use .toml"]),
    ("report", "report.pdf", ["'.pdf'", "HTML report", "use .html, or a folder (DIR/)"]),
    ("report", "report", ["'(none)'", "use .html"]),
])
def test_wrong_extension_refused_before_the_log_is_read(cmd, name, expected, garbage, tmp_path):
    out = tmp_path / name
    err = _refused(tmp_path, [cmd, garbage, "-o", out], *expected)
    assert str(out) in err


def test_fit_vehicle_output_must_be_a_vehicle_file(garbage, tmp_path):
    out = tmp_path / "my_rov.yaml"
    err = _refused(tmp_path, ["diagnose", garbage, "--fit-vehicle", "-o", out],
                   "'.yaml'", "calibrated vehicle file", "use .toml")
    assert str(out) in err


def test_fleet_output_must_be_a_folder(tmp_path):
    logs = tmp_path / "logs"
    logs.mkdir()
    (logs / "a.mcap").write_bytes(MCAP.read_bytes())
    index = tmp_path / "index.html"
    _refused(tmp_path, ["report", logs, "-o", index, "--jobs", "1"], str(index), "folder", "not one .html")
    afile = tmp_path / "notes.txt"
    afile.write_text("keep me\n")
    _refused(tmp_path, ["report", logs, "-o", afile, "--jobs", "1"], str(afile), "is a file", "folder")
    assert afile.read_text() == "keep me\n"


@pytest.mark.parametrize("cmd", ["report", "view", "diagnose"])
def test_output_onto_the_log_refused(cmd, tmp_path):
    log = tmp_path / "dive.mcap"
    log.write_bytes(MCAP.read_bytes())
    _refused(tmp_path, [cmd, log, "-o", log], str(log), "onto the input file")
    assert log.read_bytes() == MCAP.read_bytes()


def test_diagnose_output_onto_the_vehicle_file_refused(garbage, tmp_path):
    vehicle = tmp_path / "my_rov.toml"
    vehicle.write_text("# my vehicle\n")
    _refused(tmp_path, ["diagnose", garbage, "--vehicle", vehicle, "-o", vehicle], str(vehicle),
             "onto the input file")
    assert vehicle.read_text() == "# my vehicle\n"


@pytest.mark.parametrize("how", ["existing", "slash"])
def test_report_of_one_log_into_a_folder_still_works(how, tmp_path):
    d = tmp_path / "out"
    if how == "existing":
        d.mkdir()
    code, out, err = _run(["report", MCAP, "-o", f"{d}/" if how == "slash" else d, "--quiet", "--end", "30"])
    assert code == 0, err
    assert (d / "healthy_dive.mcap.html").is_file()
