"""A foreign onboard controller: PID on depth and pitch with pitch priority and saturation.

Used by the FDI benchmark (``benchmarks/fdi_accuracy.py --scenario foreign``) so that the
detector is not graded on data produced by the project's own model-based controller
(:class:`~mares_logs.control.normal.NormalController`, which inverts the same vehicle model
the estimator uses). Gains: ``mares_logs/data/controller_pid.toml``.

Laws (e = z_d − z_meas, z_meas = depth reading + x_s sin θ when ``compensate_lever_arm``):

    F_z = k_pz e + k_iz ∫e dt − k_dz ż_f + F_trim            heave force demand [N, + down]
    M   = −k_pθ (θ − θ_d) − k_dθ q − k_iθ ∫(θ − θ_d) dt       pitch moment demand [N·m, + nose up]

ż_f is the depth reading differentiated sample to sample and low-passed (time constant
``depth_rate_filter_s``). Allocation: a vertical thruster at x_i pushing f_i along +z_body
gives heave f_i and pitch −x_i f_i, so f = A⁻¹[F_z, M] with A = [[1, 1], [−x_s, −x_b]].
**Pitch priority with saturation:** f = f_M + α f_Z with f_M = A⁻¹[0, M], f_Z = A⁻¹[F_z, 0] and
α ∈ [0, 1] the largest value that keeps both thrusters within their limits (if f_M alone
exceeds them it is scaled down and α = 0). Integrators stop while the demand they feed is
cut (anti-windup). Surge: PI on u, shared by port and starboard.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import config
from ..control.base import Observation, Reference
from ..vehicle.params import VehicleParams

DEFAULT_GAINS_FILE = "controller_pid.toml"


@dataclass(frozen=True)
class PidGains:
    kp_z_n_per_m: float = 25.0
    ki_z_n_per_m_s: float = 5.0
    kd_z_n_s_per_m: float = 45.0
    trim_heave_n: float = 3.0
    integral_z_max_n: float = 10.0
    depth_rate_filter_s: float = 0.4
    compensate_lever_arm: bool = True
    kp_theta_nm_per_rad: float = 40.0
    kd_theta_nm_s_per_rad: float = 12.0
    ki_theta_nm_per_rad_s: float = 3.0
    integral_theta_max_nm: float = 3.0
    kp_u_n_s_per_m: float = 40.0
    ki_u_n_per_m: float = 15.0
    integral_u_max_n: float = 20.0

    def __post_init__(self):
        config.require_non_negative(self, [k for k in self.__dataclass_fields__
                                           if k not in ("trim_heave_n", "compensate_lever_arm")])


def load_pid_gains(path: str | Path | None = None, overrides: dict | None = None) -> PidGains:
    """Gains from a TOML file (default: the shipped ``controller_pid.toml``) with overrides."""
    return config.load(PidGains, path, default_file=DEFAULT_GAINS_FILE,
                       edit=lambda data: {**data, **(overrides or {})})


def pitch_priority(F_z: float, M: float, x_s: float, x_b: float, lim: float) -> tuple[float, float, float]:
    """(f_stern, f_bow, α): the allocation of [F_z, M] with pitch priority (module doc)."""
    det = x_s - x_b  # det of A = [[1, 1], [−x_s, −x_b]] is −x_b + x_s
    # A⁻¹ = 1/det [[−x_b, −1], [x_s, 1]]
    fm = np.array([-M, M]) / det
    fz = np.array([-x_b * F_z, x_s * F_z]) / det
    peak = float(np.max(np.abs(fm)))
    if peak > lim:
        return float(fm[0] * lim / peak), float(fm[1] * lim / peak), 0.0
    alpha = 1.0
    for i in range(2):
        if fz[i] > 0 and fm[i] + fz[i] > lim:
            alpha = min(alpha, (lim - fm[i]) / fz[i])
        elif fz[i] < 0 and fm[i] + fz[i] < -lim:
            alpha = min(alpha, (-lim - fm[i]) / fz[i])
    alpha = max(alpha, 0.0)
    f = fm + alpha * fz
    return float(f[0]), float(f[1]), alpha


class PitchPriorityPID:
    """The foreign autopilot (module doc); a :class:`~mares_logs.control.base.Controller`."""

    mode = "normal"

    def __init__(self, vehicle: VehicleParams, gains: PidGains | None = None):
        self.g = gains if gains is not None else load_pid_gains()
        pos = {t.name: t.position_m[0] for t in vehicle.thrusters}
        self.x_s, self.x_b = float(pos["stern"]), float(pos["bow"])
        self.lim = float(vehicle.vertical_pair.vertical_limit_n)
        self.lim_h = float(vehicle.vertical_pair.horizontal_limit_n)
        self.x_depth = float(vehicle.sensors.depth_x_m)
        self.reset()

    def reset(self) -> None:
        self.iz = self.ith = self.iu = 0.0
        self.zdot = 0.0
        self.z_prev = self.t_prev = self.t_last = math.nan
        self.alpha = 1.0

    def command(self, t: float, obs: Observation, ref: Reference) -> np.ndarray:
        g = self.g
        dt = 0.0 if math.isnan(self.t_last) else t - self.t_last
        self.t_last = t
        th, q = obs.theta_rad, obs.q_rad_s
        if math.isnan(obs.depth_m) or math.isnan(th):
            return np.zeros(4)
        z = obs.depth_m + (self.x_depth * math.sin(th) if g.compensate_lever_arm else 0.0)
        if obs.depth_t_s != self.t_prev:  # a new depth sample: differentiate and filter
            if not math.isnan(self.t_prev) and obs.depth_t_s > self.t_prev:
                h = obs.depth_t_s - self.t_prev
                raw = (z - self.z_prev) / h
                a = h / (g.depth_rate_filter_s + h)
                self.zdot += a * (raw - self.zdot)
            self.z_prev, self.t_prev = z, obs.depth_t_s
        e = ref.depth_m - z
        e_th = th - ref.pitch_rad
        F_z = g.kp_z_n_per_m * e + self.iz - g.kd_z_n_s_per_m * (self.zdot - ref.depth_rate_m_s) + g.trim_heave_n
        M = -g.kp_theta_nm_per_rad * e_th - g.kd_theta_nm_s_per_rad * (q - ref.pitch_rate_rad_s) - self.ith
        f_s, f_b, alpha = pitch_priority(F_z, M, self.x_s, self.x_b, self.lim)
        self.alpha = alpha
        # integrators (anti-windup: heave holds while its demand is cut, pitch while pitch saturates)
        if alpha >= 1.0:
            self.iz = float(np.clip(self.iz + g.ki_z_n_per_m_s * e * dt, -g.integral_z_max_n, g.integral_z_max_n))
        if alpha > 0.0:
            self.ith = float(np.clip(self.ith + g.ki_theta_nm_per_rad_s * e_th * dt,
                                     -g.integral_theta_max_nm, g.integral_theta_max_nm))
        e_u = ref.surge_mps - (obs.u_mps if not math.isnan(obs.u_mps) else 0.0)
        F_u = g.kp_u_n_s_per_m * e_u + self.iu
        if abs(F_u) < 2 * self.lim_h:
            self.iu = float(np.clip(self.iu + g.ki_u_n_per_m * e_u * dt, -g.integral_u_max_n, g.integral_u_max_n))
        F_u = float(np.clip(F_u, -2 * self.lim_h, 2 * self.lim_h))
        return np.array([0.5 * F_u, 0.5 * F_u, f_s, f_b])
