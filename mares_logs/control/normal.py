"""Normal mode: two-thruster backstepping controller for depth z and pitch θ (docs/method.md,
"Normal mode"; paper section IV, ref. [16]), plus a surge-speed loop for the horizontal
thrusters.

Notation: η = [z, θ], ν = [u, w, q], e₁ = [e_z, e_θ] = [z − z_d, θ − θ_d].

Step 1 (kinematics, eq. 13: ż = −u sin θ + w cos θ, θ̇ = q). Desired rates

    ż* = ż_d − k_z e_z − k_iz σ_z,     σ̇_z = e_z  (integral action, |σ_z| ≤ σ_max)
    θ̇* = θ̇_d − k_θ e_θ

(**departure from the paper**: the paper's two-thruster controller is "common backstepping
with no integral terms" (section IV.B). The integral term σ_z is this project's addition,
``integral_action = true`` by default, because the vehicle-file model is never exact: a
buoyancy error leaves the law without it a steady depth offset (measured, hold at 2 m with
+5 N buoyancy, tests/test_control_normal_integral.py: −14.7 cm without, −1.5 cm with).
``integral_action = false`` is the paper's form: σ_z ≡ 0, k_iz unused.)
They are produced by the velocity references w_d = (ż* + u sin θ)/cos θ and q_d = θ̇*
(cos θ floored at ``min_cos_theta`` so a vehicle flipped by a fault cannot blow it up), so with
e₂ = [e_w, e_q] = [w − w_d, q − q_d]:  ė_z = −k_z e_z − k_iz σ_z + cos θ e_w,
ė_θ = −k_θ e_θ + e_q.

Step 2 (dynamics, eq. 3 heave/pitch rows with the 2×2 block M_wq of M). With
V = ½ e₁ᵀ Λ e₁ + ½ e₂ᵀ M_wq e₂ (Λ = diag(λ_z, λ_θ)) and r(ν, θ) = [−Cν − Dν − g]_{w,q}
from the NOMINAL model, choosing

    M_wq ν̇_wq = M_wq ν̇_d − K₂ e₂ − Λ [cos θ e_z, e_θ]
    ⇒ B_v f_v = M_wq ν̇_d − K₂ e₂ − Λ [cos θ e_z, e_θ] − r(ν, θ) + M_{wq,u} u̇_d

(B_v = P[1:, stern/bow] = [[1, 1], [−x_s, −x_b]], solved exactly) gives
V̇ = −k_z λ_z e_z² − k_θ λ_θ e_θ² − e₂ᵀ K₂ e₂ (+ the integral term), i.e. the Lyapunov
function decreases. ν̇_d = [ẇ_d, q̇_d] is differentiated analytically with u̇ = u̇_d and
z̈_d from the reference; θ̈_d = 0 (piecewise-linear pitch references).

What it reads (see :class:`~mares_logs.control.base.Observation`): the held depth reading
(treated as z: the lever arm is NOT corrected, as on the real vehicle), θ and q from the
AHRS, u, and w if the observation has it. ẑ (used in e_z) and, when w is not given, ŵ come
from a model-based observer on the depth reading driven by the controller's own last
(saturated) command (:class:`~mares_logs.control.observers.HeaveObserver`), because the
depth sensor is slow (10 Hz) and noisy and w is not measured.

Surge: f_port = f_stbd = ½ [m₁₁ (u̇_d − k_u (u − u_d)) − r_u(ν, θ)], r_u the nominal surge
row (X_uu u|u| drag, Coriolis, (W − B) sin θ): the horizontal thrusters hold the surge
speed against the X_uu drag.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import config
from ..vehicle.dynamics import VerticalModel
from .base import Observation, Reference
from .nominal import NominalTerms
from .observers import HeaveObserver

DEFAULT_GAINS_FILE = "controller_normal.toml"


@dataclass(frozen=True)
class NormalGains:
    """Gains of the two-thruster backstepping law (units in the names)."""

    k_z_per_s: float = 0.5
    integral_action: bool = True  # False: the paper's form ("backstepping with no integral terms")
    k_iz_per_s2: float = 0.1
    sigma_z_max_m_s: float = 20.0  # anti-windup clamp on ∫e_z dt
    k_theta_per_s: float = 1.0
    lambda_z_n_per_m: float = 40.0
    lambda_theta_nm_per_rad: float = 10.0
    k_w_n_s_per_m: float = 120.0
    k_q_nm_s_per_rad: float = 30.0
    k_u_per_s: float = 0.5
    depth_filter_alpha: float = 0.3
    depth_filter_beta: float = 0.03
    use_measured_w: bool = True  # use Observation.w_mps when it is given
    min_cos_theta: float = 0.2  # guard of the kinematic inversion w_d = a / cos θ near θ = ±90°

    def __post_init__(self):
        for name in ("k_z_per_s", "k_theta_per_s", "k_w_n_s_per_m", "k_q_nm_s_per_rad", "k_u_per_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0 for the Lyapunov function to decrease")
        for name in ("k_iz_per_s2", "lambda_z_n_per_m", "lambda_theta_nm_per_rad", "sigma_z_max_m_s"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0")


def load_gains(path: str | Path | None = None, overrides: dict | None = None) -> NormalGains:
    """Gains from a TOML file (default: the shipped ``controller_normal.toml``) with overrides."""
    return config.load(NormalGains, path, default_file=DEFAULT_GAINS_FILE,
                       edit=lambda data: {**data, **(overrides or {})})


class NormalController:
    """Two vertical thrusters (stern and bow) for z and θ, two horizontal for u."""

    mode = "normal"

    def __init__(self, model: VerticalModel, gains: NormalGains | None = None):
        self.mdl = model
        self.gains = gains if gains is not None else load_gains()
        g = self.gains
        (self._b00, self._b01), (self._b10, self._b11) = (
            tuple(float(v) for v in row) for row in np.linalg.inv(model.P[1:, 2:]))  # B_v⁻¹
        self._nom = NominalTerms(model)
        self._obs = HeaveObserver(model, g.depth_filter_alpha, g.depth_filter_beta)
        lim = model.params.vertical_pair
        self._lim_h, self._lim_v = lim.horizontal_limit_n, lim.vertical_limit_n
        self.reset()

    def reset(self) -> None:
        self._obs.reset()
        self._f_prev = (0.0, 0.0, 0.0, 0.0)
        self._sigma_z = 0.0
        self._t_last = math.nan

    def command(self, t: float, obs: Observation, ref: Reference) -> np.ndarray:
        g = self.gains
        th, q, u = obs.theta_rad, obs.q_rad_s, obs.u_mps
        z_hat, w = self._obs.update(t, obs.depth_m, obs.depth_t_s, th, q, u, self._f_prev)
        s, c_true = math.sin(th), math.cos(th)
        c = max(c_true, g.min_cos_theta)  # w_d = a / cos θ is singular at |θ| = 90°
        if obs.w_mps is not None and g.use_measured_w:
            w = obs.w_mps
        z_rate = -u * s + w * c_true
        # integral of the depth error (forward Euler at the control step, clamped)
        e_z = z_hat - ref.depth_m
        if g.integral_action and not math.isnan(self._t_last):
            dt = t - self._t_last
            self._sigma_z = min(max(self._sigma_z + e_z * dt, -g.sigma_z_max_m_s), g.sigma_z_max_m_s)
        self._t_last = t
        e_th = th - ref.pitch_rad
        k_iz = g.k_iz_per_s2 if g.integral_action else 0.0
        # step 1: kinematic virtual controls
        zdot_star = ref.depth_rate_m_s - g.k_z_per_s * e_z - k_iz * self._sigma_z
        a = zdot_star + u * s
        w_d = a / c
        q_d = ref.pitch_rate_rad_s - g.k_theta_per_s * e_th
        e_w, e_q = w - w_d, q - q_d
        # analytic derivatives of the virtual controls (u̇ = u̇_d, θ̈_d = 0)
        e_z_dot = z_rate - ref.depth_rate_m_s
        zdot_star_dot = ref.depth_acc_m_s2 - g.k_z_per_s * e_z_dot - k_iz * e_z
        a_dot = zdot_star_dot + ref.surge_rate_m_s2 * s + u * c * q
        w_d_dot = a_dot / c + a * s * q / (c * c)
        q_d_dot = -g.k_theta_per_s * (q - ref.pitch_rate_rad_s)
        # step 2: forces from the nominal dynamics (module doc)
        nom = self._nom
        rX, rZ, rM = nom.r(u, w, q, th)
        ud_dot = ref.surge_rate_m_s2
        tau_w = (nom.Mwq_ww * w_d_dot + nom.Mwq_wq * q_d_dot - g.k_w_n_s_per_m * e_w
                 - g.lambda_z_n_per_m * c_true * e_z - rZ + nom.M_wu * ud_dot)
        tau_q = (nom.Mwq_qw * w_d_dot + nom.Mwq_qq * q_d_dot - g.k_q_nm_s_per_rad * e_q
                 - g.lambda_theta_nm_per_rad * e_th - rM + nom.M_qu * ud_dot)
        f_stern = self._b00 * tau_w + self._b01 * tau_q
        f_bow = self._b10 * tau_w + self._b11 * tau_q
        fx = nom.M_uu * (ud_dot - g.k_u_per_s * (u - ref.surge_mps)) - rX
        lh, lv = self._lim_h, self._lim_v
        fh = min(max(0.5 * fx, -lh), lh)
        f_stern = min(max(f_stern, -lv), lv)
        f_bow = min(max(f_bow, -lv), lv)
        self._f_prev = (fh, fh, f_stern, f_bow)
        return np.array(self._f_prev)
