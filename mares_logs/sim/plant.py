"""The simulated MARES (plant): the one 6-DOF model (mares_logs.vehicle.model) + thruster lag
+ faults + waves + surface buoyancy, one compiled RK4 step per control step
(:func:`mares_logs.vehicle._kernels6.plant_rk4`).

The closed loop keeps the vertical-plane state it always had,
s = [z, θ, u, w, q, f_port, f_stbd, f_stern, f_bow]; each step expands it to the 6-DOF state
[η, ν, f] (sway, roll and yaw at rest: MARES's missions never excite them, and with equal
port/starboard forces their loads are exactly zero), integrates, and reads it back. The
thruster forces follow a first-order lag of time constant τ:

    ḟ_i = (sat(f_cmd,i) − f_i) / τ            (τ = 0: f_i = sat(f_cmd,i), no lag state)

A vertical thruster's effective force is f_eff,i = a_i f_i + b_i (faults.py).

Thrust curve of the plant (``PlantErrors.thrust_deadband_n`` = d, ``thrust_reverse_ratio`` = ρ;
the vehicle file has neither): the vertical thrusters' lag is driven by c(f_cmd) instead of
f_cmd, c(f) = 0 for |f| ≤ d, f otherwise, then × ρ where f < 0. Per-thruster gains and lag
scales are in the plant's vehicle (disturbances.plant_vehicle).
"""

from __future__ import annotations

import numpy as np

from ..vehicle import _kernels6 as K6
from ..vehicle.dynamics import VerticalModel
from .disturbances import WaveLoads


def wave_table(waves: WaveLoads | None) -> np.ndarray:
    """The wave components as the kernel's (n, 5) table [ω, k, A_heave, A_pitch, phase]."""
    if not waves:
        return K6.NO_WAVES
    return np.array([[w, k, A, B, ph] for w, k, A, B, ph in
                     zip(waves.omega, waves.k, waves.A, waves.B, waves.phase)], dtype=float)


class Plant:
    def __init__(self, mdl: VerticalModel, waves: WaveLoads | None = None, surface: bool = True,
                 deadband_n: float = 0.0, reverse_ratio: float = 1.0):
        self.mdl = mdl
        self.deadband_n, self.reverse_ratio = float(deadband_n), float(reverse_ratio)
        p = mdl.params
        self.P = K6.pack(mdl.six)
        self.n = len(p.thrusters)
        self.tau = p.vertical_pair.time_constant_s
        self.tau_lag = np.array([t.time_constant_s for t in p.thrusters], dtype=float)
        self.waves = wave_table(waves)
        self.height = p.rigid_body.height_m if surface else 0.0
        self.order = np.array(mdl.order, dtype=np.int64)  # port, stbd, stern, bow in the vehicle's order
        self._s = np.zeros(12 + self.n)
        self._out = np.empty(12 + self.n)
        self._fcmd = np.zeros(self.n)
        self._fa = np.ones(self.n)
        self._fb = np.zeros(self.n)

    def step(self, t: float, s: list[float], dt: float, fcmd, aff) -> list[float]:
        """One RK4 step of length dt with fcmd = (port, stbd, stern, bow) [N] and the fault maps
        aff = (a_s, b_s, a_b, b_b) held."""
        x, o = self._s, self.order
        x[:] = 0.0
        x[2], x[4], x[6], x[8], x[10] = s[0], s[1], s[2], s[3], s[4]
        fc, fa, fb = self._fcmd, self._fa, self._fb
        for k in range(4):
            x[12 + o[k]] = s[5 + k]
            fc[o[k]] = fcmd[k]
        fa[o[2]], fb[o[2]], fa[o[3]], fb[o[3]] = aff
        if self.deadband_n or self.reverse_ratio != 1.0:
            for k in (2, 3):
                f = fc[o[k]]
                f = 0.0 if abs(f) <= self.deadband_n else f
                fc[o[k]] = f * self.reverse_ratio if f < 0 else f
        K6.plant_rk4(x, float(t), fc, fa, fb, self.tau_lag, self.waves, self.height, float(dt), self.P, self._out)
        y = self._out
        return [float(y[2]), float(y[4]), float(y[6]), float(y[8]), float(y[10]),
                float(y[12 + o[0]]), float(y[12 + o[1]]), float(y[12 + o[2]]), float(y[12 + o[3]])]

    def effective_vertical(self, s: list[float], aff) -> tuple[float, float]:
        """(f_eff,stern, f_eff,bow) [N] for state s."""
        return aff[0] * s[7] + aff[1], aff[2] * s[8] + aff[3]
