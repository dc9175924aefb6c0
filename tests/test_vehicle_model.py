"""Tests that fail for a wrong vertical-plane model (issue 2, "Vehicle model")."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.optimize import brentq

from mares_logs.errors import ConfigError
from mares_logs.numerics import rk4_step
from mares_logs.vehicle import (
    VerticalModel,
    f_full,
    f_reduced,
    jacobian_reduced,
    load_vehicle,
    pitch_effectiveness,
    trim_forces,
)
from mares_logs.vehicle.checks import check_vehicle
from mares_logs.vehicle.dynamics import BOW, STERN


def _replace(vp, section, **changes):
    part = getattr(vp, section)
    new = part.with_values(**changes) if hasattr(part, "with_values") else dataclasses.replace(part, **changes)
    return dataclasses.replace(vp, **{section: new})


def _simulate(mdl, x0, f, seconds, dt=0.01):
    x = np.array(x0, dtype=float)
    for k in range(int(round(seconds / dt))):
        x = rk4_step(f_full, k * dt, x, dt, np.asarray(f, dtype=float), mdl)
    return x


def test_defaults_load_and_pass_checks(vehicle):
    assert check_vehicle(vehicle) == []
    assert vehicle.rigid_body.B - vehicle.rigid_body.W == pytest.approx(3.0)


def test_mass_matrix_spd(model):
    assert np.allclose(model.M, model.M.T)
    assert np.linalg.eigvalsh(model.M).min() > 0


@pytest.mark.parametrize("u,theta", [(0.0, 0.0), (1.0, 0.0), (0.0, 0.1), (0.8, -0.05)])
def test_exact_equilibrium_under_trim(model, u, theta):
    f = trim_forces(model, u=u, theta=theta)
    x = np.array([5.0, theta, u, 0.0, 0.0])
    xdot = f_full(0.0, x, f, model)
    # ż = −u sin θ is kinematic (the vehicle glides along its pitch); the dynamics must be at rest
    assert np.allclose(xdot[1:], 0.0, atol=1e-12)
    assert xdot[0] == pytest.approx(-u * np.sin(theta), abs=1e-12)


def test_trim_holds_over_time(model):
    f = trim_forces(model)
    x = _simulate(model, [2.0, 0.0, 0.0, 0.0, 0.0], f, 20.0)
    assert np.allclose(x, [2.0, 0.0, 0.0, 0.0, 0.0], atol=1e-9)


def test_positive_bow_force_pitches_nose_down(model):
    f = trim_forces(model)
    f[BOW] += 2.0
    x = _simulate(model, [2.0, 0.0, 0.0, 0.0, 0.0], f, 1.0)
    assert x[1] < -1e-3, "θ must become negative (nose down)"
    f = trim_forces(model)
    f[STERN] += 2.0
    x = _simulate(model, [2.0, 0.0, 0.0, 0.0, 0.0], f, 1.0)
    assert x[1] > 1e-3, "a positive stern force pushes the tail down: nose up"


def test_positive_buoyancy_margin_makes_vehicle_rise(model):
    x = _simulate(model, [2.0, 0.0, 0.0, 0.0, 0.0], np.zeros(4), 10.0)
    assert x[0] < 2.0 - 0.05, "with B > W and no thrust, depth must decrease"
    assert x[3] < 0, "heave speed must be negative (upwards)"


def test_steady_heave_speed_matches_damping_law(vehicle):
    # no pitch coupling from heave, so θ stays 0 and the heave equation stands alone
    vp = _replace(vehicle, "damping", M_ww_kg=0.0)
    mdl = VerticalModel.from_params(vp)
    F = 6.0  # N down, shared equally so no pitch moment (x_stern = −x_bow)
    f = np.array([0.0, 0.0, F / 2, F / 2])
    x = _simulate(mdl, [2.0, 0.0, 0.0, 0.0, 0.0], f, 200.0, dt=0.05)
    d = vp.damping
    net = F - vp.rigid_body.buoyancy_margin_n  # W − B + F

    def residual(w):
        return d.Z_w_kg_s * w + d.Z_ww_kg_m * w * abs(w) + net

    w_star = brentq(residual, 0.0, 5.0)
    # closed form of Z_ww w² + Z_w w + net = 0, positive root
    closed = (-d.Z_w_kg_s - np.sqrt(d.Z_w_kg_s**2 - 4 * d.Z_ww_kg_m * net)) / (2 * d.Z_ww_kg_m)
    assert w_star == pytest.approx(closed, rel=1e-9)
    assert abs(x[1]) < 1e-9
    assert x[3] == pytest.approx(closed, rel=1e-6)


@pytest.mark.parametrize("seed", range(5))
def test_jacobian_matches_finite_differences(model, seed):
    rng = np.random.default_rng(seed)
    x = np.array([3.0, rng.uniform(-0.4, 0.4), rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3)])
    fv = rng.uniform(-10, 10, 2)
    u = rng.uniform(0, 1.5)
    A, B = jacobian_reduced(x, fv, u, model)
    eps = 1e-6
    A_fd = np.column_stack([(f_reduced(x + eps * e, fv, u, model) - f_reduced(x - eps * e, fv, u, model))
                            / (2 * eps) for e in np.eye(4)])
    B_fd = np.column_stack([(f_reduced(x, fv + eps * e, u, model) - f_reduced(x, fv - eps * e, u, model))
                            / (2 * eps) for e in np.eye(2)])
    assert np.allclose(A, A_fd, atol=1e-6, rtol=1e-5)
    assert np.allclose(B, B_fd, atol=1e-8, rtol=1e-6)


def test_reduced_model_matches_full_model_at_constant_surge(model):
    x5 = np.array([3.0, 0.1, 0.0, 0.05, -0.02])
    f = np.array([0.0, 0.0, 3.0, -1.0])
    full = f_full(0.0, x5, f, model)
    red = f_reduced(x5[[0, 1, 3, 4]], f[2:], 0.0, model)
    assert np.allclose(red[:2], full[:2])
    # at u = 0 and q ≈ 0 the surge row hardly moves; the reduced rows assume u̇ = 0
    assert np.allclose(red[2:], full[3:], atol=abs(full[2]) * 0.1 + 1e-9)


def test_pitch_effectiveness_signs(model):
    eff = pitch_effectiveness(model)
    assert eff[0] > 0 and eff[1] < 0  # stern force pitches nose up, bow force nose down


def test_checks_reject_bad_vehicles(vehicle):
    bad = _replace(vehicle, "added_mass", Z_qdot_kg_m=-3.0)  # M no longer symmetric
    assert any("symmetric" in p for p in check_vehicle(bad))
    bad = _replace(vehicle, "rigid_body", buoyancy_margin_n=40.0)
    assert any("trim not reachable in heave" in p for p in check_vehicle(bad))
    bad = _replace(vehicle, "added_mass", M_qdot_kg_m2=-1e9)  # huge inertia: thrusters can't pitch
    assert any("pitch effect" in p for p in check_vehicle(bad))


def test_vehicle_file_errors_name_the_file(tmp_path):
    p = tmp_path / "v.toml"
    p.write_text("name = 'x'\n[rigid_body]\nmass_kg = 'heavy'\n")
    with pytest.raises(ConfigError, match=str(p)):
        load_vehicle(p)
    with pytest.raises(ConfigError, match="no such file"):
        load_vehicle(tmp_path / "missing.toml")


def test_unknown_key_is_an_error(tmp_path):
    from mares_logs.config import packaged_data

    text = packaged_data("vehicle_mares.toml").read_text()
    text = text.replace("mass_kg = 32.0", "mass_kg = 32.0\nmas_kg = 1")
    p = tmp_path / "v.toml"
    p.write_text(text)
    with pytest.raises(ConfigError, match="mas_kg"):
        load_vehicle(p)


def test_thrust_curve_round_trip(vehicle):
    tc = vehicle.thrust_curve
    forces = np.array([-15, -7.5, -0.1, 0.0, 0.1, 7.5, 15.0])
    assert np.allclose(tc.force(tc.pwm(forces)), forces)
    assert tc.pwm(0.0) == pytest.approx(1500.0)
