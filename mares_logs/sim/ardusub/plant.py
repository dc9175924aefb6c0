"""The simulated ROV: the one 6-DOF vehicle model + thruster lag + faults + waves + surface.

State: x12 = [η, ν] (contract-vehicle.md: η = [x, y, z, φ, θ, ψ] NED, ν = [u, v, w, p, q, r]
FRD) and f_act (N,), the forces the thrusters really produce along their ``direction``.

* Thruster lag (first order, τ_i per thruster): with the commanded force f_c held over a step,
  f_act(t + dt) = f_c + (f_act − f_c) e^(−dt/τ) exactly; the plant is integrated with the
  step's MEAN lagged force held (f̄ = f_c + (f_act − f_c)·τ/dt·(1 − e^(−dt/τ))), which gives
  the exact impulse of the lag and lets one RK4 step of the rigid-body model do the rest.
* Faults (sim/faults.py): f_eff = a(t) f_act + b(t), per thruster, held over the step.
* Waves (sim/disturbances.py): heave force and pitch moment, body frame (small angles).
* Surface: buoyancy × submerged fraction of the hull height (sim/disturbances.py).
* Model errors (``mission.plant``) change a COPY of the model: buoyancy, damping × s,
  added mass × k (:func:`plant_model`).

The model is passed in as ``dynamics`` (anything with ``state_derivative(x12, f_eff, mdl,
tau_ext=None, buoyancy_scale=1.0)``, the contract of mares_logs.vehicle.model) and ``mdl``.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..disturbances import WaveLoads, submerged_fraction
from ..mission import PlantErrors


def plant_model(mdl, errors: PlantErrors):
    """``mdl`` with the mission's model errors (the controller never sees the model anyway).

    Works on the SixDofModel fields of the contract: ``B_n`` buoyancy [N], ``damping_values``,
    ``M_RB``/``M_A``/``M``/``M_inv``."""
    if not errors.any:
        return mdl
    M_A = np.asarray(mdl.M_A) * errors.added_mass_scale
    M = np.asarray(mdl.M_RB) + M_A
    return replace(mdl, B_n=mdl.B_n + errors.buoyancy_delta_n,
                   damping_values=np.asarray(mdl.damping_values) * errors.damping_scale,
                   M_A=M_A, M=M, M_inv=np.linalg.inv(M))


class RovPlant:
    def __init__(self, dynamics, mdl, time_constants_s: np.ndarray, height_m: float,
                 waves: WaveLoads | None = None):
        self.dyn, self.mdl = dynamics, mdl
        self.tau = np.asarray(time_constants_s, dtype=float)
        self.height = float(height_m)
        self.waves = waves if waves else None

    def _tau_ext(self, t: float, z: float) -> np.ndarray | None:
        if self.waves is None:
            return None
        Fw, Mw = self.waves.at(t, z)
        return np.array([0.0, 0.0, Fw, 0.0, Mw, 0.0])

    def lag(self, f_act: np.ndarray, f_cmd: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """(f_act at t + dt, mean f_act over the step) for f_cmd held."""
        with np.errstate(divide="ignore", invalid="ignore"):
            e = np.where(self.tau > 0, np.exp(-dt / np.where(self.tau > 0, self.tau, 1.0)), 0.0)
            mean_w = np.where(self.tau > 0, self.tau / dt * (1.0 - e), 0.0)
        diff = f_act - f_cmd
        return f_cmd + diff * e, f_cmd + diff * mean_w

    def step(self, t: float, x12: np.ndarray, f_eff_mean: np.ndarray, dt: float) -> np.ndarray:
        """One classical RK4 step of the rigid body with the effective forces held."""
        d, mdl = self.dyn.state_derivative, self.mdl

        def f(tt, x):
            z = float(x[2])
            return d(x, f_eff_mean, mdl, tau_ext=self._tau_ext(tt, z),
                     buoyancy_scale=submerged_fraction(z, self.height))

        h = dt / 2
        k1 = f(t, x12)
        k2 = f(t + h, x12 + h * k1)
        k3 = f(t + h, x12 + h * k2)
        k4 = f(t + dt, x12 + dt * k3)
        out = x12 + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        out[5] = math.remainder(out[5], 2 * math.pi)  # keep ψ in [−π, π]
        return out
