"""Compiled kernels of the 6-DOF model (numba, ``cache=True``): the equations of
:mod:`mares_logs.vehicle.model`, written out with explicit loops so one call costs
microseconds. Every user of the dynamics (simulator plant, EKF, diagnosis fit) calls these;
tests/test_vehicle_model6.py checks them against the reference and the Jacobian against
finite differences.

The kernels called in inner loops (:func:`coriolis`, :func:`generalized_force`,
:func:`kinematics`, :func:`reduced_derivative_ws` and helpers) allocate nothing and are
compiled with ``_nrt=False`` (no reference counting of their array arguments): with it a
reduced-model derivative costs ~6× less (measured 850 → 140 ns for MARES), which is what
the diagnosis fit's window simulator, millions of derivatives per log, needs. A kernel that
must allocate cannot be compiled so; it calls these.

Packed model ``P`` (built by :func:`pack`), a tuple:
    0 rb      (16,) m, x_G, y_G, z_G, x_B, y_B, z_B, W, B, I_O (9, row-major)
    1 M_A     (6, 6) added mass
    2 flags   (1,)  1.0 when C_A(ν)ν is included
    3 drow    (n, 4) int64: row, a, b, kind (0 c·ν_a, 1 c·ν_a|ν_a|, 2 c·ν_a·ν_b)
    4 dval    (n,)
    5 B       (6, N) thruster configuration matrix (gains included)
    6 M_inv   (6, 6)
Reduced model ``R`` (built by :func:`pack_reduced`), a tuple:
    0 S (k,) int64 modelled ν indices, 1 pose (p,) int64 η indices of the pose states,
    2 M_SS_inv (k, k), 3 M_S_in (k, 6−k), 4 others (6−k,) int64
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


def pack(mdl) -> tuple:
    """The :class:`~mares_logs.vehicle.model.SixDofModel` as the kernels' tuple ``P``."""
    rb = np.concatenate([[mdl.m], mdl.r_G, mdl.r_B, [mdl.W, mdl.B_n], np.asarray(mdl.I_O).ravel()])
    return (np.ascontiguousarray(rb, dtype=np.float64), np.ascontiguousarray(mdl.M_A, dtype=np.float64),
            np.array([1.0 if mdl.added_mass_coriolis else 0.0]),
            np.ascontiguousarray(mdl.damping_rows, dtype=np.int64).reshape(-1, 4),
            np.ascontiguousarray(mdl.damping_values, dtype=np.float64),
            np.ascontiguousarray(mdl.B, dtype=np.float64), np.ascontiguousarray(mdl.M_inv, dtype=np.float64))


def pack_reduced(red) -> tuple:
    """The :class:`~mares_logs.vehicle.model.ReducedModel` as the kernels' tuple ``R``."""
    return (np.ascontiguousarray(red.dofs, dtype=np.int64), np.ascontiguousarray(red.pose, dtype=np.int64),
            np.ascontiguousarray(red.M_SS_inv, dtype=np.float64),
            np.ascontiguousarray(red.M_S_in, dtype=np.float64).reshape(red.dofs.size, red.others.size),
            np.ascontiguousarray(red.others, dtype=np.int64))


@njit(cache=True, _nrt=False)
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@njit(cache=True, _nrt=False)
def coriolis(nu, P, out):
    """out = C(ν)ν (C_RB, plus C_A when flagged)."""
    rb = P[0]
    m = rb[0]
    xg, yg, zg = rb[1], rb[2], rb[3]
    u, v, w, p, q, r = nu[0], nu[1], nu[2], nu[3], nu[4], nu[5]
    c0, c1, c2 = _cross(p, q, r, u, v, w)  # ω × v
    g0, g1, g2 = _cross(xg, yg, zg, p, q, r)  # r_G × ω
    h0, h1, h2 = _cross(p, q, r, g0, g1, g2)  # ω × (r_G × ω)
    k0, k1, k2 = _cross(xg, yg, zg, c0, c1, c2)  # r_G × (ω × v)
    I = rb[9:]
    i0 = I[0] * p + I[1] * q + I[2] * r
    i1 = I[3] * p + I[4] * q + I[5] * r
    i2 = I[6] * p + I[7] * q + I[8] * r
    j0, j1, j2 = _cross(i0, i1, i2, p, q, r)  # (I ω) × ω
    out[0] = m * (c0 - h0)
    out[1] = m * (c1 - h1)
    out[2] = m * (c2 - h2)
    out[3] = m * k0 - j0
    out[4] = m * k1 - j1
    out[5] = m * k2 - j2
    if P[2][0] != 0.0:
        # [a₁; a₂] = M_A ν, in scalars: an array allocated here (even in a branch not taken)
        # makes every call pay reference counting, ~15× the cost of the rest of the function
        MA = P[1]
        a0 = a1 = a2 = a3 = a4 = a5 = 0.0
        for j in range(6):
            nj = nu[j]
            a0 += MA[0, j] * nj
            a1 += MA[1, j] * nj
            a2 += MA[2, j] * nj
            a3 += MA[3, j] * nj
            a4 += MA[4, j] * nj
            a5 += MA[5, j] * nj
        d0, d1, d2 = _cross(a0, a1, a2, p, q, r)
        e0, e1, e2 = _cross(a0, a1, a2, u, v, w)
        f0, f1, f2 = _cross(a3, a4, a5, p, q, r)
        out[0] -= d0
        out[1] -= d1
        out[2] -= d2
        out[3] -= e0 + f0
        out[4] -= e1 + f1
        out[5] -= e2 + f2


@njit(cache=True, _nrt=False)
def generalized_force(eta, nu, f_eff, tau_ext, bscale, P, out):
    """out = τ = −C(ν)ν − D(ν)ν − g(η) + B f_eff + τ_ext (buoyancy × bscale)."""
    coriolis(nu, P, out)
    for i in range(6):
        out[i] = -out[i] + tau_ext[i]
    drow, dval = P[3], P[4]
    for k in range(dval.shape[0]):
        row, a, b, kind = drow[k, 0], drow[k, 1], drow[k, 2], drow[k, 3]
        c = dval[k]
        if kind == 0:
            out[row] += c * nu[a]
        elif kind == 1:
            out[row] += c * nu[a] * abs(nu[a])
        else:
            out[row] += c * nu[a] * nu[b]
    rb = P[0]
    W, B = rb[7], rb[8] * bscale
    sph, cph, sth, cth = math.sin(eta[3]), math.cos(eta[3]), math.sin(eta[4]), math.cos(eta[4])
    Ax = rb[1] * W - rb[4] * B
    Ay = rb[2] * W - rb[5] * B
    Az = rb[3] * W - rb[6] * B
    WB = W - B
    out[0] -= WB * sth
    out[1] -= -WB * cth * sph
    out[2] -= -WB * cth * cph
    out[3] -= -Ay * cth * cph + Az * cth * sph
    out[4] -= Az * sth + Ax * cth * cph
    out[5] -= -Ax * cth * sph - Ay * sth
    Bm = P[5]
    for j in range(Bm.shape[1]):
        fj = f_eff[j]
        if fj != 0.0:
            for i in range(6):
                out[i] += Bm[i, j] * fj


@njit(cache=True, _nrt=False)
def kinematics(eta, nu, out):
    """out = η̇ = J(η) ν (6,)."""
    sph, cph = math.sin(eta[3]), math.cos(eta[3])
    sth, cth = math.sin(eta[4]), math.cos(eta[4])
    sps, cps = math.sin(eta[5]), math.cos(eta[5])
    u, v, w, p, q, r = nu[0], nu[1], nu[2], nu[3], nu[4], nu[5]
    out[0] = cps * cth * u + (-sps * cph + cps * sth * sph) * v + (sps * sph + cps * cph * sth) * w
    out[1] = sps * cth * u + (cps * cph + sph * sth * sps) * v + (-cps * sph + sth * sps * cph) * w
    out[2] = -sth * u + cth * sph * v + cth * cph * w
    out[3] = p + sph * sth / cth * q + cph * sth / cth * r
    out[4] = cph * q - sph * r
    out[5] = sph / cth * q + cph / cth * r


@njit(cache=True)
def full_derivative(x, f_eff, tau_ext, bscale, P, out):
    """out[:12] = ẋ for x = [η, ν]."""
    eta = x[:6]
    nu = x[6:12]
    tau = np.empty(6)
    generalized_force(eta, nu, f_eff, tau_ext, bscale, P, tau)
    kin = np.empty(6)
    kinematics(eta, nu, kin)
    Mi = P[6]
    for i in range(6):
        out[i] = kin[i]
        acc = 0.0
        for j in range(6):
            acc += Mi[i, j] * tau[j]
        out[6 + i] = acc


@njit(cache=True)
def submerged_fraction(z, height):
    """Fraction of the hull under water for a centre at depth z [m] (linear over its height)."""
    v = 0.5 + z / height
    return 0.0 if v < 0.0 else (1.0 if v > 1.0 else v)


@njit(cache=True)
def wave_load(t, z, waves, out):
    """Depth-attenuated wave heave force [N, + down] and pitch moment [N·m] into out[2], out[4]
    (rows of ``waves``: ω [rad/s], k [1/m], heave amplitude [N], pitch amplitude [N·m], phase)."""
    for i in range(6):
        out[i] = 0.0
    zz = z if z > 0.0 else 0.0
    for i in range(waves.shape[0]):
        att = math.exp(-waves[i, 1] * zz)
        a = waves[i, 0] * t + waves[i, 4]
        out[2] += waves[i, 2] * math.sin(a) * att
        out[4] += waves[i, 3] * math.cos(a) * att


@njit(cache=True)
def _plant_deriv(s, t, fcmd, fa, fb, tau_lag, waves, height, P, out):
    """ṡ for the plant state s = [η, ν, f_1..f_N]: thruster forces behind first-order lags
    (ḟ_i = (f_cmd,i − f_i)/τ_i; τ_i = 0 → f_i = f_cmd,i), effective force fa_i f_i + fb_i
    (faults), buoyancy scaled by the submerged fraction when height > 0, wave loads at (t, z)."""
    N = fcmd.shape[0]
    f_eff = np.empty(N)
    for i in range(N):
        fi = s[12 + i] if tau_lag[i] > 0.0 else fcmd[i]
        f_eff[i] = fa[i] * fi + fb[i]
        out[12 + i] = (fcmd[i] - s[12 + i]) / tau_lag[i] if tau_lag[i] > 0.0 else 0.0
    bscale = submerged_fraction(s[2], height) if height > 0.0 else 1.0
    tau_ext = np.empty(6)
    wave_load(t, s[2], waves, tau_ext)
    full_derivative(s, f_eff, tau_ext, bscale, P, out)


@njit(cache=True)
def plant_rk4(s, t, fcmd, fa, fb, tau_lag, waves, height, dt, P, out):
    """One classical RK4 step of :func:`_plant_deriv` from time t with fcmd, fa, fb held."""
    n = s.shape[0]
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    tmp = np.empty(n)
    h = 0.5 * dt
    _plant_deriv(s, t, fcmd, fa, fb, tau_lag, waves, height, P, k1)
    for i in range(n):
        tmp[i] = s[i] + h * k1[i]
    _plant_deriv(tmp, t + h, fcmd, fa, fb, tau_lag, waves, height, P, k2)
    for i in range(n):
        tmp[i] = s[i] + h * k2[i]
    _plant_deriv(tmp, t + h, fcmd, fa, fb, tau_lag, waves, height, P, k3)
    for i in range(n):
        tmp[i] = s[i] + dt * k3[i]
    _plant_deriv(tmp, t + dt, fcmd, fa, fb, tau_lag, waves, height, P, k4)
    for i in range(n):
        out[i] = s[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    for i in range(fcmd.shape[0]):
        if tau_lag[i] <= 0.0:
            out[12 + i] = fcmd[i]


NO_WAVES = np.zeros((0, 5))


# --- reduced model ---------------------------------------------------------------------------
@njit(cache=True, _nrt=False)
def _expand(x, inp, R, eta, nu):
    S, pose = R[0], R[1]
    for i in range(6):
        eta[i] = inp[i]
        nu[i] = inp[6 + i]
    npz = pose.shape[0]
    for i in range(npz):
        eta[pose[i]] = x[i]
    for i in range(S.shape[0]):
        nu[S[i]] = x[npz + i]


#: length of the ``work`` array of :func:`reduced_derivative_ws`
REDUCED_WORK = 36


@njit(cache=True)
def reduced_derivative(x, f_eff, bias, inp, inp_dot, P, R, out):
    """out[:n] = ẋ of the reduced model, x = [pose ; ν_S] (n = p + k):
    pose rows of J(η)ν and ν̇_S = M_SS⁻¹ (τ_S + bias − M_S,in ν̇_in)."""
    reduced_derivative_ws(x, f_eff, bias, inp, inp_dot, P, R, np.empty(REDUCED_WORK), out)


@njit(cache=True, _nrt=False)
def reduced_derivative_ws(x, f_eff, bias, inp, inp_dot, P, R, work, out):
    """:func:`reduced_derivative` with its scratch arrays in ``work`` (≥ REDUCED_WORK floats),
    for inner loops (an integrator): allocating them on every call costs more than the
    equations."""
    S, pose, Mi, Msi, oth = R[0], R[1], R[2], R[3], R[4]
    eta = work[0:6]
    nu = work[6:12]
    _expand(x, inp, R, eta, nu)
    tau = work[12:18]
    zero = work[18:24]
    for i in range(6):
        zero[i] = 0.0
    generalized_force(eta, nu, f_eff, zero, 1.0, P, tau)
    kin = work[24:30]
    kinematics(eta, nu, kin)
    npz = pose.shape[0]
    k = S.shape[0]
    for i in range(npz):
        out[i] = kin[pose[i]]
    ts = work[30:36]
    for i in range(k):
        acc = tau[S[i]] + bias[i]
        for j in range(oth.shape[0]):
            acc -= Msi[i, j] * inp_dot[oth[j]]
        ts[i] = acc
    for i in range(k):
        acc = 0.0
        for j in range(k):
            acc += Mi[i, j] * ts[j]
        out[npz + i] = acc


@njit(cache=True)
def _dtau_dnu(nu, P, J):
    """J[i, j] = ∂τ_i/∂ν_j for the velocity-dependent terms −C(ν)ν − D(ν)ν. C(ν)ν is a
    quadratic form, so its central difference with a unit step is exact."""
    buf = np.empty(18)
    cp, cm, t = buf[0:6], buf[6:12], buf[12:18]
    for i in range(6):
        t[i] = nu[i]
    for j in range(6):
        t[j] = nu[j] + 1.0
        coriolis(t, P, cp)
        t[j] = nu[j] - 1.0
        coriolis(t, P, cm)
        t[j] = nu[j]
        for i in range(6):
            J[i, j] = -0.5 * (cp[i] - cm[i])
    drow, dval = P[3], P[4]
    for k in range(dval.shape[0]):
        row, a, b, kind = drow[k, 0], drow[k, 1], drow[k, 2], drow[k, 3]
        c = dval[k]
        if kind == 0:
            J[row, a] += c
        elif kind == 1:
            J[row, a] += 2.0 * c * abs(nu[a])
        else:
            J[row, a] += c * nu[b]
            J[row, b] += c * nu[a]


@njit(cache=True)
def _dtau_dangles(eta, P, G):
    """G[i, 0] = ∂τ_i/∂φ, G[i, 1] = ∂τ_i/∂θ (restoring terms only; τ = … − g(η))."""
    rb = P[0]
    W, B = rb[7], rb[8]
    sph, cph, sth, cth = math.sin(eta[3]), math.cos(eta[3]), math.sin(eta[4]), math.cos(eta[4])
    Ax = rb[1] * W - rb[4] * B
    Ay = rb[2] * W - rb[5] * B
    Az = rb[3] * W - rb[6] * B
    WB = W - B
    G[0, 0] = 0.0
    G[0, 1] = -WB * cth
    G[1, 0] = WB * cth * cph
    G[1, 1] = -WB * sth * sph
    G[2, 0] = -WB * cth * sph
    G[2, 1] = -WB * sth * cph
    G[3, 0] = -(Ay * cth * sph + Az * cth * cph)
    G[3, 1] = -(Ay * sth * cph - Az * sth * sph)
    G[4, 0] = Ax * cth * sph
    G[4, 1] = -(Az * cth - Ax * sth * cph)
    G[5, 0] = Ax * cth * cph
    G[5, 1] = -(Ax * sth * sph - Ay * cth)


@njit(cache=True)
def _dkin(eta, nu, K, Kang):
    """K[i, j] = ∂η̇_i/∂ν_j and Kang[i, 0/1] = ∂η̇_i/∂φ, ∂η̇_i/∂θ for rows i = 2..5 (z, φ, θ, ψ)."""
    sph, cph = math.sin(eta[3]), math.cos(eta[3])
    sth, cth = math.sin(eta[4]), math.cos(eta[4])
    u, v, w, q, r = nu[0], nu[1], nu[2], nu[4], nu[5]
    tth = sth / cth
    for i in range(6):
        for j in range(6):
            K[i, j] = 0.0
        Kang[i, 0] = 0.0
        Kang[i, 1] = 0.0
    K[2, 0] = -sth
    K[2, 1] = cth * sph
    K[2, 2] = cth * cph
    Kang[2, 0] = cth * cph * v - cth * sph * w
    Kang[2, 1] = -cth * u - sth * sph * v - sth * cph * w
    K[3, 3] = 1.0
    K[3, 4] = sph * tth
    K[3, 5] = cph * tth
    Kang[3, 0] = cph * tth * q - sph * tth * r
    Kang[3, 1] = (sph * q + cph * r) / (cth * cth)
    K[4, 4] = cph
    K[4, 5] = -sph
    Kang[4, 0] = -sph * q - cph * r
    K[5, 4] = sph / cth
    K[5, 5] = cph / cth
    Kang[5, 0] = (cph * q - sph * r) / cth
    Kang[5, 1] = (sph * q + cph * r) * sth / (cth * cth)


@njit(cache=True)
def reduced_jacobian(x, inp, P, R, A):
    """A[:n, :n] = ∂ẋ/∂x of :func:`reduced_derivative` (analytic; |·| differentiated as sign).
    ∂ẋ/∂f_eff = M_SS⁻¹ B_S and ∂ẋ/∂bias = M_SS⁻¹ are constant (see :func:`input_matrix`)."""
    S, pose, Mi = R[0], R[1], R[2]
    buf = np.zeros(12)
    eta, nu = buf[0:6], buf[6:12]
    _expand(x, inp, R, eta, nu)
    npz = pose.shape[0]
    k = S.shape[0]
    n = npz + k
    mats = np.zeros((4, 6, 6))
    Jn, K = mats[0], mats[1]
    G, Kang = mats[2, :, 0:2], mats[3, :, 0:2]
    _dtau_dnu(nu, P, Jn)
    _dtau_dangles(eta, P, G)
    _dkin(eta, nu, K, Kang)
    for i in range(n):
        for j in range(n):
            A[i, j] = 0.0
    # columns: pose coordinate j (only φ, θ enter the equations) and velocities S
    dts = np.empty((k, n))  # ∂τ_S/∂x
    for i in range(k):
        for j in range(n):
            dts[i, j] = 0.0
    for j in range(npz):
        pj = pose[j]
        if pj == 3 or pj == 4:
            c = pj - 3
            for i in range(npz):
                A[i, j] = Kang[pose[i], c]
            for i in range(k):
                dts[i, j] = G[S[i], c]
    for j in range(k):
        sj = S[j]
        for i in range(npz):
            A[i, npz + j] = K[pose[i], sj]
        for i in range(k):
            dts[i, npz + j] = Jn[S[i], sj]
    for i in range(k):
        for j in range(n):
            acc = 0.0
            for m in range(k):
                acc += Mi[i, m] * dts[m, j]
            A[npz + i, j] = acc


def input_matrix(P, R) -> np.ndarray:
    """M_SS⁻¹ B_S (k × N): ∂ν̇_S/∂f_eff."""
    S, Mi = R[0], R[2]
    return Mi @ P[5][S, :]


# --- windows of the reduced model (diagnosis fit) ----------------------------------------------
@njit(cache=True)
def reduced_rk4_windows(P, R, i_s, i_b, n_thr, xs, x0, lag0, k0, nsteps, offset, fcs, fcb, u, udot, dt, tau, out):
    """Many short simulations of the heave + pitch reduction R (x = [z, θ, w, q], surge speed
    u and its rate u̇ as inputs) with two thrusters (slots i_s, i_b of the N = n_thr thruster
    vector; the others 0 N) behind a first-order lag τ, inputs held over each step, one RK4
    step per grid step. Window w starts from x0[w] and forces lag0[w] at grid index k0[w] and
    takes nsteps[w] steps; out[offset[w] + j] = [z − xs sin θ, θ, q] at its grid point j.
    Returns False if a state became non-finite (that window continues from 0). The
    diagnosis fit's simulator (mares_logs.analysis._sim_kernels); here, next to the equations
    it integrates, so that numba's cache (invalidated per source file) recompiles it when they
    change."""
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
    work = np.empty(REDUCED_WORK)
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
            reduced_derivative_ws(x, f_eff, bias, inp, inp_dot, P, R, work, k1)
            ds1 = (cs - fs) / tau if lag else 0.0
            db1 = (cb - fb) / tau if lag else 0.0
            # stage 2
            for i in range(4):
                xt[i] = x[i] + h * k1[i]
            f_eff[i_s] = fs + h * ds1
            f_eff[i_b] = fb + h * db1
            reduced_derivative_ws(xt, f_eff, bias, inp, inp_dot, P, R, work, k2)
            ds2 = (cs - f_eff[i_s]) / tau if lag else 0.0
            db2 = (cb - f_eff[i_b]) / tau if lag else 0.0
            # stage 3
            for i in range(4):
                xt[i] = x[i] + h * k2[i]
            f_eff[i_s] = fs + h * ds2
            f_eff[i_b] = fb + h * db2
            reduced_derivative_ws(xt, f_eff, bias, inp, inp_dot, P, R, work, k3)
            ds3 = (cs - f_eff[i_s]) / tau if lag else 0.0
            db3 = (cb - f_eff[i_b]) / tau if lag else 0.0
            # stage 4
            for i in range(4):
                xt[i] = x[i] + dt * k3[i]
            f_eff[i_s] = fs + dt * ds3
            f_eff[i_b] = fb + dt * db3
            reduced_derivative_ws(xt, f_eff, bias, inp, inp_dot, P, R, work, k4)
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


# --- the equation of motion along a recorded trajectory (vehicle calibration) ------------------
@njit(cache=True)
def tau_series(eta, nu, f_eff, P, out):
    """out[k] = τ(η_k, ν_k, f_k) = −C(ν)ν − D(ν)ν − g(η) + B f (6,) for every row k: the
    right-hand side of M ν̇ = τ along a recorded trajectory (mares_logs.analysis.calibrate)."""
    tau_ext = np.zeros(6)
    for k in range(eta.shape[0]):
        generalized_force(eta[k], nu[k], f_eff[k], tau_ext, 1.0, P, out[k])
