"""Nonlinear least squares of the vertical-plane model on recorded data (multiple shooting).

Method (CHOICE, see README "Model-error diagnosis"): a prediction-error fit over short
windows. The log is cut into windows of a few seconds; in each window the model of the
*corrected* vehicle file (:func:`~mares_logs.analysis.corrections.corrected_vehicle`) is
integrated from that window's own initial state x0_w = [z, θ, w, q], driven by the recorded
thruster commands and surge speed, and compared with the depth reading, θ and q at their own
sample times. The unknowns are the global corrections θ_c and the 4 initial states of every
window (nuisance parameters). Why windows: a single long output-error simulation of an
unstable, closed-loop vehicle drifts away from the data (a local minimum per wrong turn), and
the EKF-innovation (one-step prediction) form depends on the filter's Q tuning; windows of a
few seconds keep the cost close to quadratic while still letting slow effects (buoyancy,
damping) act over seconds.

Cost: Σ_c Σ_i ((ŷ_c,i − y_c,i)/σ_c)², σ_c per channel: first the sensor σ of the vehicle
file, then re-estimated from the residuals of the previous fit (the model error is usually far
larger than the sensor noise, and a channel weighted by its sensor σ would dominate).

Solver: Levenberg–Marquardt with the normal equations reduced onto θ_c by a Schur complement
(the window states enter only their own window, so their 4×4 blocks are eliminated
exactly). Jacobian by forward differences: one simulation per global parameter and four for
all windows at once (window states do not interact).

Covariance of θ̂_c: classical S⁻¹ with S the reduced normal matrix of the whitened
residuals, and a heteroscedasticity- and autocorrelation-consistent (HAC) sandwich
S⁻¹ Ω S⁻¹: Ω sums the score contributions J̃ᵢ rᵢ (J̃ the Jacobian with the window states
projected out) in short bins and adds their cross-products within a window with Bartlett
weights (1 − |Δt|/h). The reported standard error is the larger of the two, so correlated
residuals (waves, unmodelled dynamics) widen the interval instead of being counted as
independent samples.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..vehicle import VehicleParams
from . import _sim_kernels as S
from .corrections import SPECS, corrected_vehicle, nominal_values
from .fit_data import CHANNELS, FitData

#: forward-difference steps for the window initial states [z m, θ rad, w m/s, q rad/s]
X0_STEPS = np.array([1e-4, 1e-5, 1e-4, 1e-5])


@dataclass
class StepModel:
    """Optional thruster-gain change (the thruster-fault hypothesis of the attribution): gain of
    ``thruster`` × (1 − γ·s(k)), s = 0 before grid index ``k_on``, then a step (``ramp_steps`` 0)
    or a linear ramp reaching 1 after ``ramp_steps`` steps (a gradual loss)."""

    thruster: str
    k_on: int
    ramp_steps: int = 0

    def shape(self, n: int) -> np.ndarray:
        k = np.arange(n)
        if self.ramp_steps <= 0:
            return (k >= self.k_on).astype(float)
        return np.clip((k - self.k_on) / self.ramp_steps, 0.0, 1.0)


@dataclass
class FitResult:
    names: tuple[str, ...]  # free global parameters
    values: dict[str, float]  # all corrections (free at their estimate, fixed at their value)
    theta: np.ndarray  # free estimates
    cov: np.ndarray  # reported covariance of theta (elementwise-larger variance of the two)
    cov_classical: np.ndarray
    cov_hac: np.ndarray
    x0: np.ndarray  # (W, 4) window initial states
    sigma: dict[str, float]  # per-channel residual σ used as weight
    rms: dict[str, float]  # per-channel residual RMS (physical units)
    n: dict[str, int]  # samples per channel
    cost: float  # Σ whitened r²
    neg2loglik: float  # −2 log L of the Gaussian model with per-channel σ̂ (constants dropped)
    n_params_total: int
    iterations: int
    converged: bool
    info_scaled: np.ndarray  # S in units of the parameter scales
    message: str = ""
    extra: dict = field(default_factory=dict)

    def se(self) -> dict[str, float]:
        return {n: float(np.sqrt(max(self.cov[i, i], 0.0))) for i, n in enumerate(self.names)}

    def correlation(self) -> np.ndarray:
        d = np.sqrt(np.maximum(np.diag(self.cov), 1e-300))
        return self.cov / np.outer(d, d)


class WindowProblem:
    """Residuals and Jacobian of the window fit for one FitData and one set of free parameters."""

    def __init__(
        self,
        data: FitData,
        vehicle: VehicleParams,
        free: Sequence[str],
        fixed: Mapping[str, float] | None = None,
        step: StepModel | None = None,
    ):
        self.data = data
        self.vp = vehicle
        self.free = tuple(free)
        self.fixed = {**nominal_values(vehicle), **(fixed or {})}
        self.step = step
        self.sigma = {c: data.channels[c].sigma for c in CHANNELS}
        ch = [data.channels[c] for c in CHANNELS]
        self.rows_channel = np.concatenate([np.full(c.t.size, i) for i, c in enumerate(ch)])
        self.rows_window = np.concatenate([c.window for c in ch]).astype(np.int64)
        self.rows_t = np.concatenate([c.t for c in ch])
        self.y = np.concatenate([c.y for c in ch])
        flat = np.concatenate([data.offset[c.window] + (c.k - data.k0[c.window]) for c in ch]).astype(
            np.int64
        )
        self.flat = flat
        self.frac = np.concatenate([c.frac for c in ch])
        self.col = self.rows_channel  # output column 0 reading, 1 θ, 2 q
        self.is_pitch = (self.rows_channel == 1).astype(float)
        self.order = np.argsort(self.rows_window, kind="stable")
        w_sorted = self.rows_window[self.order]
        self.w_starts = np.flatnonzero(np.r_[True, w_sorted[1:] != w_sorted[:-1]])
        self.w_ids = w_sorted[self.w_starts]
        self.n_rows = self.y.size
        self._out = np.empty((data.n_points, 3))
        self.n_extra = 1 if step is not None else 0

    # -- parameters ----------------------------------------------------------------------
    @property
    def names(self) -> tuple[str, ...]:
        return self.free + (("step_gamma",) if self.step is not None else ())

    def values(self, theta: np.ndarray) -> dict[str, float]:
        v = dict(self.fixed)
        for n, x in zip(self.free, theta):
            v[n] = float(x)
        return v

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        lo = [SPECS[n].lower for n in self.free] + ([-0.5] if self.step is not None else [])
        hi = [SPECS[n].upper for n in self.free] + ([3.0] if self.step is not None else [])
        return np.array(lo), np.array(hi)

    # -- simulation ----------------------------------------------------------------------
    def _simulate(self, theta: np.ndarray, x0: np.ndarray) -> np.ndarray | None:
        d = self.data
        vals = self.values(theta[: len(self.free)])
        vp = corrected_vehicle(self.vp, vals)
        model = S.window_model(vp)
        fs, fb = d.fcmd_stern, d.fcmd_bow
        lag_s, lag_b = d.f_lag_stern, d.f_lag_bow
        if self.step is not None:
            factor = 1.0 - theta[-1] * self.step.shape(d.t_grid.size)
            if self.step.thruster == "stern":
                fs, lag_s = fs * factor, lag_s * factor
            else:
                fb, lag_b = fb * factor, lag_b * factor
        lag0 = np.column_stack([lag_s[d.k0], lag_b[d.k0]])
        ok = S.simulate_windows(
            model,
            np.ascontiguousarray(x0),
            np.ascontiguousarray(lag0),
            d.k0,
            d.nsteps,
            d.offset,
            np.ascontiguousarray(fs),
            np.ascontiguousarray(fb),
            d.u,
            d.udot,
            d.dt,
            d.tau,
            self._out,
        )
        if not ok:
            return None
        out = self._out
        a = out[self.flat, self.col]
        b = out[np.minimum(self.flat + 1, out.shape[0] - 1), self.col]
        pred = a + self.frac * (b - a)
        b_th = vals.get("pitch_offset_rad", 0.0)
        if b_th:
            pred = pred + b_th * self.is_pitch  # the AHRS reads θ + b_θ
        return pred

    def raw_residuals(self, theta: np.ndarray, x0: np.ndarray) -> np.ndarray | None:
        pred = self._simulate(theta, x0)
        return None if pred is None else pred - self.y

    def weights(self) -> np.ndarray:
        s = np.array([self.sigma[c] for c in CHANNELS])
        return 1.0 / s[self.rows_channel]

    def residuals(self, theta, x0):
        r = self.raw_residuals(theta, x0)
        return None if r is None else r * self.weights()

    def jacobian(self, theta: np.ndarray, x0: np.ndarray, r0: np.ndarray, scales: np.ndarray):
        """(J_g (N×p), J_n (N×4)) of the whitened residuals by forward differences."""
        p = theta.size
        Jg = np.empty((self.n_rows, p))
        for j in range(p):
            h = 1e-4 * scales[j]
            th = theta.copy()
            th[j] += h
            r = self.residuals(th, x0)
            if r is None:
                th[j] -= 2 * h
                r = self.residuals(th, x0)
                h = -h
            Jg[:, j] = (r - r0) / h if r is not None else 0.0
        Jn = np.empty((self.n_rows, 4))
        for i in range(4):
            x = x0.copy()
            x[:, i] += X0_STEPS[i]
            r = self.residuals(theta, x)
            Jn[:, i] = (r - r0) / X0_STEPS[i] if r is not None else 0.0
        return Jg, Jn

    # -- initial window states ---------------------------------------------------------------
    def initial_states(self, x_s: float, pitch_offset: float = 0.0) -> np.ndarray:
        d = self.data
        W = d.n_windows
        x0 = np.zeros((W, 4))
        t0 = d.t_grid[d.k0]
        chd, cht, chq = (d.channels[c] for c in CHANNELS)
        for w in range(W):
            sel_t = cht.window == w
            th = (cht.y[sel_t][0] if sel_t.any() else 0.0) - pitch_offset
            sel_q = chq.window == w
            q = chq.y[sel_q][0] if sel_q.any() else 0.0
            sel_d = chd.window == w
            td, yd = chd.t[sel_d], chd.y[sel_d]
            z = (yd[0] if yd.size else 0.0) + x_s * np.sin(th)
            wv = 0.0
            near = td <= t0[w] + 1.5
            if near.sum() >= 3:
                slope = np.polyfit(td[near] - t0[w], yd[near], 1)[0]
                z = np.polyval(np.polyfit(td[near] - t0[w], yd[near], 1), 0.0) + x_s * np.sin(th)
                u = d.u[d.k0[w]]
                wv = (slope + u * np.sin(th)) / max(np.cos(th), 0.2)
            x0[w] = (z, th, wv, q)
        return x0

    # -- reduced normal equations ------------------------------------------------------------
    def _blocks(self, Jg, Jn, r):
        o = self.order
        Jg_o, Jn_o, r_o = Jg[o], Jn[o], r[o]
        st = self.w_starts
        D = np.add.reduceat(Jn_o[:, :, None] * Jn_o[:, None, :], st, axis=0)  # (W',4,4)
        B = np.add.reduceat(Jg_o[:, :, None] * Jn_o[:, None, :], st, axis=0)  # (W',p,4)
        gn = np.add.reduceat(Jn_o * r_o[:, None], st, axis=0)  # (W',4)
        A = Jg.T @ Jg
        gg = Jg.T @ r
        return A, B, D, gg, gn


def _solve_reduced(A, B, D, gg, gn, lam):
    """LM step: damped Schur-complement solve; returns (δθ, δx0 per window present)."""
    p = A.shape[0]
    Dd = D + lam * (np.eye(4)[None] * np.maximum(np.diagonal(D, axis1=1, axis2=2)[:, :, None], 1e-12))
    Dinv = np.linalg.inv(Dd)
    BD = np.einsum("wpi,wij->wpj", B, Dinv)
    Ad = A + lam * np.diag(np.maximum(np.diag(A), 1e-12)) if p else A
    Sm = Ad - np.einsum("wpj,wqj->pq", BD, B)
    rhs = -gg + np.einsum("wpj,wj->p", BD, gn)
    dth = np.linalg.lstsq(Sm, rhs, rcond=1e-12)[0] if p else np.zeros(0)
    dx = -np.einsum("wij,wj->wi", Dinv, gn + np.einsum("wpi,p->wi", B, dth))
    return dth, dx


def fit(
    problem: WindowProblem,
    theta0: np.ndarray,
    scales: np.ndarray,
    *,
    x0: np.ndarray | None = None,
    max_iterations: int = 40,
    reweight_passes: int = 1,
    cov_bin_s: float = 0.5,
    cov_bandwidth_s: float = 4.0,
) -> FitResult:
    """Fit ``problem`` from ``theta0`` (free corrections, + step γ if any); see the module doc."""
    lo, hi = problem.bounds()
    theta = np.clip(np.asarray(theta0, float), lo, hi)
    if x0 is None:
        v0 = problem.values(theta[: len(problem.free)])
        x0 = problem.initial_states(v0["depth_x_m"], v0.get("pitch_offset_rad", 0.0))
    it_total = 0
    converged = False
    for rpass in range(reweight_passes + 1):
        theta, x0, it, converged = _lm(problem, theta, x0, scales, lo, hi, max_iterations)
        it_total += it
        raw = problem.raw_residuals(theta, x0)
        if raw is None:
            break
        if rpass < reweight_passes:
            for i, c in enumerate(CHANNELS):
                sel = problem.rows_channel == i
                if sel.any():
                    s_hat = float(np.sqrt(np.mean(raw[sel] ** 2)))
                    problem.sigma[c] = max(s_hat, 0.1 * problem.data.channels[c].sigma)
    return _finish(problem, theta, x0, scales, it_total, converged, cov_bin_s, cov_bandwidth_s)


def _lm(problem, theta, x0, scales, lo, hi, max_iterations):
    r = problem.residuals(theta, x0)
    if r is None:
        raise FloatingPointError("the model diverged at the initial guess")
    cost = float(r @ r)
    lam = 1e-3
    it = 0
    converged = False
    wid = problem.w_ids
    while it < max_iterations:
        it += 1
        Jg, Jn = problem.jacobian(theta, x0, r, scales)
        A, B, D, gg, gn = problem._blocks(Jg, Jn, r)
        improved = False
        for _ in range(12):
            dth, dx = _solve_reduced(A, B, D, gg, gn, lam)
            th_new = np.clip(theta + dth, lo, hi)
            x_new = x0.copy()
            x_new[wid] += dx
            r_new = problem.residuals(th_new, x_new)
            c_new = float(r_new @ r_new) if r_new is not None else np.inf
            if c_new < cost:
                rel = (cost - c_new) / max(cost, 1e-300)
                theta, x0, r, cost = th_new, x_new, r_new, c_new
                lam = max(lam / 3, 1e-9)
                improved = True
                break
            lam *= 4
        if not improved:
            converged = True  # no descent direction left at this precision
            break
        if rel < 1e-8 and np.all(np.abs(dth) < 1e-6 * scales):
            converged = True
            break
    return theta, x0, it, converged


def _finish(problem, theta, x0, scales, iterations, converged, bin_s, bandwidth_s) -> FitResult:
    r = problem.residuals(theta, x0)
    raw = problem.raw_residuals(theta, x0)
    Jg, Jn = problem.jacobian(theta, x0, r, scales)
    A, B, D, gg, gn = problem._blocks(Jg, Jn, r)
    p = theta.size
    Dinv = np.linalg.pinv(D)
    BD = np.einsum("wpi,wij->wpj", B, Dinv)
    Sm = A - np.einsum("wpj,wqj->pq", BD, B)
    Sm = (Sm + Sm.T) / 2
    W = problem.data.n_windows
    n_total = problem.n_rows
    k_total = p + 4 * W
    dof_scale = n_total / max(n_total - k_total, 1)
    Sinv = np.linalg.pinv(Sm)
    cov_cl = Sinv * dof_scale
    # HAC sandwich: project out the window states, bin the scores, Bartlett within windows
    BDfull = np.zeros((W, p, 4))
    BDfull[problem.w_ids] = BD
    Jt = Jg - np.einsum("npi,ni->np", BDfull[problem.rows_window], Jn)
    e = Jt * r[:, None]
    t0w = problem.data.t_grid[problem.data.k0]
    b = np.floor((problem.rows_t - t0w[problem.rows_window]) / bin_s).astype(np.int64)
    nb = int(b.max()) + 1 if b.size else 1
    key = problem.rows_window * nb + b
    sums = np.zeros((W * nb, p))
    np.add.at(sums, key, e)
    sums = sums.reshape(W, nb, p)
    lags = np.arange(nb)
    kern = np.maximum(1.0 - lags * bin_s / bandwidth_s, 0.0)
    Om = np.einsum("wkp,wkq->pq", sums, sums)
    for L in range(1, nb):
        if kern[L] <= 0:
            break
        C = np.einsum("wkp,wkq->pq", sums[:, L:], sums[:, :-L])
        Om += kern[L] * (C + C.T)
    cov_hac = Sinv @ Om @ Sinv * dof_scale
    var = np.maximum(np.diag(cov_cl), np.diag(cov_hac))
    # keep the classical correlation structure, with the larger variances
    dcl = np.sqrt(np.maximum(np.diag(cov_cl), 1e-300))
    corr = cov_cl / np.outer(dcl, dcl)
    sd = np.sqrt(var)
    cov = corr * np.outer(sd, sd)
    sig, rms, ns = {}, {}, {}
    neg2 = 0.0
    for i, c in enumerate(CHANNELS):
        sel = problem.rows_channel == i
        ns[c] = int(sel.sum())
        rms[c] = float(np.sqrt(np.mean(raw[sel] ** 2))) if sel.any() else float("nan")
        sig[c] = float(problem.sigma[c])
        if sel.any():
            neg2 += ns[c] * np.log(max(rms[c], 1e-12) ** 2)
    Dsc = np.diag(scales)
    return FitResult(
        names=problem.names,
        values=problem.values(theta[: len(problem.free)]),
        theta=theta.copy(),
        cov=cov,
        cov_classical=cov_cl,
        cov_hac=cov_hac,
        x0=x0,
        sigma=sig,
        rms=rms,
        n=ns,
        cost=float(r @ r),
        neg2loglik=float(neg2),
        n_params_total=k_total,
        iterations=iterations,
        converged=converged,
        info_scaled=Dsc @ Sm @ Dsc,
        extra={"step_gamma": float(theta[-1]) if problem.step is not None else None},
    )
