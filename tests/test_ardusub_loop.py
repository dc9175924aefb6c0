"""ArduSub ROV closed loop: depth hold, faults per motor, mis-set MOT_n_DIRECTION, battery."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from mares_logs.sim.ardusub.loop import simulate_rov
from mares_logs.sim.ardusub.mission import ThrusterFault, builtin_rov_missions, load_rov_mission


def run(name, **changes):
    m = load_rov_mission(builtin_rov_missions()[name])
    if changes:
        m = replace(m, **changes)
    return simulate_rov(m)


@pytest.mark.parametrize("name", ["rov2_healthy", "heavy_healthy"])
def test_alt_hold_keeps_the_healthy_rov_within_a_few_cm(name):
    res = run(name)
    assert res.depth_rms_error_m(after_s=25.0) < 0.04
    eta = res.truth["eta"]
    assert np.max(np.abs(np.degrees(eta[:, 3:5]))) < 10  # stays level while it manoeuvres


def test_a_dead_vertical_motor_on_the_heavy_changes_the_other_motors_pwm():
    base = run("heavy_healthy", duration_s=60.0)
    dead = run("heavy_healthy", duration_s=60.0, faults=(ThrusterFault("m5", "dead", 30.0),))
    k = base.truth["t_s"] >= 35.0
    pb, pd = base.truth["pwm"][k].astype(float), dead.truth["pwm"][k].astype(float)
    # the controller answers the lost front-starboard lift with the other verticals (m6..m8)
    shift = np.mean(np.abs(pd - pb), axis=0)
    assert np.all(shift[5:8] > 5.0), shift
    assert np.allclose(dead.truth["f_eff"][k][:, 4], 0.0)


def test_misset_direction_makes_the_motor_push_the_wrong_way():
    res = run("heavy_healthy", duration_s=20.0, ardusub=replace(load_rov_mission(
        builtin_rov_missions()["heavy_healthy"]).ardusub, misset_direction=(6,)))
    tr = res.truth
    raw_sign = np.sign(tr["out"][:, 5] * res.motors.direction[5])  # sign the mixer asked for
    f = tr["f_cmd"][:, 5]
    big = np.abs(f) > 1.0
    assert big.sum() > 50 and np.all(np.sign(f[big]) == -raw_sign[big])
    assert res.direction_true[5] == -res.motors.direction[5]
    assert any(f["kind"] == "misset_direction" and f["thruster"] == "m6" for f in res.ground_truth["faults"])


def test_crash_check_disarms_a_heavy_flipped_by_a_reversed_vertical():
    res = run("heavy_reversed_m7", duration_s=70.0)
    assert [e[1:] for e in res.errors] == [(12, 1)]
    t_err = (res.errors[0][0] - res.ev[0][0]) / 1e9
    after = res.truth["t_s"] > t_err + 0.05
    assert 45.0 < t_err < 60.0 and np.all(res.truth["pwm"][after] == 1500)  # disarmed: neutral PWM
    assert not res.samples["heartbeat"]["armed"][-1]


def test_model_errors_and_waves_reach_the_plant_but_not_the_controller():
    from mares_logs.sim.mission import PlantErrors, Waves

    base = run("heavy_healthy", duration_s=40.0)
    heavier = run("heavy_healthy", duration_s=40.0, plant=PlantErrors(buoyancy_delta_n=-6.0))
    k = base.truth["t_s"] > 30.0
    # 6 N heavier: the depth loop's integrator ends up pushing ~6 N more upward on the verticals
    up = -(heavier.truth["f_act"][k][:, 4:].sum(axis=1) - base.truth["f_act"][k][:, 4:].sum(axis=1)).mean()
    assert 4.0 < up < 8.0
    assert heavier.ground_truth["model_errors"]["buoyancy_delta_n"] == -6.0
    wavy = run("heavy_healthy", duration_s=40.0,
               waves=Waves(period_s=(6.0,), heave_amplitude_n=(8.0,), pitch_amplitude_nm=(0.5,)))
    assert np.abs(wavy.truth["wave_force_n"]).max() > 2.0
    assert not np.array_equal(wavy.truth["pwm"], base.truth["pwm"])
