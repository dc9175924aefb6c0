"""Compiled simulation of the vertical-plane model over many short windows (numba).

The model is the one 6-DOF model of the vehicle file (:mod:`mares_logs.vehicle.model`),
reduced to heave + pitch (state x = [z, θ, w, q]; the paper's eq. 3 and 13), evaluated by
the compiled kernel :func:`mares_logs.vehicle._kernels6.reduced_derivative`, the same one the
simulator and the EKF read, so the equations are not written here. Inputs of the reduced
model: the surge speed u (held, ν_in) and its rate u̇ (ν̇_in, entering through
− M_S,in ν̇_in: the m z_G entry of M puts − m z_G u̇ in the pitch row, 0.02 N·m for
0.03 m/s² on MARES, enough to bias pitch-damping estimates); no γ, no bias terms.

The stern and bow thruster forces are behind a first-order lag, as the simulator's plant has
them, two extra states: ḟ_i = (f_cmd,i − f_i) / τ (τ = 0: f_i = f_cmd,i). They are placed at
the stern/bow positions of the vehicle's thruster list; the other thrusters get 0 N (the fit
has only the vertical pair's commands).

The packed model comes from a (possibly corrected) :class:`~mares_logs.vehicle.VehicleParams`
through :func:`window_model`, so every correction of the diagnosis (a change of the vehicle
file, :mod:`.corrections`) enters exactly as the EKF and the simulator read it. Inputs f_cmd
and u are held over each step (zero-order hold, as they are logged); one classical RK4 step
per grid step. Outputs per grid point: the depth reading z − x_s sin θ, θ and q.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..vehicle import VehicleParams
from ..vehicle import _kernels6 as K6
from ..vehicle.model import ReducedModel, SixDofModel

#: the modelled DOFs of the window fit (x = [z, θ, w, q])
DOFS = ("heave", "pitch")


@dataclass(frozen=True)
class WindowModel:
    """What :func:`simulate_windows` needs of a vehicle file: the packed 6-DOF model ``P`` and
    its heave/pitch reduction ``R`` (:mod:`mares_logs.vehicle._kernels6`), where the stern and
    bow forces go in the thruster vector, and the depth sensor's lever arm x_s."""

    P: tuple
    R: tuple
    i_stern: int
    i_bow: int
    n_thrusters: int
    x_s: float


def window_model(vp: VehicleParams) -> WindowModel:
    """The :class:`WindowModel` of ``vp`` (raises if it has no stern/bow vertical pair)."""
    vp.vertical_pair  # noqa: B018 -- a clear error when there is no stern/bow pair
    six = SixDofModel.from_params(vp)
    red = ReducedModel.from_model(six, DOFS)
    names = vp.thruster_names
    return WindowModel(K6.pack(six), K6.pack_reduced(red), names.index("stern"), names.index("bow"),
                       len(names), float(vp.sensors.depth_x_m))


@njit(cache=True)
def _simulate(P, R, i_s, i_b, n_thr, xs, x0, lag0, k0, nsteps, offset, fcs, fcb, u, udot, dt, tau, out):
    # RK4 on s = [x ; f_stern, f_bow], x = [z, θ, w, q]: ẋ from the 6-DOF kernel with the lagged
    # forces at the stern/bow slots of f_eff, ḟ = (f_cmd − f)/τ (held f = f_cmd when τ = 0)
    ok = True
    x = np.empty(4)
    xt = np.empty(4)
    k1 = np.empty(4)
    k2 = np.empty(4)
    k3 = np.empty(4)
    k4 = np.empty(4)
    f_eff = np.zeros(n_thr)  # thrusters other than stern/bow: 0 N
    bias = np.zeros(2)  # no bias terms
    inp = np.zeros(12)  # [η, ν]: only u (ν[0]) is an input; z, θ, w, q come from the state
    inp_dot = np.zeros(6)  # ν̇: only u̇
    work = np.empty(K6.REDUCED_WORK)
    lag = tau > 0.0
    h = 0.5 * dt
    for wi in range(x0.shape[0]):
        for i in range(4):
            x[i] = x0[wi, i]
        fs = lag0[wi, 0]
        fb = lag0[wi, 1]
        o = offset[wi]
        out[o, 0] = x[0] - xs * math.sin(x[1])
        out[o, 1] = x[1]
        out[o, 2] = x[3]
        for j in range(nsteps[wi]):
            k = k0[wi] + j
            cs, cb = fcs[k], fcb[k]
            inp[6] = u[k]
            inp_dot[0] = udot[k]
            if not lag:
                fs = cs
                fb = cb
            # stage 1
            f_eff[i_s] = fs
            f_eff[i_b] = fb
            K6.reduced_derivative_ws(x, f_eff, bias, inp, inp_dot, P, R, work, k1)
            ds1 = (cs - fs) / tau if lag else 0.0
            db1 = (cb - fb) / tau if lag else 0.0
            # stage 2
            for i in range(4):
                xt[i] = x[i] + h * k1[i]
            f_eff[i_s] = fs + h * ds1
            f_eff[i_b] = fb + h * db1
            K6.reduced_derivative_ws(xt, f_eff, bias, inp, inp_dot, P, R, work, k2)
            ds2 = (cs - f_eff[i_s]) / tau if lag else 0.0
            db2 = (cb - f_eff[i_b]) / tau if lag else 0.0
            # stage 3
            for i in range(4):
                xt[i] = x[i] + h * k2[i]
            f_eff[i_s] = fs + h * ds2
            f_eff[i_b] = fb + h * db2
            K6.reduced_derivative_ws(xt, f_eff, bias, inp, inp_dot, P, R, work, k3)
            ds3 = (cs - f_eff[i_s]) / tau if lag else 0.0
            db3 = (cb - f_eff[i_b]) / tau if lag else 0.0
            # stage 4
            for i in range(4):
                xt[i] = x[i] + dt * k3[i]
            f_eff[i_s] = fs + dt * ds3
            f_eff[i_b] = fb + dt * db3
            K6.reduced_derivative_ws(xt, f_eff, bias, inp, inp_dot, P, R, work, k4)
            ds4 = (cs - f_eff[i_s]) / tau if lag else 0.0
            db4 = (cb - f_eff[i_b]) / tau if lag else 0.0
            for i in range(4):
                x[i] = x[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            fs = fs + dt / 6.0 * (ds1 + 2.0 * ds2 + 2.0 * ds3 + ds4)
            fb = fb + dt / 6.0 * (db1 + 2.0 * db2 + 2.0 * db3 + db4)
            if not (math.isfinite(x[0]) and math.isfinite(x[1]) and abs(x[2]) < 1e3 and abs(x[3]) < 1e3):
                ok = False
                x[0] = 0.0
                x[1] = 0.0
                x[2] = 0.0
                x[3] = 0.0
            out[o + j + 1, 0] = x[0] - xs * math.sin(x[1])
            out[o + j + 1, 1] = x[1]
            out[o + j + 1, 2] = x[3]
    return ok


def simulate_windows(model: WindowModel, x0, lag0, k0, nsteps, offset, fcs, fcb, u, udot, dt, tau, out) -> bool:
    """Integrate every window w from x0[w] = [z, θ, w, q] and thruster forces lag0[w] =
    [f_stern, f_bow] at grid index k0[w] over nsteps[w] steps; write [reading, θ, q] at each
    grid point to out[offset[w] + j] (j = 0 … nsteps[w]). Returns False if a state became
    non-finite (that window continues from 0)."""
    return _simulate(model.P, model.R, model.i_stern, model.i_bow, model.n_thrusters, model.x_s, x0, lag0, k0,
                     nsteps, offset, fcs, fcb, u, udot, float(dt), float(tau), out)


@njit(cache=True)
def lag_response(fcmd, dt, tau, f0):
    """Thruster force after the first-order lag on the grid, exact for inputs held over
    each step: f[k+1] = f_cmd[k] + (f[k] − f_cmd[k]) e^{−dt/τ}."""
    n = fcmd.shape[0]
    f = np.empty(n)
    f[0] = f0
    a = math.exp(-dt / tau) if tau > 0.0 else 0.0
    for k in range(n - 1):
        f[k + 1] = fcmd[k] + (f[k] - fcmd[k]) * a
    return f
