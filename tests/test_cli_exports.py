"""Exports: ``ingest -o frame.csv`` (units in the header), ``-o`` decides the format by its
extension (unknown ones refused in one line), ``ingest --raw TABLE`` writes one raw table."""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from mares_analyze.main import main

from mares_logs.frame import load_frame

SAMPLES = Path(__file__).resolve().parents[1] / "sample_logs"
MCAP = str(SAMPLES / "healthy_dive.mcap")
TLOG = str(SAMPLES / "healthy_dive.tlog")
BIN = str(SAMPLES / "heavy_dead_m7.bin")


def _run(argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


def test_ingest_csv_has_units_in_the_header_and_the_parquet_values(tmp_path):
    csv, pq = tmp_path / "frame.csv", tmp_path / "frame.parquet"
    assert _run(["ingest", MCAP, "-o", str(csv), "-q"])[0] == 0
    assert _run(["ingest", MCAP, "-o", str(pq), "-q"])[0] == 0
    assert csv.read_bytes()[:4] != b"PAR1"  # text, not Parquet under a .csv name
    header = csv.read_text().splitlines()[0].split(",")
    assert header[:3] == ["t_s [s]", "depth_m [m]", "pitch_rad [rad]"]
    assert "thrust_bow_n [N]" in header and "mode" in header  # text columns: no unit
    df = pd.read_csv(csv)
    frame = load_frame(pq)
    assert len(df) == len(frame.data)
    np.testing.assert_array_equal(df["depth_m [m]"].to_numpy(), frame.data["depth_m"].to_numpy())  # full precision
    np.testing.assert_array_equal(df["t_s [s]"].to_numpy(), frame.t)


@pytest.mark.parametrize("name", ["frame.txt", "frame", "frame.csv.gz"])
def test_unknown_output_extension_refused_in_one_line(tmp_path, name):
    code, _, err = _run(["ingest", MCAP, "-o", str(tmp_path / name)])
    assert code == 2 and err.count("\n") == 1 and "unknown output extension" in err and ".csv" in err
    assert not (tmp_path / name).exists()


def test_raw_table_csv_matches_the_decoded_table(tmp_path):
    out = tmp_path / "press.csv"
    code, text, _ = _run(["ingest", TLOG, "--raw", "SCALED_PRESSURE2", "-o", str(out)])
    assert code == 0 and "1201 rows of SCALED_PRESSURE2" in text
    df = pd.read_csv(out)
    assert list(df.columns)[:3] == ["t_s [s]", "t_log [s]", "time_boot_ms"] and "press_abs" in df.columns
    assert len(df) == 1201 and df["t_s [s]"].iloc[0] == 0.0


def test_raw_table_parquet_time_range_and_case_insensitive_name(tmp_path):
    out = tmp_path / "baro.parquet"
    code, text, _ = _run(["ingest", BIN, "--raw", "baro", "-o", str(out), "--start", "5", "--end", "6", "--json"])
    assert code == 0 and json.loads(text)["rows"] > 0
    df = pd.read_parquet(out)
    assert df["t_s"].between(5, 6).all() and "t_log" in df.columns


def test_raw_unknown_table_names_the_closest(tmp_path):
    code, _, err = _run(["ingest", TLOG, "--raw", "SCALED_PRESSURE", "-o", str(tmp_path / "x.csv")])
    assert code == 2 and err.count("\n") == 1 and "SCALED_PRESSURE2" in err


def test_simulate_writes_csv_by_extension(tmp_path):
    out = tmp_path / "sim.csv"
    code, _, _ = _run(["simulate", MCAP, "--end", "30", "-o", str(out), "-q"])
    assert code == 0
    assert pd.read_csv(out).columns[0] == "t_s [s]"
    assert _run(["simulate", MCAP, "-o", str(tmp_path / "sim.xlsx"), "-q"])[0] == 2
