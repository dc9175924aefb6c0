"""The normal controller's integral action is configurable; off is the paper's form ("common
backstepping with no integral terms", section IV.B), on is this project's departure."""

from __future__ import annotations

from mares_logs.control.normal import NormalController, load_gains
from mares_logs.sim.closed_loop import simulate
from mares_logs.sim.mission import mission_from_dict
from mares_logs.vehicle import VerticalModel, load_vehicle


def _steady_error(integral: bool) -> float:
    vp = load_vehicle()
    m = mission_from_dict(dict(name="hold", duration_s=80.0, initial_depth_m=2.0, seed=3,
                               reference=dict(t_s=[0.0], depth_m=[2.0]), plant={"buoyancy_delta_n": 5.0},
                               sensors={"depth_x_m": 0.0}))
    c = NormalController(VerticalModel.from_params(vp), load_gains(overrides={"integral_action": integral}))
    tr = simulate(m, vp, controller=c).truth
    return float((tr["z"] - tr["depth_ref_m"])[tr["t_s"] > 60.0].mean())


def test_the_paper_form_leaves_a_buoyancy_offset_the_integral_removes():
    paper, ours = _steady_error(False), _steady_error(True)
    assert paper < -0.01  # 5 N more buoyant than modelled: held shallow without the integral
    assert abs(ours) < 0.3 * abs(paper)


def test_integral_action_is_in_the_shipped_file():
    assert load_gains().integral_action is True
    assert load_gains(overrides={"integral_action": False}).integral_action is False
