"""The one 6-DOF model: compiled kernels against the reference, Jacobian against finite
differences for every shipped vehicle, and sign tests per DOF from the thruster geometry."""

from __future__ import annotations

import numpy as np
import pytest

from mares_logs.errors import ConfigError
from mares_logs.vehicle import (
    DOF_NAMES,
    ReducedModel,
    SixDofModel,
    VerticalModel,
    f_reduced,
    load_vehicle,
    state_derivative,
)
from mares_logs.vehicle import _kernels6 as K6
from mares_logs.vehicle.checks import check_vehicle, trim_thrust
from mares_logs.vehicle.model import generalized_force, reduced_derivative

VEHICLES = ("mares", "bluerov2", "bluerov2_heavy")


def _random_state(rng, n_thr):
    eta = np.concatenate([rng.normal(0, 3, 3), rng.uniform(-0.6, 0.6, 3)])
    nu = np.concatenate([rng.normal(0, 0.5, 3), rng.normal(0, 0.4, 3)])
    f = rng.normal(0, 8, n_thr)
    return eta, nu, f


@pytest.mark.parametrize("name", VEHICLES)
def test_compiled_derivative_equals_reference(name):
    vp = load_vehicle(name)
    mdl = SixDofModel.from_params(vp)
    P = K6.pack(mdl)
    rng = np.random.default_rng(1)
    for _ in range(50):
        eta, nu, f = _random_state(rng, len(vp.thrusters))
        tau_ext = rng.normal(0, 2, 6)
        ref = state_derivative(np.concatenate([eta, nu]), f, mdl, tau_ext, 0.8)
        out = np.empty(12)
        K6.full_derivative(np.concatenate([eta, nu]), f, tau_ext, 0.8, P, out)
        np.testing.assert_allclose(out, ref, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("name", VEHICLES)
def test_compiled_reduced_equals_reference(name):
    vp = load_vehicle(name)
    mdl = SixDofModel.from_params(vp)
    red = ReducedModel.from_model(mdl)
    P, R = K6.pack(mdl), K6.pack_reduced(red)
    rng = np.random.default_rng(2)
    for _ in range(50):
        eta, nu, f = _random_state(rng, len(vp.thrusters))
        inp = np.concatenate([eta, nu])
        x = np.concatenate([eta[red.pose], nu[red.dofs]]) + rng.normal(0, 0.1, red.n)
        bias = rng.normal(0, 1, red.dofs.size)
        nudot = rng.normal(0, 0.3, 6)
        ref = reduced_derivative(x, f, red, inp, nudot, bias)
        out = np.empty(red.n)
        K6.reduced_derivative(x, f, bias, inp, nudot, P, R, out)
        np.testing.assert_allclose(out, ref, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("name", VEHICLES)
@pytest.mark.parametrize("dofs", ["file", "all"])
def test_compiled_jacobian_equals_finite_differences(name, dofs):
    vp = load_vehicle(name)
    mdl = SixDofModel.from_params(vp)
    red = ReducedModel.from_model(mdl, None if dofs == "file" else DOF_NAMES)
    P, R = K6.pack(mdl), K6.pack_reduced(red)
    rng = np.random.default_rng(3)
    zero_b = np.zeros(red.dofs.size)
    for _ in range(30):
        eta, nu, f = _random_state(rng, len(vp.thrusters))
        # keep velocities away from 0 so |·| is differentiable at the test point
        nu = np.where(np.abs(nu) < 0.05, 0.05 * np.sign(nu + 1e-9), nu)
        inp = np.concatenate([eta, nu])
        x = np.concatenate([eta[red.pose], nu[red.dofs]])
        A = np.empty((red.n, red.n))
        K6.reduced_jacobian(x, inp, P, R, A)
        h = 1e-6
        fd = np.empty_like(A)
        for j in range(red.n):
            xp, xm = x.copy(), x.copy()
            xp[j] += h
            xm[j] -= h
            op, om = np.empty(red.n), np.empty(red.n)
            K6.reduced_derivative(xp, f, zero_b, inp, np.zeros(6), P, R, op)
            K6.reduced_derivative(xm, f, zero_b, inp, np.zeros(6), P, R, om)
            fd[:, j] = (op - om) / (2 * h)
        np.testing.assert_allclose(A, fd, rtol=1e-5, atol=1e-6)
    # the input matrix: ∂ν̇_S/∂f
    G = K6.input_matrix(P, R)
    x = np.zeros(red.n)
    base = np.empty(red.n)
    K6.reduced_derivative(x, np.zeros(len(vp.thrusters)), zero_b, np.zeros(12), np.zeros(6), P, R, base)
    for i in range(len(vp.thrusters)):
        f = np.zeros(len(vp.thrusters))
        f[i] = 1.0
        o = np.empty(red.n)
        K6.reduced_derivative(x, f, zero_b, np.zeros(12), np.zeros(6), P, R, o)
        np.testing.assert_allclose(o[red.n_pose:] - base[red.n_pose:], G[:, i], atol=1e-12)


def _push(vp, name, force=10.0):
    """Generalized force of +force [N] on one thruster (vehicle at rest, level, neutral)."""
    mdl = SixDofModel.from_params(vp)
    f = np.zeros(len(vp.thrusters))
    f[vp.thruster_names.index(name)] = force
    return generalized_force(np.zeros(6), np.zeros(6), f, mdl) - generalized_force(np.zeros(6), np.zeros(6),
                                                                                    np.zeros_like(f), mdl)


def test_signs_heavy_follow_the_geometry():
    vp = load_vehicle("bluerov2_heavy")
    X, Y, Z, K, M, N = range(6)
    # verticals (+ pushes down): front ones pitch the nose down, starboard ones roll starboard down
    for name, roll, pitch in (("m5", +1, -1), ("m6", -1, -1), ("m7", +1, +1), ("m8", -1, +1)):
        tau = _push(vp, name)
        assert tau[Z] > 0, name
        assert np.sign(tau[K]) == roll and np.sign(tau[M]) == pitch, (name, tau)
    # horizontals: ArduSub yaw factors +1, −1, −1, +1 (yaw + clockwise from above) and forward −1, −1, +1, +1
    for name, yaw, fwd in (("m1", +1, -1), ("m2", -1, -1), ("m3", -1, +1), ("m4", +1, +1)):
        tau = _push(vp, name)
        assert np.sign(tau[N]) == yaw and np.sign(tau[X]) == fwd, (name, tau)
        assert tau[Z] == 0


def test_signs_bluerov2_and_mares():
    vp = load_vehicle("bluerov2")
    t5, t6 = _push(vp, "m5"), _push(vp, "m6")
    assert t5[2] > 0 and t6[2] > 0 and t5[3] > 0 > t6[3]  # m5 starboard, m6 port
    assert abs(t5[4]) < 1e-12  # centreline verticals: no pitch authority
    vm = load_vehicle("mares")
    bow, stern = _push(vm, "bow"), _push(vm, "stern")
    assert bow[2] > 0 and bow[4] < 0 < stern[4]  # a bow push down pitches the nose down


def test_heave_and_pitch_response_from_the_integrated_model():
    """A positive force on the Heavy's front verticals drives it down and nose down (the sign
    seen in the state after integrating, not only in τ)."""
    vp = load_vehicle("bluerov2_heavy")
    mdl = SixDofModel.from_params(vp)
    P = K6.pack(mdl)
    n = len(vp.thrusters)
    s = np.zeros(12 + n)
    f = trim_thrust(vp).copy()
    f[vp.thruster_names.index("m5")] += 5.0
    f[vp.thruster_names.index("m6")] += 5.0
    out = np.empty_like(s)
    tau_lag = np.zeros(n)
    for _ in range(100):
        K6.plant_rk4(s, 0.0, f, np.ones(n), np.zeros(n), tau_lag, K6.NO_WAVES, 0.0, 0.01, P, out)
        s = out.copy()
    assert s[2] > 0.01 and s[4] < -0.01  # z down, θ nose down
    assert abs(s[3]) < 1e-9  # symmetric pair: no roll


def test_mares_vertical_plane_view_is_the_six_dof_model():
    vp = load_vehicle("mares")
    vm = VerticalModel.from_params(vp)
    six = vm.six
    np.testing.assert_array_equal(vm.M, six.M[np.ix_([0, 2, 4], [0, 2, 4])])
    assert vm.P[2, 2] == -vp.thruster("stern").position_m[0]
    x = np.array([0.4, 0.05, 0.1, -0.02])
    red = ReducedModel.from_model(six, ("heave", "pitch"))
    inp = np.zeros(12)
    inp[6] = 0.9
    f = vm.thruster_vector([0.0, 0.0, 2.0, -1.0])
    np.testing.assert_allclose(f_reduced(x, [2.0, -1.0], 0.9, vm), reduced_derivative(x, f, red, inp), rtol=1e-13)


@pytest.mark.parametrize("name", VEHICLES)
def test_shipped_vehicles_pass_their_checks(name):
    vp = load_vehicle(name)
    assert check_vehicle(vp) == []
    assert len(vp.thrusters) == {"mares": 4, "bluerov2": 6, "bluerov2_heavy": 8}[name]


def test_an_unactuated_dof_is_allowed_and_listed():
    from mares_logs.vehicle.checks import unactuated_dofs

    vp = load_vehicle("bluerov2")  # models pitch, which no thruster of a FRAME 1 vehicle moves
    assert "pitch" in vp.dofs and unactuated_dofs(vp) == ("pitch",)
    assert unactuated_dofs(load_vehicle("bluerov2_heavy")) == ()


def test_checks_catch_unreachable_trim(tmp_path):
    from mares_logs import config

    text = config.packaged_data("vehicle_bluerov2_heavy.toml").read_text()
    bad = tmp_path / "v.toml"
    bad.write_text(text.replace("buoyancy_margin_n = -1.0", "buoyancy_margin_n = 500.0"))
    with pytest.raises(ConfigError, match="trim not reachable in heave"):
        load_vehicle(bad)


def test_bad_derivative_name_and_old_format_are_named(tmp_path):
    from mares_logs import config

    text = config.packaged_data("vehicle_mares.toml").read_text()
    bad = tmp_path / "v.toml"
    bad.write_text(text.replace("Z_w_kg_s = -3.8", "Z_wx = -3.8"))
    with pytest.raises(ConfigError, match="Z_wx"):
        load_vehicle(bad)
    old = tmp_path / "old.toml"
    old.write_text(text + "\n[thrusters]\nx_stern_m = -0.5\n")
    with pytest.raises(ConfigError, match=r"\[\[thruster\]\]"):
        load_vehicle(old)


def test_thrust_curve_voltage_interpolation():
    vp = load_vehicle("bluerov2_heavy")
    c = vp.thruster_curve("m5")
    # published T200 points (docs/bluerov2.md §3): 3.71 kgf at 12 V, 5.25 kgf at 16 V, -4.07 kgf reverse
    assert c.force(1900, 12.0) == pytest.approx(3.71 * 9.80665)
    assert c.force(1900, 16.0) == pytest.approx(5.25 * 9.80665)
    lo, hi = c.force(1700, 12.0), c.force(1700, 16.0)
    assert lo < c.force(1700, 14.4) < hi
    assert c.force(1500, 14.0) == 0.0
    assert c.force(1100, 16.0) == pytest.approx(-4.07 * 9.80665)
    for v in (12.0, 14.8, 16.0):
        f = np.array([-20.0, -3.0, 2.0, 30.0])
        np.testing.assert_allclose(c.force(c.pwm(f, v), v), f, atol=1e-9)
