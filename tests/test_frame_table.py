"""The pandas-free frame (FrameTable) is the same frame as the pandas Frame: same Arrow table,
same validation problems, same time selection, same saved file; and `ingest` of a log never
imports pandas (the import is 0.35-0.4 s of a 1-h tlog's whole-process ingest, issue 16)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from mares_logs.frame import FrameMeta, Signal, assemble, assemble_table, load_frame, problems, save_frame, select_time
from mares_logs.frame.io import arrow_table
from mares_logs.ingest import open_log

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "sample_logs"
LOGS = [SAMPLES / "bow_fault_hover.mcap", SAMPLES / "heavy_dead_m7.tlog", SAMPLES / "rov2_healthy.bin"]


@pytest.mark.parametrize("log", LOGS, ids=lambda p: p.name)
def test_table_and_frame_are_the_same_frame(log, tmp_path):
    res = open_log(log)
    table, frame = res.table, res.frame
    assert arrow_table(table).equals(arrow_table(frame))
    assert table.n_rows == len(frame.data) and list(table.names) == list(frame.data.columns)
    assert len(table.events) == len(frame.events) > 0
    assert problems(table) == problems(frame) == []
    a = select_time(table, 10, 40)
    b = select_time(frame, 10, 40)
    assert arrow_table(a).equals(arrow_table(b))
    assert [e[0] for e in a.events] == b.events["t_s"].tolist()
    assert a.meta == b.meta
    save_frame(table, tmp_path / "t.parquet")
    save_frame(frame, tmp_path / "f.parquet")
    t_back, f_back = load_frame(tmp_path / "t.parquet"), load_frame(tmp_path / "f.parquet")
    pd.testing.assert_frame_equal(t_back.data, f_back.data)
    pd.testing.assert_frame_equal(t_back.data, frame.data, check_dtype=False)
    pd.testing.assert_frame_equal(t_back.events, f_back.events)
    assert t_back.meta == f_back.meta


def _signals(depth_values):
    t = np.arange(5.0)
    return [Signal("depth_m", t, np.asarray(depth_values, dtype=float)),
            Signal("mode", t[::2], np.array(["normal", "turbo", None], dtype=object))]


def test_validation_finds_the_same_problems_in_both():
    table, _ = assemble_table(_signals([1.0, np.inf, 2.0, -50.0, np.nan]), meta=FrameMeta(source_path="x"),
                              events=[(1.0, "bogus", "hi", "src")])
    frame = table.to_frame()
    got = problems(table)
    assert got == problems(frame)
    assert any("infinite" in p for p in got) and any("outside physical bounds" in p for p in got)
    assert any("turbo" in p for p in got) and any("unknown kinds ['bogus']" in p for p in got)
    empty, _ = assemble_table([Signal("depth_m", np.arange(3.0), np.full(3, np.nan)),
                               Signal("pitch_rad", np.arange(3.0), np.zeros(3))])
    assert problems(empty) == problems(empty.to_frame())
    assert any("has no samples" in p for p in problems(empty))


def test_assemble_keeps_the_events_dataframe_contract():
    ev = pd.DataFrame({"t_s": [3.0, 1.0], "kind": ["message", "mode_change"], "text": ["b", "a"],
                       "source": ["s", "s"]})
    frame, _ = assemble(_signals([1.0, 1.0, 1.0, 1.0, 1.0])[:1], t0=0.5, events=ev)
    assert frame.events["t_s"].tolist() == [0.5, 2.5] and frame.events["text"].tolist() == ["a", "b"]


@pytest.mark.parametrize("log", LOGS, ids=lambda p: p.name)
def test_ingest_writes_parquet_without_importing_pandas_or_the_model(log, tmp_path):
    out = tmp_path / "f.parquet"
    # nor numba / scipy: an ArduSub log naming its frame reads a vehicle file, not the model
    code = ("import sys; from mares_analyze.main import main; rc = main(['ingest', sys.argv[1], '-o', sys.argv[2], "
            "'-q', '--json']); print(json.dumps({'rc': rc, 'heavy': sorted(m for m in sys.modules "
            "if m.split('.')[0] in ('pandas', 'numba', 'scipy'))[:3]}))")
    p = subprocess.run([sys.executable, "-c", "import json; " + code, str(log), str(out)],
                       capture_output=True, text=True, cwd=ROOT)
    assert p.returncode == 0, p.stderr
    last = json.loads(p.stdout.strip().splitlines()[-1])
    assert last == {"rc": 0, "heavy": []}
    back = load_frame(out)
    pd.testing.assert_frame_equal(back.data, open_log(log).frame.data, check_dtype=False)
