"""ArduSub-like controller, battery model and ROV mission files."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mares_logs.sim.ardusub import battery as bat
from mares_logs.sim.ardusub.controller import (
    ALT_HOLD,
    MANUAL,
    STABILIZE,
    ArduSubController,
    Measurement,
    PilotReference,
    load_gains,
)
from mares_logs.sim.ardusub.loop import ERR_FAILSAFE_BATT, simulate_rov
from mares_logs.sim.ardusub.mission import builtin_rov_missions, load_rov_mission

LEVEL = dict(roll_rad=0.0, pitch_rad=0.0, yaw_rad=0.0, p_rad_s=0.0, q_rad_s=0.0, r_rad_s=0.0)


def steady(ctrl, depth, ref, n=50):
    st = None
    for k in range(n):
        st = ctrl.step(k * 0.02, Measurement(depth_m=depth, depth_is_new=k % 5 == 0, **LEVEL), ref)
    return st


def test_alt_hold_too_shallow_asks_for_down_throttle():
    c = ArduSubController(load_gains(), 0.02)
    st = steady(c, 1.0, PilotReference(ALT_HOLD, depth_m=2.0))
    assert st.demand[3] < -0.1  # throttle + up: negative = go down
    assert st.climb_target_m_s > 0  # + down


def test_stabilize_rolls_back_to_level_and_manual_passes_sticks_through():
    c = ArduSubController(load_gains(), 0.02)
    m = Measurement(1.0, True, **{**LEVEL, "roll_rad": 0.2, "pitch_rad": -0.1})
    st = c.step(0.0, m, PilotReference(STABILIZE, throttle=0.3, forward=0.5))
    assert st.demand[0] < 0 and st.demand[1] > 0  # roll back to port, pitch nose up
    assert st.demand[3:5] == (0.3, 0.5)
    st = c.step(0.02, m, PilotReference(MANUAL, throttle=0.3, forward=0.5, yaw=-0.2, lateral=0.1))
    assert st.demand == (0.0, 0.0, -0.2, 0.3, 0.5, 0.1)


def test_yaw_stick_is_a_rate_demand_and_a_centred_stick_holds_heading():
    c = ArduSubController(load_gains(), 0.02)
    st = c.step(0.0, Measurement(1.0, True, **LEVEL), PilotReference(STABILIZE, yaw=0.5))
    assert st.demand[2] > 0
    m = Measurement(1.0, True, **{**LEVEL, "yaw_rad": 0.3})
    st = c.step(0.02, m, PilotReference(STABILIZE))  # heading captured at 0.0, now 0.3: turn back
    assert st.demand[2] < 0 and math.isclose(st.des_yaw_rad, 0.0)


def test_battery_sags_with_load_and_drains():
    p = bat.BatteryParams()
    i0, i1 = bat.current_a(p, np.zeros(8)), bat.current_a(p, np.full(8, 40.0))
    assert i0 == p.hotel_current_a and i1 > 100
    assert bat.terminal_voltage_v(p, 0.9, i1) < bat.terminal_voltage_v(p, 0.9, i0)
    assert bat.soc_after(p, 0.5, 36.0, 100.0) == pytest.approx(0.5 - 1.0 / 18.0)


def test_every_builtin_rov_mission_loads():
    shipped = builtin_rov_missions()
    assert len(shipped) >= 28
    for name, path in shipped.items():
        assert load_rov_mission(path).name == name


def test_low_battery_triggers_the_failsafe_and_surfaces():
    m = load_rov_mission(builtin_rov_missions()["rov2_low_battery"])
    res = simulate_rov(m)
    assert [e[1:] for e in res.errors] == [(ERR_FAILSAFE_BATT, 1)]
    assert [md[1:] for md in res.modes][-2:] == [(9, 4), (2, 27)]  # SURFACE (battery), ALT_HOLD (surfaced)
    assert res.truth["z"][-1] < 0.3
