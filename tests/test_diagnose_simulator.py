"""The diagnosis fit's window simulator integrates the one 6-DOF model: one step of
``simulate_windows`` equals a classical RK4 step of the reference reduced derivative
(mares_logs.vehicle.model.reduced_derivative) with the thruster lag and the depth reading
z − x_s sin θ, for random states, on the file's and on a corrected vehicle, and with the
stern/bow forces placed by name in the vehicle's thruster order."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from mares_logs.analysis import _sim_kernels as S
from mares_logs.analysis.corrections import corrected_vehicle
from mares_logs.vehicle import load_vehicle
from mares_logs.vehicle.model import ReducedModel, SixDofModel, reduced_derivative

CORRECTIONS = {
    "buoyancy_n": 3.0, "pitch_trim_nm": -0.2, "depth_x_m": 0.45, "heave_damping_scale": 1.2,
    "pitch_damping_scale": 0.8, "gain_stern": 0.9, "gain_bow": 0.95, "heave_lift_scale": 1.3,
    "pitch_lift_scale": 0.7, "added_mass_scale": 1.1,
}


def _reference_step(vp, s, fcs, fcb, u, udot, dt, tau):
    """RK4 step of s = [z, θ, w, q, f_stern, f_bow] with the reference model (numpy)."""
    red = ReducedModel.from_model(SixDofModel.from_params(vp), ("heave", "pitch"))
    names = vp.thruster_names
    inp = np.zeros(12)
    inp[6] = u
    inp_dot = np.zeros(6)
    inp_dot[0] = udot

    def deriv(s):
        f = np.zeros(len(names))
        f[names.index("stern")], f[names.index("bow")] = s[4], s[5]
        lag = [(fcs - s[4]) / tau, (fcb - s[5]) / tau] if tau > 0 else [0.0, 0.0]
        return np.concatenate([reduced_derivative(s[:4], f, red, inp, inp_dot), lag])

    s = np.array(s, dtype=float)
    if tau <= 0:
        s[4:] = fcs, fcb
    k1 = deriv(s)
    k2 = deriv(s + 0.5 * dt * k1)
    k3 = deriv(s + 0.5 * dt * k2)
    k4 = deriv(s + dt * k3)
    s1 = s + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    x_s = vp.sensors.depth_x_m
    return np.array([s1[0] - x_s * np.sin(s1[1]), s1[1], s1[3]])


def _vehicles():
    vp = load_vehicle()
    return {
        "file": vp,
        "corrected": corrected_vehicle(vp, CORRECTIONS),
        # same vehicle, thruster list reversed: the forces must follow the names
        "reordered": replace(vp, thrusters=tuple(reversed(vp.thrusters))),
    }


@pytest.mark.parametrize("which", ["file", "corrected", "reordered"])
@pytest.mark.parametrize("tau", [0.15, 0.0])
def test_one_step_equals_rk4_of_the_reference_reduced_model(which, tau):
    vp = _vehicles()[which]
    model = S.window_model(vp)
    rng = np.random.default_rng(11)
    n = 40
    x0 = np.column_stack([rng.uniform(0.5, 20, n), rng.uniform(-0.6, 0.6, n), rng.normal(0, 0.4, n),
                          rng.normal(0, 0.3, n)])
    lag0 = rng.normal(0, 10, (n, 2))
    # window w starts at grid index 2w and takes one step, so each has its own inputs
    K = 2 * n + 1
    fcs, fcb = rng.normal(0, 12, K), rng.normal(0, 12, K)
    u, udot = rng.uniform(-0.3, 1.5, K), rng.normal(0, 0.1, K)
    k0 = 2 * np.arange(n, dtype=np.int64)
    nsteps = np.ones(n, dtype=np.int64)
    offset = 2 * np.arange(n, dtype=np.int64)
    out = np.full((2 * n, 3), np.nan)
    dt = 0.05
    assert S.simulate_windows(model, x0, lag0, k0, nsteps, offset, fcs, fcb, u, udot, dt, tau, out)
    x_s = vp.sensors.depth_x_m
    for w in range(n):
        z, th, _, q = x0[w]
        np.testing.assert_allclose(out[offset[w]], [z - x_s * np.sin(th), th, q], rtol=0, atol=1e-14)
        k = k0[w]
        ref = _reference_step(vp, np.r_[x0[w], lag0[w]], fcs[k], fcb[k], u[k], udot[k], dt, tau)
        np.testing.assert_allclose(out[offset[w] + 1], ref, rtol=1e-12, atol=1e-12)


def test_reordered_thrusters_give_the_same_simulation():
    v = _vehicles()
    rng = np.random.default_rng(5)
    n, steps = 3, 30
    x0 = np.column_stack([rng.uniform(1, 5, n), rng.uniform(-0.3, 0.3, n), rng.normal(0, 0.2, n),
                          rng.normal(0, 0.1, n)])
    lag0 = rng.normal(0, 8, (n, 2))
    K = n * steps + 1
    args = (x0, lag0, steps * np.arange(n, dtype=np.int64), np.full(n, steps, dtype=np.int64),
            (steps + 1) * np.arange(n, dtype=np.int64), rng.normal(0, 8, K), rng.normal(0, 8, K),
            rng.uniform(0, 1, K), rng.normal(0, 0.05, K), 0.05, 0.15)
    outs = []
    for which in ("file", "reordered"):
        out = np.empty((n * (steps + 1), 3))
        assert S.simulate_windows(S.window_model(v[which]), *args, out)
        outs.append(out)
    assert S.window_model(v["reordered"]).i_stern != S.window_model(v["file"]).i_stern
    np.testing.assert_allclose(outs[1], outs[0], rtol=1e-12, atol=1e-12)
