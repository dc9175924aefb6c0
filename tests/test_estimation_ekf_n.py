"""The EKF for any thruster layout (ekf_n): the paper's filter as its N = 2 special case,
and a dead motor of a simulated BlueROV2 Heavy found in its own γ."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from mares_logs.estimation import load_analysis_config, run_ekf
from mares_logs.estimation.ekf_n import replay_n
from mares_logs.ingest import load_input
from mares_logs.vehicle import load_vehicle

SAMPLES = Path(__file__).resolve().parent.parent / "sample_logs"


def _frame(name):
    r = load_input(SAMPLES / name)
    return getattr(r, "frame", r)


@pytest.mark.parametrize("sample", ["bow_fault_hover.mcap", "stern_dead_transit.mcap"])
def test_mares_is_the_paper_filter(sample):
    """With the paper's vertical plane (roll taken as 0) the N-thruster filter gives the
    paper filter's states: same model, same noise, same multi-rate updates."""
    vp, ana = load_vehicle(), load_analysis_config()
    cfg = replace(ana.ekf, measured_angle_inputs=False)
    fr = _frame(sample)
    a, b = run_ekf(fr, vp, cfg), replay_n(fr, vp, cfg)
    assert b.thrusters == ("stern", "bow")  # port/stbd have no effect on heave or pitch
    assert b.meas_names == a.meas_names[: len(b.meas_names)]
    np.testing.assert_allclose(b.x, a.x, rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.nis, a.nis, rtol=1e-9, atol=1e-9)
    # with the measured roll as an input the answer moves by sensor noise only
    c = replay_n(fr, vp, ana.ekf)
    assert np.abs(c.gamma - b.gamma).max() < 1e-3


def test_heavy_dead_motor_has_gamma_near_one():
    """heavy_dead_m7: motor m7 (rear starboard vertical) dies at 45 s in the simulator; the
    filter, fed the ingested ArduSub DataFlash log (per-motor T200 forces signed by the log's
    MOT_n_DIRECTION), puts γ_m7 near 1 and keeps it there."""
    vp = load_vehicle("bluerov2_heavy")
    tr = replay_n(_frame("heavy_dead_m7.bin"), vp, load_analysis_config())
    assert tr.thrusters == tuple(f"m{i}" for i in range(1, 9))
    g, t = tr.gamma, tr.t
    after = (t > 55) & (t < 90)
    i7 = tr.thrusters.index("m7")
    assert np.median(g[after, i7]) > 0.75
    others = [i for i in range(4, 8) if i != i7]  # the other verticals stay well below it
    assert np.all(np.median(g[after][:, others], axis=0) < np.median(g[after, i7]) - 0.4)
    nis = np.nansum(tr.nis[after]) / tr.nis_dof[after].sum()
    assert 0.5 < nis < 2.0


def test_missing_thruster_column_is_named():
    from mares_logs.errors import MissingChannelError

    with pytest.raises(MissingChannelError, match="thrust_m1_n"):
        replay_n(_frame("healthy_dive.mcap"), load_vehicle("bluerov2_heavy"), load_analysis_config())
