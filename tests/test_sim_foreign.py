"""The foreign autopilot and the plant's thrust curve (issue 14's benchmark plant)."""

import numpy as np
import pytest

from mares_logs.sim import mission_from_dict, simulate
from mares_logs.sim.pid_autopilot import PitchPriorityPID, pitch_priority
from mares_logs.vehicle import load_vehicle


def test_pitch_priority_keeps_the_moment_and_cuts_the_heave():
    f_s, f_b, alpha = pitch_priority(F_z=40.0, M=2.0, x_s=-0.5, x_b=0.5, lim=15.0)
    assert max(abs(f_s), abs(f_b)) == pytest.approx(15.0)
    assert 0.5 * f_s - 0.5 * f_b == pytest.approx(2.0)  # M = −x_s f_s − x_b f_b kept exactly
    assert 0 < alpha < 1
    f_s, f_b, alpha = pitch_priority(F_z=4.0, M=1.0, x_s=-0.5, x_b=0.5, lim=15.0)
    assert (f_s + f_b, 0.5 * f_s - 0.5 * f_b, alpha) == pytest.approx((4.0, 1.0, 1.0))


def _hover(plant):
    m = {"name": "t", "duration_s": 40.0, "seed": 1, "initial_depth_m": 2.0,
         "reference": {"t_s": [0.0], "depth_m": [2.0]}, "plant": plant}
    vp = load_vehicle()
    return simulate(mission_from_dict(m), controller=PitchPriorityPID(vp)).truth


def test_the_pid_holds_a_trimmed_plant_and_the_cg_shift_loads_the_thrusters_unequally():
    tr = _hover({"buoyancy_delta_n": 2.0, "cg_x_delta_m": 0.004, "thruster_lag_scale": 1.5})
    late = tr.t_s > 25
    assert np.abs(tr.z[late] - 2.0).max() < 0.05
    # static trim: f_s + f_b = 5 N, f_s − f_b = 2 x_G W / 0.5 m lever ... = 2·0.004·313.9 = 2.5 N
    fs, fb = tr.f_cmd_stern[late].mean(), tr.f_cmd_bow[late].mean()
    assert fs + fb == pytest.approx(5.0, abs=0.3) and fs - fb == pytest.approx(2.51, abs=0.3)


def test_a_weaker_thrust_curve_needs_more_command():
    nominal = _hover({"buoyancy_delta_n": 2.0})
    weak = _hover({"buoyancy_delta_n": 2.0, "stern_gain": 0.8, "bow_gain": 0.8})
    late = nominal.t_s > 25
    ratio = (weak.f_cmd_stern[late] + weak.f_cmd_bow[late]).mean() / (
        nominal.f_cmd_stern[late] + nominal.f_cmd_bow[late]).mean()
    assert ratio == pytest.approx(1.25, rel=0.05)
