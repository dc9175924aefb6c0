"""How the simulated world differs from the model the controller (and the EKF) use.

* Plant model errors (:func:`plant_vehicle`): the plant integrates a copy of the vehicle
  file with modified buoyancy / damping / added mass; the controller keeps the nominal file.
* Surface (:func:`submerged_fraction`): buoyancy scales with the submerged fraction of the
  hull, linear in depth over one hull diameter D: B_eff = B · clip(½ + z/D, 0, 1). Crude,
  but it keeps a positively buoyant vehicle floating at its waterline instead of flying out
  of the water, so dives can start at the surface. Fully submerged below z = D/2.
* Waves (:class:`WaveLoads`): heave force and pitch moment from a sum of sinusoids,
  attenuated with depth like deep-water wave kinematics (k = ω²/g):

      F_w(t, z) = Σᵢ A_i sin(ω_i t + φ_i) e^{−k_i max(z, 0)}     [N, + down]
      M_w(t, z) = Σᵢ B_i cos(ω_i t + φ_i) e^{−k_i max(z, 0)}     [N·m, + nose up]

  A_i, B_i are the amplitudes at the surface; φ_i are drawn from the mission's seed
  unless given. A 6 s wave (k = 0.11 /m) keeps 57 % of its load at 5 m, 11 % at 20 m.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..vehicle.params import VehicleParams
from .mission import PlantErrors, Waves


def plant_vehicle(nominal: VehicleParams, errors: PlantErrors,
                  depth_x_m: float | None = None) -> VehicleParams:
    """The vehicle the plant simulates: ``nominal`` with the injected model errors."""
    rb = replace(nominal.rigid_body,
                 buoyancy_margin_n=nominal.rigid_body.buoyancy_margin_n + errors.buoyancy_delta_n)
    # damping and added-mass errors scale every DOF but surge (whose drag the speed controller
    # absorbs); lift (product) terms stay: for MARES exactly the heave/pitch terms Z_w, Z_ww, Z_qq,
    # M_q, M_qq, M_ww and Z_ẇ, Z_q̇, M_ẇ, M_q̇ (sway/roll/yaw ones do not move in its missions)
    damping = nominal.damping.scaled(errors.damping_scale, kinds=("linear", "quadratic"), skip_rows=(0,))
    added = nominal.added_mass.scaled(errors.added_mass_scale, kinds=("added",), skip_rows=(0,))
    if errors.cg_x_delta_m:
        g = rb.r_G_m
        rb = replace(rb, r_G_m=(g[0] + errors.cg_x_delta_m, g[1], g[2]))
    sensors = nominal.sensors if depth_x_m is None else replace(
        nominal.sensors, depth_position_m=(depth_x_m, *nominal.sensors.depth_position_m[1:]))
    gains = {"stern": errors.stern_gain, "bow": errors.bow_gain}
    thrusters = tuple(replace(t, time_constant_s=t.time_constant_s * errors.thruster_lag_scale,
                              gain=t.gain * gains.get(t.name, 1.0)) for t in nominal.thrusters)
    out = replace(nominal, rigid_body=rb, damping=damping, added_mass=added, sensors=sensors,
                  name=nominal.name + " [plant]" if errors.any else nominal.name)
    return out if thrusters == nominal.thrusters else replace(out, thrusters=thrusters)


def submerged_fraction(z: float, diameter_m: float) -> float:
    """Fraction of the hull under water for a centre at depth z [m] (linear over D)."""
    return min(1.0, max(0.0, 0.5 + z / diameter_m))


def floating_depth(W: float, B: float, diameter_m: float) -> float:
    """Depth where B_eff = W (the waterline equilibrium of a positively buoyant vehicle)."""
    if B <= W:
        return diameter_m / 2
    return (W / B - 0.5) * diameter_m


class WaveLoads:
    """Depth-attenuated heave force and pitch moment (see module doc)."""

    def __init__(self, waves: Waves, rng: np.random.Generator, g: float = 9.81):
        n = len(waves.period_s)
        self.omega = tuple(2 * math.pi / p for p in waves.period_s)
        self.k = tuple(w * w / g for w in self.omega)
        self.A = tuple(waves.heave_amplitude_n)
        self.B = tuple(waves.pitch_amplitude_nm)
        if waves.phase_rad:
            self.phase = tuple(float(p) for p in waves.phase_rad)
        else:
            self.phase = tuple(float(p) for p in rng.uniform(0, 2 * math.pi, n)) if n else ()
        self.n = n

    def __bool__(self) -> bool:
        return self.n > 0

    def at(self, t: float, z: float) -> tuple[float, float]:
        """(F_w [N, + down], M_w [N·m]) at time t and depth z."""
        F = M = 0.0
        zz = z if z > 0 else 0.0
        for w, k, A, B, ph in zip(self.omega, self.k, self.A, self.B, self.phase):
            att = math.exp(-k * zz)
            a = w * t + ph
            F += A * math.sin(a) * att
            M += B * math.cos(a) * att
        return F, M
