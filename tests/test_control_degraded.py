"""One-thruster controllers (paper section IV.A): the law, its signs, its bounds, and what the
theory promises along simulated trajectories."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from _control_helpers import run_one_thruster, transit_mission

from mares_logs.control.base import Observation, Reference
from mares_logs.control.degraded import OneThrusterController, virtual_pitch
from mares_logs.control.degraded_config import (
    DegradedGains,
    bound_violations,
    load_degraded_config,
)
from mares_logs.errors import ConfigError
from mares_logs.vehicle import VerticalModel, load_vehicle
from mares_logs.vehicle.dynamics import BOW, STERN


@pytest.fixture(scope="module")
def mdl():
    return VerticalModel.from_params(load_vehicle())


# --- configuration bounds -----------------------------------------------------------------
def test_shipped_config_satisfies_the_paper_bounds(mdl):
    cfg = load_degraded_config(model=mdl)
    g = cfg.gains
    assert g.w_max_mps / g.epsilon < g.k_z_m_s <= cfg.bow_only.required_surge_mps - g.depth_rate_max_m_s
    assert g.w_max_mps < math.tanh(1 / g.k_sigma_per_s) * g.k_z_m_s
    assert g.mu_m == pytest.approx(g.boundary_m / math.atanh(g.epsilon))


@pytest.mark.parametrize("overrides, needle", [
    ({"k_z_m_s": 0.2}, "w_max/ε"),  # K_z below w_max/ε = 0.222
    ({"k_z_m_s": 0.75}, "arcsin"),  # K_z above u − |ż_d|max = 0.7
    ({"k_sigma_per_s": 5.0}, "tanh(1/k_σ)"),  # σ cannot absorb w_max
])
def test_bound_violations_are_one_line_config_errors_naming_the_file(overrides, needle):
    with pytest.raises(ConfigError) as exc:
        load_degraded_config(overrides=overrides)
    msg = str(exc.value)
    assert needle in msg and "controller_degraded.toml" in msg and "\n" not in msg


def test_integrator_condition_is_not_checked_without_the_integrator():
    g = DegradedGains(k_sigma_per_s=5.0, integrator=False)
    assert bound_violations(g, 0.8) == []
    assert bound_violations(replace(g, integrator=True), 0.8)


def test_required_surge_enters_the_arcsin_bound(tmp_path):
    p = tmp_path / "deg.toml"
    p.write_text("[bow_only]\nrequired_surge_mps = 0.4\n")
    with pytest.raises(ConfigError, match=r"\[bow_only\] at u = 0.4"):
        load_degraded_config(p)


def test_thruster_without_pitch_authority_is_refused(mdl):
    vp = load_vehicle()
    flat = replace(vp, thrusters=tuple(replace(t, position_m=(1e-5, 0.0, 0.0)) if t.name == "bow" else t
                                        for t in vp.thrusters))  # the file needs x_bow > 0
    with pytest.raises(ConfigError, match="S_q M⁻¹ P_vi"):
        load_degraded_config(model=VerticalModel.from_params(flat))
    with pytest.raises(ConfigError, match="effectiveness_min"):
        OneThrusterController(VerticalModel.from_params(flat), "bow_only")
    OneThrusterController(VerticalModel.from_params(flat), "stern_only")  # the stern still can


def test_unknown_key_in_the_file_is_an_error(tmp_path):
    p = tmp_path / "deg.toml"
    p.write_text("[gains]\nk_zz = 1.0\n")
    with pytest.raises(ConfigError, match=str(p)):
        load_degraded_config(p)


# --- the virtual control (eq. 20) and its derivative ------------------------------------------
G = DegradedGains()


def test_theta_d_sign_too_shallow_pitches_nose_down():
    # z down: too shallow is e_z < 0; going deeper at u > 0 needs θ < 0 (ż = −u sin θ > 0)
    shallow = virtual_pitch(-0.3, 0.0, 0.0, 0.0, 0.8, 0.0, 0.0, 0.0, G)
    deep = virtual_pitch(+0.3, 0.0, 0.0, 0.0, 0.8, 0.0, 0.0, 0.0, G)
    assert shallow.theta_d_rad < 0 < deep.theta_d_rad
    # and with θ = θ_d the kinematics drive e_z toward 0: ė_z = −u sin θ_d
    assert -0.8 * math.sin(shallow.theta_d_rad) > 0 > -0.8 * math.sin(deep.theta_d_rad)


def test_theta_d_matches_eq_20():
    e_z, sig, zd_dot, u = 0.2, -0.05, 0.03, 0.8
    got = virtual_pitch(e_z, sig, zd_dot, 0.0, u, 0.0, 0.0, 0.0, G).theta_d_rad
    want = math.asin(-(zd_dot - G.k_z_m_s * math.tanh((e_z + sig) / G.mu_m)) / u)
    assert got == pytest.approx(want, abs=1e-12)


def test_theta_d_rate_is_the_time_derivative_along_a_trajectory():
    """Analytic θ̇_d (chain rule through tanh and arcsin) vs a central difference of θ_d along a
    smooth trajectory where e_z, σ, ż_d, u obey the kinematics the formula assumes."""
    g = G

    def traj(t):
        theta, w, u = 0.1 * math.sin(0.7 * t), 0.05 * math.cos(0.3 * t), 0.8 + 0.1 * math.sin(0.5 * t)
        return theta, w, u

    # integrate e_z and σ finely with their ODEs: ė_z = −u sin θ + w cos θ − ż_d, σ̇ from eq. 20
    dt, T = 1e-4, 3.0
    e_z, sig, t = 0.25, 0.0, 0.0
    zd_dot = lambda t: 0.05 * math.sin(0.4 * t)  # noqa: E731
    zd_ddot = lambda t: 0.02 * math.cos(0.4 * t)  # noqa: E731
    states = []
    while t < T:
        th, w, u = traj(t)
        vp = virtual_pitch(e_z, sig, zd_dot(t), zd_ddot(t), u, 0.05 * math.cos(0.5 * t), th, w, g)
        states.append((t, vp.theta_d_rad, vp.theta_d_rate_rad_s, vp.clipped))
        e_z += dt * (-u * math.sin(th) + w * math.cos(th) - zd_dot(t))
        sig += dt * vp.sigma_dot_m_s
        t += dt
    tt = np.array([s[0] for s in states])
    th_d = np.array([s[1] for s in states])
    rate = np.array([s[2] for s in states])
    # (the argument enters the smooth clip's limited region on this trajectory: the chain rule
    # through it, and σ̇ held by the anti-windup, keep the analytic rate exact there too)
    numeric = np.gradient(th_d, tt)
    inner = slice(10, -10)
    assert np.max(np.abs(numeric[inner] - rate[inner])) < 1e-3 * max(1e-3, np.max(np.abs(rate)))


def test_arcsin_argument_is_clipped_and_small_surge_is_guarded():
    hard = replace(G, clip="hard")
    far = virtual_pitch(-5.0, 0.0, 0.0, 0.0, 0.8, 0.0, 0.0, 0.0, hard)
    assert far.clipped and far.theta_d_rad == pytest.approx(-G.theta_max_rad)
    assert far.theta_d_rate_rad_s == 0.0
    # the smooth clip: inside ±θ_max, identity below the knee
    for e in (-5.0, -50.0):
        soft = virtual_pitch(e, 0.0, 0.0, 0.0, 0.8, 0.0, 0.0, 0.0, G)
        assert soft.clipped and -G.theta_max_rad < soft.theta_d_rad < -math.asin(G.clip_knee * math.sin(
            G.theta_max_rad))
    near = virtual_pitch(-0.1, 0.0, 0.0, 0.0, 0.8, 0.0, 0.0, 0.0, G)
    assert near.theta_d_rad == virtual_pitch(-0.1, 0.0, 0.0, 0.0, 0.8, 0.0, 0.0, 0.0, hard).theta_d_rad
    stopped = virtual_pitch(-0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, G)
    at_umin = virtual_pitch(-0.1, 0.0, 0.0, 0.0, G.u_min_mps, 0.0, 0.0, 0.0, G)
    assert math.isfinite(stopped.theta_d_rad) and stopped.theta_d_rad == pytest.approx(at_umin.theta_d_rad)


# --- eq. 26: the thruster force and its sign --------------------------------------------------
@pytest.mark.parametrize("mode, index, x_attr",
                         [("bow_only", BOW, "x_bow"), ("stern_only", STERN, "x_stern")])
def test_force_pitches_the_way_theta_d_asks(mdl, mode, index, x_attr):
    """Too shallow at θ = 0: θ_d < 0, so the thruster's pitch moment −x_i f_i must be nose-down
    (< 0) beyond what holds the vehicle at rest; the other vertical thruster stays at 0 N."""
    c = OneThrusterController(mdl, mode, G)
    zero = c.command(0.0, Observation(0.0, 1.0, 0.0, 0.0, 0.0, 0.8), Reference(1.0, surge_mps=0.8))
    c.reset()
    f = c.command(0.0, Observation(0.0, 0.7, 0.0, 0.0, 0.0, 0.8), Reference(1.0, surge_mps=0.8))
    assert c.state.theta_d_rad < 0
    x_i = getattr(mdl, x_attr)
    assert -x_i * (f[index] - zero[index]) < 0
    other = STERN if index == BOW else BOW
    assert f[other] == 0.0
    assert abs(f[index]) <= mdl.params.vertical_pair.vertical_limit_n


def test_force_realises_the_commanded_pitch_acceleration(mdl):
    """With the nominal model, f_i of eq. 26 makes q̇ = q̇_d − K_q e_q exactly (unsaturated)."""
    from mares_logs.vehicle.dynamics import nu_dot

    c = OneThrusterController(mdl, "bow_only", G)
    obs = Observation(0.0, 1.02, 0.0, -0.05, 0.01, 0.8)
    f = c.command(0.0, obs, Reference(1.0, surge_mps=0.8))
    assert not c.state.saturated
    q_dot = nu_dot(np.array([0.8, 0.0, 0.01]), -0.05, f, mdl)[2]
    # first step: the θ̈_d filter starts at θ̇_d, so q̇_d = −K_θ (q − θ̇_d)
    st = c.state
    q_d_dot = -G.k_theta_per_s * (0.01 - st.theta_d_rate_rad_s)
    assert q_dot == pytest.approx(q_d_dot - G.k_q_per_s * st.e_q_rad_s, rel=1e-9, abs=1e-12)


# --- along simulated trajectories ---------------------------------------------------------------
def test_lyapunov_function_decreases_outside_the_boundary_layer():
    """Bow-only from 2 m too shallow: V₃ = ½(e_z² + e_θ² + e_q²) (eqs. 14, 21, 24) never grows
    on a step where |e_z + σ| > b, and the vehicle ends inside the layer near z_d."""
    res, c = run_one_thruster("bow_only", transit_mission(0.5, 2.5, duration_s=40.0))
    H = c.history
    z = res.truth["z"].to_numpy()
    zd = res.truth["depth_ref_m"].to_numpy()
    V = np.array([0.5 * ((z[k] - zd[k]) ** 2 + h.e_theta_rad ** 2 + h.e_q_rad_s ** 2)
                  for k, h in enumerate(H)])
    outside = np.array([abs(h.s_m) > G.boundary_m for h in H])
    assert outside.sum() > 100  # the test sees a real stretch outside the layer
    dV = np.diff(V)
    assert np.all(dV[outside[:-1] & outside[1:]] <= 1e-12)
    assert abs(H[-1].s_m) < G.boundary_m and abs(z[-1] - 2.5) < 0.05


def _steady_error(res, last_s=20.0):
    t = res.truth["t_s"].to_numpy()
    sel = t >= t[-1] - last_s
    return float(np.mean(res.truth["z"].to_numpy()[sel] - res.truth["depth_ref_m"].to_numpy()[sel]))


def test_conditional_integrator_removes_the_steady_error_of_an_unmodelled_heave_force():
    """Ablation: +4 N buoyancy the controller does not know (and the trim heave speed it needs).
    Without the integrator (σ ≡ 0, eq. 16) the error stays at s* = μ φ⁻¹(w*/K_z), tens of cm.
    With it (k_σ = 1) only the tanh residual s* − μ tanh(s*/μ) is left (a few cm, docs/method.md),
    and with the saturated φ of Singh & Khalil the error goes to ~0."""
    m = transit_mission(1.5, 1.5, duration_s=90.0, plant={"buoyancy_delta_n": 4.0})
    e_tanh = _steady_error(run_one_thruster("bow_only", m)[0])
    e_sat = _steady_error(run_one_thruster("bow_only", m, {"sigmoid": "sat"})[0])
    e_none = _steady_error(run_one_thruster("bow_only", m, {"integrator": False})[0])
    assert e_none < -0.25  # held shallow: the buoyancy wins until the error makes enough pitch
    assert abs(e_tanh) < 0.05 and abs(e_tanh) < 0.2 * abs(e_none)
    assert abs(e_sat) < 0.01  # what is left is the heave observer's bias under the 4 N model error


def test_leak_k_sigma_sets_the_steady_error_as_method_md_predicts():
    """e_z* = s* − μ tanh(s*/μ)/k_σ: a leak above 1 leaves a larger error of the same sign."""
    m = transit_mission(1.5, 1.5, duration_s=90.0, plant={"buoyancy_delta_n": 4.0})
    e1 = _steady_error(run_one_thruster("bow_only", m, {"sigmoid": "sat"})[0])
    e15 = _steady_error(run_one_thruster("bow_only", m, {"sigmoid": "sat", "k_sigma_per_s": 1.5})[0])
    e07 = _steady_error(run_one_thruster("bow_only", m, {"sigmoid": "sat", "k_sigma_per_s": 0.7})[0])
    # sat inside the layer: e_z* = s*(1 − 1/k_σ): too shallow for k_σ > 1, too deep for k_σ < 1
    assert e15 < -0.05 and e07 > 0.05 and abs(e1) < 0.01


def test_flipping_the_thruster_column_sign_loses_depth_control(mdl):
    """A controller that believes the bow moment has the other sign (thruster column negated)
    drives the vehicle away: the sign convention of P_vi is load-bearing."""
    m = transit_mission(1.0, 1.5, duration_s=30.0)
    good, _ = run_one_thruster("bow_only", m)
    vp = load_vehicle()
    P = np.array(mdl.P)
    P[2, BOW] = -P[2, BOW]  # moment +x_b f_b instead of −x_b f_b
    from mares_logs.sim.closed_loop import simulate

    wrong = OneThrusterController(replace(mdl, P=P), "bow_only", G)
    bad = simulate(m, vp, controller=wrong)
    err_good = abs(good.truth["z"].iloc[-1] - 1.5)
    err_bad = np.max(np.abs(bad.truth["z"].to_numpy() - 1.5))
    assert err_good < 0.05 and err_bad > 0.3


def test_stern_only_tracks_depth_too():
    res, _ = run_one_thruster("stern_only", transit_mission(1.0, 1.5, duration_s=60.0))
    assert abs(_steady_error(res)) < 0.03


def test_nose_sensor_lever_arm_offsets_the_true_depth_unless_corrected():
    """Depth sensor 0.7 m forward: holding depth bow-only needs θ < 0, so the reading z − x_s sin θ
    is deeper than the centre. By default (as on the vehicle) the sensor is held at z_d and the
    centre sits x_s |sin θ| shallower; with the correction the centre is held."""
    m = transit_mission(1.5, 1.5, duration_s=70.0, lever_arm_m=0.7)
    plain, _ = run_one_thruster("bow_only", m, {"sigmoid": "sat"})
    fixed, _ = run_one_thruster("bow_only", m, {"sigmoid": "sat", "correct_depth_lever_arm": True})
    th = float(np.mean(plain.truth["theta"].to_numpy()[-1000:]))
    assert th < 0
    assert _steady_error(plain) == pytest.approx(0.7 * math.sin(th), abs=0.02)
    assert abs(_steady_error(fixed)) < 0.01


# --- issue 19: anti-windup, bumpless clip release, reference governor, noise ------------------
def _step_mission(dz: float, quiet: bool = True):
    """Hold 1.0 m at 0.8 m/s for 30 s (σ settles at its trim value), then a sharp step of z_d."""
    from _control_helpers import QUIET_SENSORS

    from mares_logs.sim.mission import mission_from_dict

    sensors = dict(QUIET_SENSORS, depth_x_m=0.0) if quiet else {}
    return mission_from_dict(dict(
        name="step", duration_s=90.0, initial_depth_m=1.0, initial_surge_mps=0.8, plant={"buoyancy_delta_n": 2.0},
        reference=dict(t_s=[0.0, 30.0, 30.02], depth_m=[1.0, 1.0, 1.0 + dz], surge_mps=[0.8] * 3, blend_s=0.0),
        sensors=sensors))


def _overshoot(res, z_final: float) -> float:
    tr = res.truth
    return float(tr["z"][tr["t_s"] > 30.0].max() - z_final)


@pytest.mark.parametrize("mode", ["bow_only", "stern_only"])
@pytest.mark.parametrize("dz", [0.5, 1.0, 2.0])
def test_depth_steps_overshoot_by_at_most_10_cm(mode, dz):
    res, _ = run_one_thruster(mode, _step_mission(dz))
    assert _overshoot(res, 1.0 + dz) <= 0.10
    assert abs(res.truth["z"].iloc[-1] - (1.0 + dz)) < 0.05  # and it gets there


def test_without_the_governor_and_anti_windup_stern_only_overshoots():
    """The same step with the former law (hard clip, no anti-windup, no governor): > 10 cm."""
    res, _ = run_one_thruster("stern_only", _step_mission(1.0),
                              {"reference_governor": False, "anti_windup": False, "clip": "hard"})
    assert _overshoot(res, 2.0) > 0.10


def test_smooth_clip_releases_without_a_jump_and_anti_windup_holds_sigma():
    """From 1 m below the reference at t = 0 (the governor starts at z_d, so the argument is
    limited): with the hard clip θ̇_d jumps at release; with the smooth one it does not, and
    σ is held while the argument is limited."""
    m = transit_mission(1.0, 3.0, duration_s=60.0)
    _, hard = run_one_thruster("bow_only", m, {"clip": "hard", "anti_windup": False})
    _, soft = run_one_thruster("bow_only", m)
    jump = [float(np.max(np.abs(np.diff([h.theta_d_rate_rad_s for h in c.history])))) for c in (hard, soft)]
    assert any(h.clipped for h in soft.history) and any(h.clipped for h in hard.history)
    assert jump[0] > 0.1 and jump[1] < 0.02
    sig = [max(abs(h.sigma_m) for h in c.history) for c in (hard, soft)]
    assert sig[1] < 0.6 * sig[0]


def test_stern_only_command_noise_is_comparable_to_bow_only():
    """Hold at 1.5 m with the vehicle file's sensor noise: the stern-only command used to carry
    3× the bow-only noise (depth noise through ŵ in θ̇_d); the stern mode's heave_filter_s
    brings it within 1.3×. Without the filter the ratio is back above 2."""
    m = transit_mission(1.5, 1.5, duration_s=60.0, quiet=False, lever_arm_m=None)
    std = {}
    for mode, col, hf in (("bow_only", "f_cmd_bow", None), ("stern_only", "f_cmd_stern", None),
                          ("stern_raw", "f_cmd_stern", 0.0)):
        res, _ = run_one_thruster(mode.replace("_raw", "_only"), m, heave_filter_s=hf)
        std[mode] = float(np.std(res.truth[col].to_numpy()[1000:]))
    assert std["stern_only"] < 1.3 * std["bow_only"]
    assert std["stern_raw"] > 2.0 * std["bow_only"]
