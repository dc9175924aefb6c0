"""Compiled simulation of the vertical-plane model over many short windows (numba).

The model is the reduced one of the EKF (docs/method.md; paper eq. 3 and 13), without γ, with
the thruster lag as two extra states (as the simulator's plant has them):

    ż = −u sin θ + w cos θ,   θ̇ = q                                    (eq. 13)
    [ẇ, q̇] = M_wq⁻¹ [r_w, r_q]                                        (heave/pitch rows of eq. 3)
    ḟ_i = (f_cmd,i − f_i) / τ   (τ = 0: f_i = f_cmd,i)

The surge speed u is an input; its rate u̇ enters the pitch row through the m z_G entry of
M (M ν̇ has m z_G u̇ in the pitch row), so r_q carries − m z_G u̇: a surge acceleration of
0.03 m/s² is 0.02 N·m on the default vehicle, enough to bias pitch-damping estimates.

r_w, r_q as in ``mares_logs.estimation._kernels.deriv`` (same constant layout ``C_LAYOUT``,
packed by :func:`mares_logs.estimation.ekf.pack_model`, so the vehicle file's gains, damping
and lever arm enter exactly as the EKF reads them). Inputs f_cmd and u are held over each
step (zero-order hold, as they are logged); one classical RK4 step per grid step.
Outputs per grid point: the depth reading z − x_s sin θ, θ and q.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def _deriv(x, fcs, fcb, u, udot, tau, c, out):
    th, w, q = x[1], x[2], x[3]
    fs, fb = x[4], x[5]
    st, ct = math.sin(th), math.cos(th)
    m, zg, xg = c[0], c[1], c[2]
    aw, aq = abs(w), abs(q)
    rw = (
        m * u * q
        + m * zg * q * q
        + c[6] * w
        + c[7] * w * aw
        + c[8] * q * aq
        + c[9] * u * w
        + c[10] * u * q
        + c[3] * ct
        + c[20] * fs
        + c[21] * fb
    )
    rq = (
        -m * (zg * w + xg * u) * q
        + c[11] * q
        + c[12] * q * aq
        + c[13] * w * aw
        + c[14] * u * w
        + c[15] * u * q
        - (c[4] * st + c[5] * ct)
        + c[22] * fs
        + c[23] * fb
        - m * zg * udot
    )
    out[0] = -u * st + w * ct
    out[1] = q
    out[2] = c[16] * rw + c[17] * rq
    out[3] = c[18] * rw + c[19] * rq
    if tau > 0.0:
        out[4] = (fcs - fs) / tau
        out[5] = (fcb - fb) / tau
    else:
        out[4] = 0.0
        out[5] = 0.0


@njit(cache=True)
def simulate_windows(c, x0, lag0, k0, nsteps, offset, fcs, fcb, u, udot, dt, tau, out):
    """Integrate every window w from x0[w] = [z, θ, w, q] and thruster forces lag0[w] at grid
    index k0[w] over nsteps[w] steps; write [reading, θ, q] at each grid point to
    out[offset[w] + j] (j = 0 … nsteps[w]). Returns False if a state became non-finite."""
    ok = True
    x = np.empty(6)
    xt = np.empty(6)
    k1 = np.empty(6)
    k2 = np.empty(6)
    k3 = np.empty(6)
    k4 = np.empty(6)
    xs = c[24]
    for wi in range(x0.shape[0]):
        for i in range(4):
            x[i] = x0[wi, i]
        x[4] = lag0[wi, 0]
        x[5] = lag0[wi, 1]
        o = offset[wi]
        out[o, 0] = x[0] - xs * math.sin(x[1])
        out[o, 1] = x[1]
        out[o, 2] = x[3]
        for j in range(nsteps[wi]):
            k = k0[wi] + j
            a, b, uu, ud = fcs[k], fcb[k], u[k], udot[k]
            if tau <= 0.0:
                x[4] = a
                x[5] = b
            _deriv(x, a, b, uu, ud, tau, c, k1)
            for i in range(6):
                xt[i] = x[i] + 0.5 * dt * k1[i]
            _deriv(xt, a, b, uu, ud, tau, c, k2)
            for i in range(6):
                xt[i] = x[i] + 0.5 * dt * k2[i]
            _deriv(xt, a, b, uu, ud, tau, c, k3)
            for i in range(6):
                xt[i] = x[i] + dt * k3[i]
            _deriv(xt, a, b, uu, ud, tau, c, k4)
            for i in range(6):
                x[i] = x[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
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
