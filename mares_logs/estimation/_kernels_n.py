"""Compiled steps of the EKF for any thruster layout (numba, ``cache=True``); the equations
are in :mod:`mares_logs.estimation.ekf_n`, the dynamics are the one 6-DOF model's reduced
kernels (:mod:`mares_logs.vehicle._kernels6`).

State s = [x_r (pose coordinates and velocities of the modelled DOFs), γ_1..γ_M (monitored
thrusters), b_1..b_k (bias per modelled DOF, optional)]. The model tuple ``c``:
    0 P (6-DOF pack), 1 R (reduced pack), 2 gidx (M,) int64 thruster index of each γ,
    3 G = M_SS⁻¹ B_S (k, N), 4 dims int64 [n_r, M, n_b, N],
    5 sensor (3,) depth-sensor position [m], 6 mkind (S,) int64, 7 midx (S,) int64,
    8 angle_idx int64 [state index of φ, θ (−1 = input)]
Measurement kinds: 0 depth at the sensor (z + e_zᵀ R(Θ) r_s), 1 a state component,
2 a state angle (innovation wrapped to [−π, π]).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..vehicle import _kernels6 as K6

WORK = K6.REDUCED_WORK + 64


@njit(cache=True)
def deriv(s, flag, inp, c, work, out):
    """ṡ: reduced 6-DOF dynamics with effective forces (1 − γ_j) f_j and additive biases;
    γ̇ = ḃ = 0 (random walks)."""
    dims = c[4]
    nr, M, nb, N = dims[0], dims[1], dims[2], dims[3]
    n = s.shape[0]
    rw = K6.REDUCED_WORK
    f_eff = work[rw:rw + N]
    k = c[1][0].shape[0]
    bias = work[rw + N:rw + N + k]
    gidx = c[2]
    for i in range(N):
        f_eff[i] = flag[i]
    for j in range(M):
        f_eff[gidx[j]] = (1.0 - s[nr + j]) * flag[gidx[j]]
    for i in range(k):
        bias[i] = s[nr + M + i] if nb > 0 else 0.0
    for i in range(n):
        out[i] = 0.0
    zero = work[rw + N + k:rw + N + k + 6]
    for i in range(6):
        zero[i] = 0.0
    K6.reduced_derivative_ws(s[:nr], f_eff, bias, inp, zero, c[0], c[1], work, out)


@njit(cache=True)
def jacobian(s, flag, inp, c, A):
    """A = ∂ṡ/∂s: the reduced-model Jacobian, −G_{:,i} f_i for γ of thruster i, M_SS⁻¹ for b."""
    dims = c[4]
    nr, M, nb = dims[0], dims[1], dims[2]
    n = s.shape[0]
    for i in range(n):
        for j in range(n):
            A[i, j] = 0.0
    Ar = np.empty((nr, nr))
    K6.reduced_jacobian(s[:nr], inp, c[0], c[1], Ar)
    for i in range(nr):
        for j in range(nr):
            A[i, j] = Ar[i, j]
    npz = c[1][1].shape[0]
    k = c[1][0].shape[0]
    G = c[3]
    Mi = c[1][2]
    gidx = c[2]
    for i in range(k):
        for j in range(M):
            A[npz + i, nr + j] = -G[i, gidx[j]] * flag[gidx[j]]
        if nb > 0:
            for j in range(k):
                A[npz + i, nr + M + j] = Mi[i, j]


@njit(cache=True)
def _lagged(cmd, f0, tau, t, out):
    for i in range(cmd.shape[0]):
        out[i] = cmd[i] if tau[i] <= 0.0 else cmd[i] + (f0[i] - cmd[i]) * math.exp(-t / tau[i])


@njit(cache=True)
def lagged(cmd, f0, tau, t, out):
    """Thruster forces after t seconds of first-order lag under held commands (out)."""
    _lagged(cmd, f0, tau, t, out)


@njit(cache=True)
def transition(x, cmd, lag, tau, inp, dt, c, F):
    """F_k = ∂s_{k+1}/∂s_k ≈ I + A dt + A² dt²/2, A at the prior with the mid-step forces."""
    n = x.shape[0]
    fm = np.empty(cmd.shape[0])
    _lagged(cmd, lag, tau, 0.5 * dt, fm)
    A = np.empty((n, n))
    jacobian(x, fm, inp, c, A)
    for i in range(n):
        for j in range(n):
            acc = 0.0
            for m in range(n):
                acc += A[i, m] * A[m, j]
            F[i, j] = A[i, j] * dt + 0.5 * dt * dt * acc
        F[i, i] += 1.0


@njit(cache=True)
def propagate(x, cmd, lag, tau, inp, dt, c, work, out):
    """RK4 of :func:`deriv` over dt with the held commands through the lag (forces at each
    stage's time); ``lag`` holds the lag states at the start."""
    n = x.shape[0]
    N = cmd.shape[0]
    fa, fm, fe = np.empty(N), np.empty(N), np.empty(N)
    _lagged(cmd, lag, tau, 0.0, fa)
    _lagged(cmd, lag, tau, 0.5 * dt, fm)
    _lagged(cmd, lag, tau, dt, fe)
    k1, k2, k3, k4, tmp = np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    deriv(x, fa, inp, c, work, k1)
    for i in range(n):
        tmp[i] = x[i] + 0.5 * dt * k1[i]
    deriv(tmp, fm, inp, c, work, k2)
    for i in range(n):
        tmp[i] = x[i] + 0.5 * dt * k2[i]
    deriv(tmp, fm, inp, c, work, k3)
    for i in range(n):
        tmp[i] = x[i] + dt * k3[i]
    deriv(tmp, fe, inp, c, work, k4)
    for i in range(n):
        out[i] = x[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@njit(cache=True)
def predict_step(x, P, cmd, lag, tau, inp, dt, c, qc, work):
    """One prediction (eqs. 6–8) in place: x ← RK4 (:func:`propagate`), P ← F P Fᵀ + diag(qc) dt
    (:func:`transition`), lag states advanced; P symmetrized."""
    n = x.shape[0]
    F = np.empty((n, n))
    transition(x, cmd, lag, tau, inp, dt, c, F)
    xn = np.empty(n)
    propagate(x, cmd, lag, tau, inp, dt, c, work, xn)
    for i in range(n):
        x[i] = xn[i]
    FP = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            acc = 0.0
            for m in range(n):
                acc += F[i, m] * P[m, j]
            FP[i, j] = acc
    for i in range(n):
        for j in range(i, n):
            acc = 0.0
            for m in range(n):
                acc += FP[i, m] * F[j, m]
            if i == j:
                acc += qc[i] * dt
            P[i, j] = acc
            P[j, i] = acc
    _lagged(cmd, lag, tau, dt, lag)


@njit(cache=True)
def predict_span(x, P, cmd, lag, tau, inp, span, max_step, c, qc, work):
    if span <= 0.0:
        return
    k = int(math.ceil(span / max_step - 1e-9))
    if k < 1:
        k = 1
    dt = span / k
    for _ in range(k):
        predict_step(x, P, cmd, lag, tau, inp, dt, c, qc, work)


@njit(cache=True)
def meas_row(x, inp, i, c, H):
    """Predicted measurement h_i(s) and its Jacobian row for slot i."""
    n = x.shape[0]
    for j in range(n):
        H[j] = 0.0
    kind, idx = c[6][i], c[7][i]
    if kind != 0:
        H[idx] = 1.0
        return x[idx]
    ang = c[8]
    phi = x[ang[0]] if ang[0] >= 0 else inp[3]
    th = x[ang[1]] if ang[1] >= 0 else inp[4]
    xs, ys, zs = c[5][0], c[5][1], c[5][2]
    sph, cph, sth, cth = math.sin(phi), math.cos(phi), math.sin(th), math.cos(th)
    H[idx] = 1.0
    if ang[1] >= 0:
        H[ang[1]] = -xs * cth - ys * sth * sph - zs * sth * cph
    if ang[0] >= 0:
        H[ang[0]] = ys * cth * cph - zs * cth * sph
    return x[idx] - xs * sth + ys * cth * sph + zs * cth * cph


@njit(cache=True)
def _wrap(a):
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@njit(cache=True)
def update_step(x, P, y, R, inp, c, innov, svar):
    """Sequential scalar updates linearized once at the prior (equal to the joint update with
    diagonal R); returns (NIS, dof) of the joint innovation."""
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
        nu[i] = y[i] - meas_row(x, inp, i, c, H[i])
        if c[6][i] == 2:
            nu[i] = _wrap(nu[i])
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
def run_kernel(t, CMD, INP, Y, R, qc, x0, P0, tau, max_step, c, lag0, X, PD, PG, INN, SV, NIS, DOF):
    """Offline replay: predict from t[k−1] to t[k] with row k−1's held inputs, update with
    row k's measurements; row 0 is the initial condition."""
    T = t.shape[0]
    n = x0.shape[0]
    dims = c[4]
    nr, M = dims[0], dims[1]
    x = x0.copy()
    P = P0.copy()
    lag = lag0.copy()
    work = np.empty(WORK + CMD.shape[1])
    inn = np.empty(Y.shape[1])
    sv = np.empty(Y.shape[1])
    for k in range(T):
        if k > 0:
            predict_span(x, P, CMD[k - 1], lag, tau, INP[k - 1], t[k] - t[k - 1], max_step, c, qc, work)
            nis, dof = update_step(x, P, Y[k], R, INP[k], c, inn, sv)
        else:
            nis, dof = 0.0, 0
            for i in range(Y.shape[1]):
                inn[i] = np.nan
                sv[i] = np.nan
        for i in range(n):
            X[k, i] = x[i]
            PD[k, i] = P[i, i]
        for a in range(M):
            for b in range(M):
                PG[k, a, b] = P[nr + a, nr + b]
        for i in range(Y.shape[1]):
            INN[k, i] = inn[i]
            SV[k, i] = sv[i]
        NIS[k] = nis
        DOF[k] = dof
