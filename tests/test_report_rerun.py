"""The rerun recording: rerun's own verifier accepts it, and loading it back gives the entity
paths by meaning with every sample."""

from __future__ import annotations

import os
import subprocess

import numpy as np
import pytest
from _report_helpers import make_inputs, make_replay

from mares_logs.report.rerun_rec import entity_for, rerun_executable, write_recording


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    inputs = make_inputs(duration_s=60.0, rate_hz=20.0, fault_at_s=30.0)
    inputs.comparison = make_replay()
    path = tmp_path_factory.mktemp("rrd") / "dive.rrd"
    counts = write_recording(inputs, path)
    return inputs, path, counts


def test_rerun_verify_accepts_the_file(recording):
    _, path, _ = recording
    exe = rerun_executable()
    assert exe is not None, "rerun-sdk installs the 'rerun' command"
    env = {**os.environ, "CI": "true"}  # the rerun CLI skips its first-run analytics banner on CI
    r = subprocess.run([exe, "rrd", "verify", str(path)], capture_output=True, text=True, env=env,
                       timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr


def test_loaded_back_entities_and_counts(recording):
    inputs, path, counts = recording
    from rerun.chunk import RrdReader

    store = RrdReader(path).stream().collect()
    rows: dict[str, int] = {}
    for chunk in store.stream().to_chunks():
        if not chunk.is_static:
            rows[chunk.entity_path] = rows.get(chunk.entity_path, 0) + chunk.num_rows
    frame = inputs.frame
    expected = {
        "/nav/depth_m": int(frame.data["depth_m"].notna().sum()),
        "/nav/pitch_rad": int(frame.data["pitch_rad"].notna().sum()),
        "/thrusters/stern_n": int(frame.data["thrust_stern_n"].notna().sum()),
        "/thrusters/bow_n": int(frame.data["thrust_bow_n"].notna().sum()),
        "/guidance/depth_ref_m": int(frame.data["depth_ref_m"].notna().sum()),
        "/ekf/gamma/stern": len(inputs.fdi.trace),
        "/ekf/gamma/bow": len(inputs.fdi.trace),
        "/fdi/delta": int(np.isfinite(inputs.fdi.detection.delta).sum()),
        "/fdi/events": len(inputs.fdi.detection.events),
        "/events": len(frame.events),
    }
    for path_, n in expected.items():
        assert rows.get(path_) == n == counts[path_], (path_, rows.get(path_), n)
    assert len(inputs.fdi.detection.events) == 1
    sim = inputs.comparison.run.simulated
    assert rows["/sim/nav/depth_m"] == int(sim.data["depth_m"].notna().sum())
    assert "/sim_2/nav/depth_m" in rows  # the what-if run
    assert "/guidance/mode" in rows and "/ekf/nis" in rows and "/fdi/undecidable" in rows


def test_entity_paths_by_meaning():
    assert entity_for("depth_m") == "/nav/depth_m"
    assert entity_for("thrust_stern_n") == "/thrusters/stern_n"
    assert entity_for("thrust_bow_raw") == "/thrusters/raw/bow"
    assert entity_for("pitch_ref_rad") == "/guidance/pitch_ref_rad"
    assert entity_for("mode") is None and entity_for("t_s") is None
    assert entity_for("x_battery_v") == "/extra/x_battery_v"


def test_recording_of_the_n_thruster_stage_has_gamma_and_delta_per_thruster(tmp_path):
    """heavy_dead_m7.bin (BlueROV2 Heavy, one γ per motor): the recording holds γ and σ(γ) of every
    monitored thruster, δ, each δ_i, and the stage's verdict with m7 named."""
    from pathlib import Path

    from mares_logs.report.pipeline import analyze_log

    inputs = analyze_log(Path(__file__).resolve().parents[1] / "sample_logs" / "heavy_dead_m7.bin")
    tr = inputs.fdi.trace
    counts = write_recording(inputs, tmp_path / "heavy.rrd")
    for th in tr.thrusters:
        assert counts[f"/ekf/gamma/{th}"] == tr.t.size, th
        assert counts[f"/ekf/gamma_sd/{th}"] == tr.t.size, th
        assert counts[f"/fdi/delta_i/{th}"] == int(np.isfinite(inputs.fdi.detection.delta_i[:, tr.thrusters.index(th)])
                                                   .sum()), th
    assert counts["/fdi/delta"] == int(np.isfinite(inputs.fdi.detection.delta).sum())
    assert counts["/fdi/events"] == 1 and counts["/fdi/verdict"] >= 2
    assert "/ekf/gamma/stern" not in counts and "/fdi/undecidable" in counts
