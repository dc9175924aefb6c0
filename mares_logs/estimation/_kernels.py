"""Compiled per-step arithmetic of the augmented EKF (numba, ``cache=True``).

Explicit small-matrix loops instead of numpy calls: one EKF step on an 8-state filter is
a few hundred flops, so numpy's per-call overhead (~1 µs per call, dozens of calls per
step) would dominate. The vehicle dynamics are the one 6-DOF model's compiled kernels
(:mod:`mares_logs.vehicle._kernels6`), reduced to heave + pitch with the surge speed an input;
the model arrives packed in the tuple ``c`` built by :func:`mares_logs.estimation.ekf.pack_model`
from a :class:`~mares_logs.vehicle.VerticalModel` (so a modified model, e.g. a flipped sign
in B, is used exactly as given): (P, R, [i_stern, i_bow, N_thrusters], [x_s], M_SS⁻¹ B_S).

State s = [z, θ, w, q, γ_s, γ_b(, b_Z, b_M)]; measurement slots (always 4, NaN = absent):
0 depth reading [m] = z − x_s sin θ, 1 θ [rad], 2 q [rad/s], 3 w [m/s] (DVL heave).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..vehicle import _kernels6 as K6

N_MEAS = 4


@njit(cache=True)
def _forces(x, fs, fb, c, f_eff, bias):
    """Effective thruster forces (1 − γ_i) f_i in the vehicle's thruster order and the bias vector."""
    n = x.shape[0]
    idx = c[2]
    for i in range(f_eff.shape[0]):
        f_eff[i] = 0.0
    f_eff[idx[0]] = (1.0 - x[4]) * fs
    f_eff[idx[1]] = (1.0 - x[5]) * fb
    bias[0] = x[6] if n > 6 else 0.0
    bias[1] = x[7] if n > 6 else 0.0


WORK = K6.REDUCED_WORK + 64


@njit(cache=True)
def deriv(x, fs, fb, u, c, out, work=None):
    """ṡ for the augmented state (eq. 5): the vehicle's 6-DOF model reduced to heave + pitch
    (kinematics eq. 13, heave/pitch rows of eq. 3; mares_logs.vehicle._kernels6) with effective
    forces (1 − γ_i) f_i and additive biases; γ̇ = ḃ = 0 (random walks). ``work``: scratch
    (≥ WORK + N_thrusters floats) so an integrator allocates once, not four times per step."""
    n = x.shape[0]
    N = c[2][2]
    if work is None:
        work = np.empty(WORK + N)
    rw = K6.REDUCED_WORK
    bias, inp, zero, f_eff = work[rw:rw + 2], work[rw + 2:rw + 14], work[rw + 14:rw + 20], work[rw + 20:rw + 20 + N]
    for i in range(12):
        inp[i] = 0.0
    for i in range(6):
        zero[i] = 0.0
    _forces(x, fs, fb, c, f_eff, bias)
    inp[6] = u
    for i in range(n):
        out[i] = 0.0
    K6.reduced_derivative_ws(x[:4], f_eff, bias, inp, zero, c[0], c[1], work, out)


@njit(cache=True)
def jacobian(x, fs, fb, u, c, A):
    """A = ∂ṡ/∂s (n×n): the compiled reduced-model Jacobian for [z, θ, w, q] (|·| differentiated
    as sign), −M_SS⁻¹ B_S,i f_i for γ_i, M_SS⁻¹ for the biases."""
    n = x.shape[0]
    for i in range(n):
        for j in range(n):
            A[i, j] = 0.0
    inp = np.zeros(12)
    inp[6] = u
    Ar = np.empty((4, 4))
    K6.reduced_jacobian(x[:4], inp, c[0], c[1], Ar)
    for i in range(4):
        for j in range(4):
            A[i, j] = Ar[i, j]
    G = c[4]  # M_SS⁻¹ B_S (2 × N_thrusters)
    Mi = c[1][2]
    idx = c[2]
    for i in range(2):
        A[2 + i, 4] = -G[i, idx[0]] * fs
        A[2 + i, 5] = -G[i, idx[1]] * fb
        if n > 6:
            A[2 + i, 6] = Mi[i, 0]
            A[2 + i, 7] = Mi[i, 1]


@njit(cache=True)
def lagged(cmd, f0, tau, t):
    """First-order thruster lag f(t) = cmd + (f0 − cmd) e^(−t/τ) under a held command."""
    if tau <= 0.0:
        return cmd
    return cmd + (f0 - cmd) * math.exp(-t / tau)


@njit(cache=True)
def propagate(x, cs, cb, fs0, fb0, tau, u, dt, c, out):
    """RK4 of :func:`deriv` over dt with held commands (cs, cb) through the lag (f*0 the
    lag states at the start). The thruster forces are evaluated at each stage's time."""
    n = x.shape[0]
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    tmp = np.empty(n)
    fs_a, fb_a = lagged(cs, fs0, tau, 0.0), lagged(cb, fb0, tau, 0.0)
    fs_m, fb_m = lagged(cs, fs0, tau, 0.5 * dt), lagged(cb, fb0, tau, 0.5 * dt)
    fs_e, fb_e = lagged(cs, fs0, tau, dt), lagged(cb, fb0, tau, dt)
    work = np.empty(WORK + c[2][2])
    deriv(x, fs_a, fb_a, u, c, k1, work)
    for i in range(n):
        tmp[i] = x[i] + 0.5 * dt * k1[i]
    deriv(tmp, fs_m, fb_m, u, c, k2, work)
    for i in range(n):
        tmp[i] = x[i] + 0.5 * dt * k2[i]
    deriv(tmp, fs_m, fb_m, u, c, k3, work)
    for i in range(n):
        tmp[i] = x[i] + dt * k3[i]
    deriv(tmp, fs_e, fb_e, u, c, k4, work)
    for i in range(n):
        out[i] = x[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@njit(cache=True)
def transition(x, cs, cb, fs0, fb0, tau, u, dt, c, F):
    """F_k = ∂s_{k+1}/∂s_k ≈ I + A dt + A² dt²/2, A at the prior with the mid-step forces."""
    n = x.shape[0]
    A = np.empty((n, n))
    jacobian(x, lagged(cs, fs0, tau, 0.5 * dt), lagged(cb, fb0, tau, 0.5 * dt), u, c, A)
    for i in range(n):
        for j in range(n):
            acc = 0.0
            for k in range(n):
                acc += A[i, k] * A[k, j]
            F[i, j] = A[i, j] * dt + 0.5 * dt * dt * acc
        F[i, i] += 1.0


@njit(cache=True)
def predict_step(x, P, cs, cb, lag, tau, u, dt, c, qc):
    """One EKF prediction (eqs. 6–8) in place: x ← RK4, P ← F P Fᵀ + diag(qc)·dt, lag
    states advanced; P symmetrized."""
    n = x.shape[0]
    F = np.empty((n, n))
    transition(x, cs, cb, lag[0], lag[1], tau, u, dt, c, F)
    xn = np.empty(n)
    propagate(x, cs, cb, lag[0], lag[1], tau, u, dt, c, xn)
    for i in range(n):
        x[i] = xn[i]
    FP = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            acc = 0.0
            for k in range(n):
                acc += F[i, k] * P[k, j]
            FP[i, j] = acc
    for i in range(n):
        for j in range(i, n):
            acc = 0.0
            for k in range(n):
                acc += FP[i, k] * F[j, k]
            if i == j:
                acc += qc[i] * dt
            P[i, j] = acc
            P[j, i] = acc
    lag[0] = lagged(cs, lag[0], tau, dt)
    lag[1] = lagged(cb, lag[1], tau, dt)


@njit(cache=True)
def predict_span(x, P, cs, cb, lag, tau, u, span, max_step, c, qc):
    """Predict over ``span`` seconds in equal sub-steps no longer than ``max_step``."""
    if span <= 0.0:
        return
    k = int(math.ceil(span / max_step - 1e-9))
    if k < 1:
        k = 1
    dt = span / k
    for _ in range(k):
        predict_step(x, P, cs, cb, lag, tau, u, dt, c, qc)


@njit(cache=True)
def meas_row(x, i, c, H):
    """Predicted measurement h_i(s) and its Jacobian row H_i for slot i."""
    n = x.shape[0]
    for j in range(n):
        H[j] = 0.0
    if i == 0:  # depth sensor at x_s forward of the CB: reading = z − x_s sin θ
        H[0] = 1.0
        H[1] = -c[3][0] * math.cos(x[1])
        return x[0] - c[3][0] * math.sin(x[1])
    if i == 1:
        H[1] = 1.0
        return x[1]
    if i == 2:
        H[3] = 1.0
        return x[3]
    H[2] = 1.0
    return x[2]


@njit(cache=True)
def update_step(x, P, y, R, c, innov, svar):
    """EKF update (eqs. 9–11) with the measurements present in y (NaN = absent).

    Linearized once at the prior, then processed one scalar at a time: with diagonal R
    this equals the joint update exactly (same K, same P), and the NIS of the joint
    innovation is the sum of the sequential terms. ``innov``/``svar`` receive the joint
    innovation y − h(s⁻) and the diagonal of S = H P⁻ Hᵀ + R (NaN where absent).
    Returns (NIS, dof)."""
    n = x.shape[0]
    nm = y.shape[0]
    H = np.empty((nm, n))
    nu = np.empty(nm)
    x0 = x.copy()
    dof = 0
    for i in range(nm):
        innov[i] = np.nan
        svar[i] = np.nan
        if math.isnan(y[i]):
            continue
        nu[i] = y[i] - meas_row(x, i, c, H[i])
        s = R[i]
        for a in range(n):
            acc = 0.0
            for b in range(n):
                acc += H[i, a] * P[a, b] * H[i, b]
            s += acc
        innov[i] = nu[i]
        svar[i] = s
        dof += 1
    nis = 0.0
    ph = np.empty(n)
    for i in range(nm):
        if math.isnan(y[i]):
            continue
        e = nu[i]
        for a in range(n):
            e -= H[i, a] * (x[a] - x0[a])
        s = R[i]
        for a in range(n):
            acc = 0.0
            for b in range(n):
                acc += P[a, b] * H[i, b]
            ph[a] = acc
            s += H[i, a] * acc
        nis += e * e / s
        for a in range(n):
            x[a] += ph[a] / s * e
        for a in range(n):
            for b in range(a, n):
                v = P[a, b] - ph[a] * ph[b] / s
                P[a, b] = v
                P[b, a] = v
    return nis, dof


@njit(cache=True)
def run_kernel(t, cmd_s, cmd_b, u, Y, R, qc, x0, P0, tau, max_step, c, lag0,
               X, PD, PG, INN, SV, NIS, DOF):
    """Offline replay over rows 0..N-1: predict from t[k-1] to t[k] with the inputs held
    from row k-1 (zero-order hold), then update with row k's measurements. Row 0 is the
    initial condition (no update: its measurements made x0)."""
    N = t.shape[0]
    n = x0.shape[0]
    x = x0.copy()
    P = P0.copy()
    lag = lag0.copy()
    inn = np.empty(Y.shape[1])
    sv = np.empty(Y.shape[1])
    for k in range(N):
        if k > 0:
            predict_span(x, P, cmd_s[k - 1], cmd_b[k - 1], lag, tau, u[k - 1], t[k] - t[k - 1],
                         max_step, c, qc)
            nis, dof = update_step(x, P, Y[k], R, c, inn, sv)
        else:
            nis, dof = 0.0, 0
            for i in range(Y.shape[1]):
                inn[i] = np.nan
                sv[i] = np.nan
        for i in range(n):
            X[k, i] = x[i]
            PD[k, i] = P[i, i]
        PG[k, 0, 0] = P[4, 4]
        PG[k, 0, 1] = P[4, 5]
        PG[k, 1, 0] = P[5, 4]
        PG[k, 1, 1] = P[5, 5]
        for i in range(Y.shape[1]):
            INN[k, i] = inn[i]
            SV[k, i] = sv[i]
        NIS[k] = nis
        DOF[k] = dof
