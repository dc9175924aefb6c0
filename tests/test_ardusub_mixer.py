"""ArduSub mixer against the AP_Motors6DOF factor tables (bluerov2.md §1.2, §1.5, §2.2).

Sign reminders (documented in mares_logs/data/ardusub_frames.toml): throttle + = UP, and a
positive `out` on a vertical motor pushes the vehicle DOWN, so "up" gives negative out.
"""

from __future__ import annotations

import numpy as np
import pytest

from mares_logs.sim.ardusub.mixer import MotorParams, load_frame, mix, out_to_pwm, pwm_to_out

HEAVY, ROV2 = load_frame(2), load_frame(1)
R, P, Y, T, F, L = range(6)


def demand(**kw):
    c = np.zeros(6)
    for k, v in kw.items():
        c["roll pitch yaw throttle forward lateral".split().index(k)] = v
    return c


def plain(frame):
    return MotorParams(direction=(1,) * frame.n_motors)


def test_frames_have_the_ardusub_motor_counts_and_names():
    assert (ROV2.n_motors, ROV2.name, HEAVY.n_motors, HEAVY.name) == (6, "VECTORED", 8, "VECTORED_6DOF")
    assert HEAVY.banner == "Frame: VECTORED_6DOF"


def test_heavy_pure_throttle_up_drives_all_four_verticals_negative_and_horizontals_idle():
    out = mix(HEAVY, demand(throttle=0.5), plain(HEAVY))
    np.testing.assert_allclose(out, [0, 0, 0, 0, -0.5, -0.5, -0.5, -0.5])


def test_heavy_pitch_up_lifts_the_front_pair_and_pushes_the_rear_pair_down():
    out = mix(HEAVY, demand(pitch=0.3), plain(HEAVY))
    np.testing.assert_allclose(out[4:], [-0.3, -0.3, 0.3, 0.3])  # m5, m6 front; m7, m8 rear


def test_roll_starboard_down_pushes_the_starboard_verticals_down():
    np.testing.assert_allclose(mix(HEAVY, demand(roll=0.2), plain(HEAVY))[4:], [0.2, -0.2, 0.2, -0.2])
    np.testing.assert_allclose(mix(ROV2, demand(roll=0.2), plain(ROV2))[4:], [0.2, -0.2])


def test_forward_and_yaw_on_the_vectored_horizontals():
    np.testing.assert_allclose(mix(ROV2, demand(forward=0.4), plain(ROV2))[:4], [-0.4, -0.4, 0.4, 0.4])
    np.testing.assert_allclose(mix(ROV2, demand(yaw=0.4), plain(ROV2))[:4], [0.4, -0.4, -0.4, 0.4])


def test_heavy_normalises_the_vertical_group_by_its_largest_sum():
    out = mix(HEAVY, demand(pitch=0.5, throttle=1.0), plain(HEAVY))
    # raw m5..m8 = −1.5, −1.5, −0.5, −0.5 → ÷ 1.5 (no clipping: the pitch/throttle ratio survives)
    np.testing.assert_allclose(out[4:], [-1, -1, -1 / 3, -1 / 3])


def test_bluerov2_forward_vertical_decoupling_limits_the_matching_motors():
    out = mix(ROV2, demand(throttle=1.0, forward=1.0), plain(ROV2))
    # K = 1, |throttle| = 1 → limit 0 for motors whose coupling direction (+1 on m3, m4) matches
    np.testing.assert_allclose(out, [-1, -1, 0, 0, -1, -1])
    out0 = mix(ROV2, demand(throttle=1.0, forward=1.0), MotorParams((1,) * 6, fv_coupling_k=0.0))
    np.testing.assert_allclose(out0, [-1, -1, 1, 1, -1, -1])


def test_mot_direction_mirrors_the_output_about_1500():
    d = (-1, -1, 1, -1, -1, 1)  # the real BlueROV2 of bluerov2.md §2.1
    mp = MotorParams(direction=d)
    c = demand(throttle=0.3, forward=0.2, yaw=-0.1, roll=0.05)
    np.testing.assert_allclose(mix(ROV2, c, mp), np.asarray(d) * mix(ROV2, c, plain(ROV2)))


@pytest.mark.parametrize("pmin, pmax", [(1100, 1900), (1200, 1900)])
def test_pwm_mapping_uses_mot_pwm_min_max(pmin, pmax):
    mp = MotorParams(direction=(1,), pwm_min_us=pmin, pwm_max_us=pmax)
    out = np.array([-1.0, -0.5, 0.0, 0.25, 1.0])
    pwm = out_to_pwm(out, mp)
    expected = [pmin, 1500 - (1500 - pmin) // 2, 1500, 1500 + (pmax - 1500) // 4, pmax]
    np.testing.assert_array_equal(pwm, expected)
    np.testing.assert_allclose(pwm_to_out(pwm, mp), out, atol=1.0 / 300)
