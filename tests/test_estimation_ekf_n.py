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


def test_the_paper_filter_did_not_move():
    """States of the paper filter (z, θ, γ_s, γ_b, b_Z, b_M) on bow_fault_hover as the
    hand-written heave/pitch filter computed them before it ran on the one 6-DOF model
    (issue 11): the general machinery must reproduce its special case."""
    golden = [[0.086505006658, -0.00385, 0.0, 0.0, 0.0, 0.0],
              [0.535559654492, 0.001345911315, 0.490915531716, 0.454332991564, 1.41868448127, -0.013061175447],
              [1.50512152776, -3.0584387e-05, 0.192702179216, 0.113044446184, -0.07468231348, -0.022818183848],
              [1.474576157043, 0.003684110893, 0.154551575595, 0.277311650105, -0.516835676851, -0.074378430487],
              [1.442810444986, 0.067445671707, 0.560583624405, 1.707415183389, 1.834992984799, 1.219301529677],
              [1.314844258175, 0.297594173286, 0.340091759491, 1.928033727051, 1.59177345399, 1.16820070748],
              [0.870628738827, 0.972823423086, 0.277696041302, 2.202313915318, 1.098503340218, 0.159524258335],
              [0.099415081199, -0.018618234867, 0.445354930939, 2.445250377244, 2.260346862969, 0.446210449518],
              [0.085275368082, 0.006530344187, 0.445635125862, 2.445534570934, 2.587537230953, -0.007441669053],
              [0.087006135526, 0.021182289229, 0.445635128038, 2.445534566981, 2.933070065846, -0.096289609981]]
    tr = run_ekf(_frame("bow_fault_hover.mcap"), load_vehicle(), load_analysis_config())
    idx = [0, 500, 1500, 3000, 3050, 3100, 3200, 4000, 5000, 6000]
    np.testing.assert_allclose(tr.x[idx][:, [0, 1, 4, 5, 6, 7]], golden, rtol=0, atol=1e-9)
