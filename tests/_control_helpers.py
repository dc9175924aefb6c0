"""Helpers for the control/replay tests: small missions and a recording controller run."""

from __future__ import annotations

from mares_logs.control.degraded import OneThrusterController
from mares_logs.control.degraded_config import load_degraded_config
from mares_logs.sim.closed_loop import simulate
from mares_logs.sim.mission import mission_from_dict
from mares_logs.vehicle import VerticalModel, load_vehicle

QUIET_SENSORS = dict(depth_sigma_m=0.0, pitch_sigma_rad=0.0, pitch_rate_sigma_rad_s=0.0, surge_sigma_mps=0.0)


def transit_mission(z0: float, z_d: float, duration_s: float = 60.0, u: float = 0.8, *, quiet: bool = True,
                    lever_arm_m: float | None = 0.0, **extra):
    """Constant-speed transit from depth z0 to z_d (sensor at the CB unless lever_arm_m)."""
    sensors = dict(QUIET_SENSORS) if quiet else {}
    if lever_arm_m is not None:
        sensors["depth_x_m"] = lever_arm_m
    return mission_from_dict(dict(name="test_transit", duration_s=duration_s, initial_depth_m=z0,
                                  initial_surge_mps=u,
                                  reference=dict(t_s=[0.0], depth_m=[z_d], surge_mps=[u]),
                                  sensors=sensors, **extra))


def run_one_thruster(mode: str, mission, overrides: dict | None = None, heave_filter_s: float | None = None):
    """Simulate ``mission`` with the ``mode`` controller recording its internals; (result, controller)."""
    vp = load_vehicle()
    mdl = VerticalModel.from_params(vp)
    cfg = load_degraded_config(model=mdl, overrides=overrides)
    c = OneThrusterController(mdl, mode, cfg.gains, required_surge_mps=cfg.mode(mode).required_surge_mps,
                              heave_filter_s=heave_filter_s if heave_filter_s is not None
                              else cfg.mode(mode).heave_filter_s)
    c.history = []
    res = simulate(mission, vp, controller=c)
    return res, c
