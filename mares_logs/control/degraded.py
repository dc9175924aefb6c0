"""Degraded mode: depth through pitch with ONE vertical thruster i ∈ {stern, bow} (paper
section IV.A, docs/method.md "Control"). The thruster is a parameter (its allocation column
P_vi), so bow-only and stern-only are two configured instances of one class.

Notation: e_z = z − z_d [m] (z down), s = e_z + σ, μ = b/atanh(ε) [m], u the surge speed.

Step 1, virtual control with the conditional integrator (eq. 20):

    θ_d = arcsin a,   a = −(1/u) (ż_d − K_z tanh(s/μ))
    σ̇ = −k_σ σ + μ tanh(s/μ),  σ(t0) = 0          (k_σ is the paper's γ, renamed)

With θ = θ_d the kinematics (eq. 13, ż = −u sin θ + w cos θ) give
ė_z = −K_z tanh(s/μ) + w cos θ, so V₁ = ½ e_z² decreases wherever K_z |tanh| > w_max.
Signs: too shallow (e_z < 0) → tanh < 0 → a < 0 → θ_d < 0 (nose down) → ż > 0 (deeper).

(tanh is φ of eq. 17 with ς = 2; ``sigmoid = "sat"`` uses clip(·, −1, 1) instead, see
degraded_config.) θ̇_d analytically (chain rule through arcsin and tanh):

    θ̇_d = ȧ / √(1 − a²),   ȧ = −(1/u)(z̈_d − K_z sech²(s/μ) ṡ/μ) + (u̇/u) (ż_d − K_z tanh(s/μ))/u
    ṡ = ė_z + σ̇,  ė_z = −u sin θ + ŵ cos θ − ż_d

with ŵ the heave estimate of the model-based observer (or the measured w; or w = 0 when
``use_heave_estimate`` is false, the paper's "w is a disturbance" reading) and u̇ = u̇_d.
When the arcsin argument is clipped (|a| > sin θ_max) θ_d is constant: θ̇_d = 0.

Step 2, backstep to pitch (eq. 23): e_θ = θ − θ_d, q_d = θ̇_d − K_θ e_θ.
q̇_d = θ̈_d − K_θ (q − θ̇_d), where θ̈_d is a FILTERED DERIVATIVE of θ̇_d (CHOICE, as
docs/method.md allows): x_f follows θ̇_d through a first-order low-pass of time constant τ_d,
θ̈_d ≈ (θ̇_d − x_f)/τ_d (the "dirty derivative" s/(τ_d s + 1)), updated once per step.

Step 3, backstep to pitch rate (eq. 26): e_q = q − q_d and

    f_i = (S_q M⁻¹ P_vi)⁻¹ [ S_q M⁻¹ (C ν + D ν + g − P_h f_h) + q̇_d − K_q e_q ]

(S_q = [0, 0, 1], nominal model, the full 3×3 M⁻¹: with z_G ≠ 0 the horizontal thrusters do
reach q̇ through M's coupling, so P_h f_h is kept). Then q̇ = q̇_d − K_q e_q and, with
V₃ = ½e_z² + ½e_θ² + ½e_q², the paper's V̇₃ = V̇₂ − K_q e_q² (eq. 27). f_i is saturated to
the vertical thruster limit; the other vertical thruster is commanded 0 N.

Guards: u < u_min → u_min in the denominator of a (the law is singular at u → 0; a larger
u only makes θ_d smaller, i.e. cautious); a clipped to ±sin θ_max; |S_q M⁻¹ P_vi| checked
when the controller is built (degraded_config.check_effectiveness).

Surge (horizontal thrusters): the normal controller's law, f_port = f_stbd =
½ [m₁₁ (u̇_d − k_u (u − u_d)) − r_u(ν, θ)], r_u the nominal surge row.

What it reads: like the normal controller, the held depth reading (treated as z: by default
the nose lever arm is NOT corrected, as on the real vehicle, so the vehicle holds the SENSOR
at z_d; ``correct_depth_lever_arm`` uses y + x_s sin θ, x_s from the vehicle file, to hold the
centre instead), θ, q, u, and ŵ from :class:`~mares_logs.control.observers.HeaveObserver`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..vehicle.dynamics import PORT, STBD, VerticalModel
from .base import Observation, Reference
from .degraded_config import (
    SIGMOIDS,
    THRUSTER_OF_MODE,
    DegradedConfig,
    DegradedGains,
    check_effectiveness,
    load_degraded_config,
)
from .nominal import NominalTerms
from .observers import HeaveObserver


class DegradedState(NamedTuple):
    """Internals of one control step (for tests, Lyapunov checks and logs)."""

    t_s: float
    e_z_m: float  # z − z_d (from the depth estimate)
    sigma_m: float  # σ
    s_m: float  # e_z + σ
    theta_d_rad: float
    theta_d_rate_rad_s: float
    e_theta_rad: float
    q_d_rad_s: float
    e_q_rad_s: float
    clipped: bool  # arcsin argument clipped
    saturated: bool  # f_i at the thruster limit
    force_n: float  # commanded f_i after saturation

    def lyapunov(self) -> float:
        """V₃ = ½ e_z² + ½ e_θ² + ½ e_q² (eqs. 14, 21, 24)."""
        return 0.5 * (self.e_z_m ** 2 + self.e_theta_rad ** 2 + self.e_q_rad_s ** 2)


class VirtualPitch(NamedTuple):
    theta_d_rad: float  # θ_d (eq. 20), after the arcsin-argument clip
    theta_d_rate_rad_s: float  # θ̇_d, analytic (0 while clipped)
    sigma_dot_m_s: float  # σ̇ of the conditional integrator (0 if disabled)
    clipped: bool


def virtual_pitch(e_z: float, sigma: float, zd_dot: float, zd_ddot: float, u: float, u_dot: float,
                  theta: float, w: float, g: DegradedGains) -> VirtualPitch:
    """Eq. 20 and its time derivative (module doc), as a pure function.

    e_z = z − z_d [m, z down], σ [m], ż_d [m/s], z̈_d [m/s²], u [m/s] (the measured surge speed;
    u_min replaces it in the denominator when smaller), u̇ [m/s²], θ [rad, + nose up], w [m/s]
    (used in ė_z = −u sin θ + w cos θ − ż_d).
    """
    mu = g.mu_m
    phi, dphi = SIGMOIDS[g.sigmoid]
    s = e_z + sigma
    tnh = phi(s / mu)
    u_eff = max(u, g.u_min_mps)
    n_ = zd_dot - g.k_z_m_s * tnh
    a = -n_ / u_eff
    a_max = math.sin(g.theta_max_rad)
    a_c, da_c = clip_argument(a, a_max, g.clip, g.clip_knee)
    clipped = abs(a) > a_max  # the argument is beyond its limit
    e_z_dot = -u * math.sin(theta) + w * math.cos(theta) - zd_dot
    sigma_dot = (-g.k_sigma_per_s * sigma + mu * tnh) if g.integrator else 0.0
    # anti-windup (CHOICE): where integrating pushes the argument outward (∂a/∂σ = K_z φ′/(μ u) > 0,
    # so σ̇ of the sign of a), σ̇ is weighted by the limit's slope ∂a_c/∂a: full integration
    # below the knee, σ held deep in the limit, continuous in between (and at σ̇ = 0)
    if g.anti_windup and sigma_dot * a > 0:
        sigma_dot *= da_c
    s_dot = e_z_dot + sigma_dot
    n_dot = zd_ddot - g.k_z_m_s * dphi(s / mu) * s_dot / mu
    a_dot = -n_dot / u_eff + u_dot * n_ / (u_eff * u_eff)
    rate = da_c * a_dot / math.sqrt(1.0 - a_c * a_c)
    return VirtualPitch(math.asin(a_c), rate, sigma_dot, clipped)


def clip_argument(a: float, a_max: float, kind: str, knee: float) -> tuple[float, float]:
    """The arcsin argument limited to ±a_max, and d(limited)/da.

    ``hard``: clip(a, ±a_max), derivative 1 inside, 0 outside: θ̇_d jumps from 0 to ȧ/√(1 − a²)
    when the clip releases (measured: 0 → 0.225 rad/s, the bow command +11.9 → −15 N).
    ``smooth`` (C¹): identity up to the knee a_k = knee·a_max, then
    a_k + (a_max − a_k) tanh((|a| − a_k)/(a_max − a_k)) with the sign of a: value and slope
    are continuous at the knee and the slope fades to 0, so θ̇_d never jumps (bumpless release).
    """
    if kind == "hard":
        return (min(max(a, -a_max), a_max), 0.0 if abs(a) > a_max else 1.0)
    a_k = knee * a_max
    x = abs(a)
    if x <= a_k:
        return a, 1.0
    w = a_max - a_k
    th = math.tanh((x - a_k) / w)
    return math.copysign(a_k + w * th, a), 1.0 - th * th


class OneThrusterController:
    """Depth and pitch with one vertical thruster (column ``thruster`` of P), surge with two."""

    def __init__(self, model: VerticalModel, mode: str, gains: DegradedGains | None = None,
                 *, thruster: int | None = None, required_surge_mps: float = 0.8, heave_filter_s: float = 0.0):
        self.mode = mode
        self.mdl = model
        self.gains = g = gains if gains is not None else DegradedGains()
        self.thruster = THRUSTER_OF_MODE[mode] if thruster is None else int(thruster)
        self.required_surge_mps = float(required_surge_mps)
        self.heave_filter_s = float(heave_filter_s)
        self._b_i = check_effectiveness(model, self.thruster, g)  # S_q M⁻¹ P_vi [rad/s²/N]
        self._Sq_Minv = tuple(float(v) for v in model.M_inv[2, :])
        MiP = model.M_inv @ model.P  # S_q M⁻¹ P_h f_h = c_h f_h for f_port = f_stbd = f_h
        self._c_h = float(MiP[2, PORT] + MiP[2, STBD])
        self._nom = NominalTerms(model)
        self._lim_v = float(model.params.vertical_pair.vertical_limit_n)
        self._lim_h = float(model.params.vertical_pair.horizontal_limit_n)
        self._m11 = float(model.M[0, 0])
        self._x_s = float(model.params.sensors.depth_x_m)
        self._obs = HeaveObserver(model, g.depth_filter_alpha, g.depth_filter_beta)
        self.history: list[DegradedState] | None = None  # set to [] to record every step
        self.reset()

    def reset(self) -> None:
        self._obs.reset()
        self._f_prev = (0.0, 0.0, 0.0, 0.0)
        self._sigma = 0.0
        self._sigma_dot = 0.0
        self._x_f = math.nan  # low-pass state of θ̇_d (filtered derivative)
        self._t_last = math.nan
        self._w_f = math.nan  # low-passed ŵ for θ̇_d
        self._z_r = math.nan  # reference governor: z_r, ż_r
        self._v_r = 0.0
        self.state: DegradedState | None = None
        if self.history is not None:
            self.history = []

    def _govern(self, ref: Reference, dt: float) -> tuple[float, float, float]:
        """(z_r, ż_r, z̈_r): the depth reference this mode can follow (``reference_governor``).

        A critically damped second-order filter with saturations, ω = z̈_max/ż_max:
        z̈_r = clip(ω² (z_d − z_r) + 2ω (ż_d − ż_r), ±z̈_max), ż_r clipped to ±ż_max, forward
        Euler at the control step; z_r starts at z_d with ż_r = 0 (a reference that does not
        change passes unchanged: linear near z_r = z_d, so no chatter there). Why: eq. 18's bound
        K_z ≤ u − |ż_d|max assumes a bounded reference rate; a step in z_d (or a ramp faster than
        the mode can dive) drives the arcsin argument into its limit and σ into windup."""
        g = self.gains
        if not g.reference_governor:
            return ref.depth_m, ref.depth_rate_m_s, ref.depth_acc_m_s2
        if math.isnan(self._z_r):
            self._z_r, self._v_r = ref.depth_m, 0.0
            return self._z_r, 0.0, 0.0
        vmax, amax = g.depth_rate_max_m_s, g.depth_acc_max_m_s2
        w = amax / max(vmax, 1e-9)
        acc = min(max(w * w * (ref.depth_m - self._z_r) + 2.0 * w * (ref.depth_rate_m_s - self._v_r), -amax), amax)
        v_new = min(max(self._v_r + acc * dt, -vmax), vmax)
        acc = (v_new - self._v_r) / dt if dt > 0 else 0.0
        self._v_r = v_new
        self._z_r += v_new * dt
        return self._z_r, self._v_r, acc

    def command(self, t: float, obs: Observation, ref: Reference) -> np.ndarray:
        g = self.gains
        th, q, u_meas = obs.theta_rad, obs.q_rad_s, obs.u_mps
        if not math.isfinite(u_meas):
            u_meas = 0.0
        # the nose sensor reads z − x_s sin θ; corrected only if configured (the vehicle did not)
        y_z = obs.depth_m + self._x_s * math.sin(th) if g.correct_depth_lever_arm else obs.depth_m
        z_hat, w_hat = self._obs.update(t, y_z, obs.depth_t_s, th, q, u_meas, self._f_prev)
        if obs.w_mps is not None and g.use_measured_w:
            w_hat = obs.w_mps
        dt = 0.0 if math.isnan(self._t_last) else t - self._t_last
        self._t_last = t
        # conditional integrator σ (eq. 20), forward Euler with the rate of the last step
        if g.integrator and dt > 0:
            self._sigma += dt * self._sigma_dot

        # reference governor: z_r follows z_d with |ż_r| ≤ ż_max, |z̈_r| ≤ z̈_max (module doc)
        z_r, zr_dot, zr_ddot = self._govern(ref, dt)
        # step 1: virtual control θ_d and its analytic rate (eq. 20), ė_z with ŵ (or w = 0)
        e_z = z_hat - z_r
        # ŵ in ė_z (θ̇_d): low-passed with the mode's heave_filter_s (0 = as estimated)
        if math.isnan(self._w_f) or self.heave_filter_s <= 0:
            self._w_f = w_hat
        elif dt > 0:
            self._w_f += min(dt / self.heave_filter_s, 1.0) * (w_hat - self._w_f)
        w_k = self._w_f if g.use_heave_estimate else 0.0
        u_dot = ref.surge_rate_m_s2 if u_meas >= g.u_min_mps else 0.0
        vp = virtual_pitch(e_z, self._sigma, zr_dot, zr_ddot, u_meas, u_dot, th, w_k, g)
        theta_d, theta_d_rate, clipped = vp.theta_d_rad, vp.theta_d_rate_rad_s, vp.clipped
        s = e_z + self._sigma
        self._sigma_dot = vp.sigma_dot_m_s

        # step 2: pitch (eq. 23); θ̈_d from the filtered derivative of θ̇_d
        e_th = th - theta_d
        q_d = theta_d_rate - g.k_theta_per_s * e_th
        if math.isnan(self._x_f):
            self._x_f = theta_d_rate
        theta_d_acc = (theta_d_rate - self._x_f) / g.theta_ddot_filter_s
        if dt > 0:
            self._x_f += min(dt / g.theta_ddot_filter_s, 1.0) * (theta_d_rate - self._x_f)
        q_d_dot = theta_d_acc - g.k_theta_per_s * (q - theta_d_rate)
        e_q = q - q_d

        # surge loop (horizontal thrusters), then step 3: the thruster force (eq. 26)
        rX, rZ, rM = self._nom.r(u_meas, w_hat, q, th)  # −Cν − Dν − g (nominal)
        fx = self._m11 * (ref.surge_rate_m_s2 - g.k_u_per_s * (u_meas - ref.surge_mps)) - rX
        fh = min(max(0.5 * fx, -self._lim_h), self._lim_h)
        f = np.zeros(4)
        f[PORT] = f[STBD] = fh
        mi0, mi1, mi2 = self._Sq_Minv  # S_q M⁻¹ (−Cν − Dν − g + P_h f_h)
        f_i = (q_d_dot - g.k_q_per_s * e_q - (mi0 * rX + mi1 * rZ + mi2 * rM + self._c_h * fh)) / self._b_i
        saturated = abs(f_i) >= self._lim_v
        f[self.thruster] = min(max(f_i, -self._lim_v), self._lim_v)
        self._f_prev = (float(f[0]), float(f[1]), float(f[2]), float(f[3]))
        self.state = DegradedState(t, e_z, self._sigma, s, theta_d, theta_d_rate, e_th, q_d, e_q,
                                   clipped, saturated, float(f[self.thruster]))
        if self.history is not None:
            self.history.append(self.state)
        return f


def one_thruster_controller(model: VerticalModel, mode: str, cfg: DegradedConfig | None = None,
                            ) -> OneThrusterController:
    """The configured controller of ``mode`` ("bow_only" or "stern_only")."""
    cfg = cfg if cfg is not None else load_degraded_config(model=model)
    ms = cfg.mode(mode)
    return OneThrusterController(model, mode, cfg.gains, required_surge_mps=ms.required_surge_mps,
                                 heave_filter_s=ms.heave_filter_s)


def bow_only(model: VerticalModel, cfg: DegradedConfig | None = None) -> OneThrusterController:
    return one_thruster_controller(model, "bow_only", cfg)


def stern_only(model: VerticalModel, cfg: DegradedConfig | None = None) -> OneThrusterController:
    return one_thruster_controller(model, "stern_only", cfg)
