"""The simulated ROV: the one 6-DOF vehicle model + thruster lag + faults + waves + surface,
one compiled RK4 step per control step (:func:`mares_logs.vehicle._kernels6.plant_rk4`, the
same kernel the MARES plant runs).

State s = [η, ν, f_1..f_N] (docs/vehicle-file.md: η = [x, y, z, φ, θ, ψ] NED, ν = [u, v, w,
p, q, r] FRD; f_i the force thruster i really produces along its ``direction``, behind a
first-order lag ḟ_i = (f_cmd,i − f_i)/τ_i). Effective force f_eff,i = a_i f_i + b_i
(sim/faults.py), held over the step with f_cmd. Waves: heave force and pitch moment
(sim/disturbances.py); surface: buoyancy × submerged fraction of the hull height. Model
errors are applied to the vehicle file before the model is built (sim/disturbances.py
``plant_vehicle``), so the controller (which never sees the model) is unaffected.
"""

from __future__ import annotations

import numpy as np

from ...vehicle import _kernels6 as K6
from ...vehicle.model import SixDofModel
from ..disturbances import WaveLoads
from ..plant import wave_table


class RovPlant:
    def __init__(self, vehicle, thruster_order: tuple[str, ...], waves: WaveLoads | None = None):
        """``thruster_order``: the order of the force vectors this plant is given (motor order);
        the model's own order is the vehicle file's."""
        mdl = SixDofModel.from_params(vehicle)
        self.P = K6.pack(mdl)
        names = list(mdl.names)
        self.idx = np.array([names.index(n) for n in thruster_order], dtype=np.int64)
        self.n = len(names)
        self.tau_lag = np.array([vehicle.thruster(n).time_constant_s for n in mdl.names], dtype=float)
        self.waves = wave_table(waves)
        self.height = float(vehicle.rigid_body.height_m)
        self._out = np.empty(12 + self.n)
        self._fc, self._fa, self._fb = np.zeros(self.n), np.ones(self.n), np.zeros(self.n)

    def initial_state(self, x12: np.ndarray) -> np.ndarray:
        s = np.zeros(12 + self.n)
        s[:12] = x12
        return s

    def forces(self, s: np.ndarray) -> np.ndarray:
        """Actual thruster forces in the plant's given (motor) order."""
        return s[12 + self.idx]

    def step(self, t: float, s: np.ndarray, f_cmd: np.ndarray, a: np.ndarray, b: np.ndarray,
             dt: float) -> np.ndarray:
        """s after one RK4 step of dt with f_cmd and the fault maps (a, b) held (motor order)."""
        self._fc[self.idx], self._fa[self.idx], self._fb[self.idx] = f_cmd, a, b
        K6.plant_rk4(s, float(t), self._fc, self._fa, self._fb, self.tau_lag, self.waves, self.height,
                     float(dt), self.P, self._out)
        out = self._out.copy()
        out[5] = (out[5] + np.pi) % (2 * np.pi) - np.pi  # keep ψ in [−π, π)
        return out
