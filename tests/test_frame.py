from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from mares_logs.errors import FrameValidationError, InputError
from mares_logs.frame import Frame, FrameMeta, Provenance, Signal, assemble, load_frame, save_frame, validate


def _signals():
    t_depth = np.arange(0, 10, 0.1)
    t_ahrs = np.arange(0, 10, 0.02)
    return [
        Signal("depth_m", t_depth + 100.0, 1.0 + 0.01 * t_depth, Provenance("/depth", "z")),
        Signal("pitch_rad", t_ahrs + 100.0, 0.01 * np.sin(t_ahrs), Provenance("/imu", "pitch")),
        Signal("mode", np.array([100.0, 105.0]), np.array(["normal", "bow_only"], dtype=object)),
    ]


def test_multirate_is_kept_without_fill():
    frame, rep = assemble(_signals(), start_time_is_unix=True)
    assert frame.meta.start_time_unix_s == 100.0
    t, d = frame.series("depth_m")
    assert t.size == 100 and np.allclose(np.diff(t), 0.1)
    # a depth sample exists only every fifth AHRS row
    assert frame.data["depth_m"].isna().sum() == len(frame.data) - 100
    assert frame.meta.provenance["depth_m"].native_rate_hz == pytest.approx(10.0)
    assert frame.meta.provenance["pitch_rad"].native_rate_hz == pytest.approx(50.0)


def test_time_problems_are_resolved_and_counted():
    t = np.array([0.0, 0.1, 0.2, 0.15, 0.3, 0.3, np.nan, 0.4])
    v = np.arange(t.size, dtype=float)
    frame, rep = assemble([Signal("depth_m", t, v)])
    r = rep.per_column["depth_m"]
    assert r.backwards_steps == 1 and r.duplicate_times == 1 and r.nonfinite_time == 1
    t_out, v_out = frame.series("depth_m")
    assert np.all(np.diff(t_out) > 0)
    assert t_out.size == t.size - 2
    # the later of the duplicate samples is kept
    assert v_out[np.flatnonzero(np.isclose(t_out, 0.3))[0]] == 5.0
    assert frame.meta.ingest_report["time_totals"] == {"nonfinite_time": 1, "outlier_times": 0,
                                                       "backwards_steps": 1, "duplicate_times": 1}


def test_validate_reports_precise_problems():
    data = pd.DataFrame({"t_s": [0.0, 1.0, 0.5], "pitch_rad": [0.0, 5.0, 0.0], "bogus": [1, 2, 3]})
    with pytest.raises(FrameValidationError) as exc:
        validate(Frame(data=data))
    probs = "\n".join(exc.value.problems)
    assert "missing required column 'depth_m'" in probs
    assert "not strictly increasing" in probs and "row 2" in probs
    assert "pitch_rad" in probs and "outside physical bounds" in probs
    assert "unknown column 'bogus'" in probs


def test_mode_values_are_checked():
    data = pd.DataFrame({"t_s": [0.0, 1.0], "depth_m": [1.0, 1.0], "mode": ["normal", "turbo"]})
    with pytest.raises(FrameValidationError, match="turbo"):
        validate(Frame(data=data))


def test_parquet_round_trip_keeps_units_and_provenance(tmp_path):
    ev = pd.DataFrame({"t_s": [101.0], "kind": ["message"], "text": ["hello"], "source": ["STATUSTEXT"]})
    frame, _ = assemble(_signals(), events=ev, start_time_is_unix=True,
                        meta=FrameMeta(source_path="x.mcap", source_format="mcap"))
    p = save_frame(frame, tmp_path / "f.parquet")
    back = load_frame(p)
    pd.testing.assert_frame_equal(back.data, frame.data, check_dtype=False)
    assert back.meta.provenance["depth_m"].source == "/depth"
    assert back.meta.start_time_unix_s == 100.0
    assert back.events["text"].tolist() == ["hello"] and back.events["t_s"].tolist() == [1.0]
    import json

    import pyarrow.parquet as pq
    md = json.loads(pq.read_schema(p).metadata[b"mares_logs.frame"])
    assert md["columns"]["depth_m"]["unit"] == "m" and md["columns"]["pitch_rad"]["sign"] == "+ nose up"


def test_load_frame_errors(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        load_frame(tmp_path / "nope.parquet")
    bad = tmp_path / "bad.parquet"
    bad.write_bytes(b"not parquet at all")
    with pytest.raises(InputError, match="bad.parquet"):
        load_frame(bad)
