"""Battery voltage that sags with thruster load (simple model; every number an ASSUMPTION).

    I      = I_hotel + Σ_n I_max · (|f_n| / f_ref)^1.5        [A]  (momentum theory: P ∝ T^1.5)
    V      = V_oc(soc) − R · I                                 [V]
    V_oc   = V_empty + soc · (V_full − V_empty)                (linear in the state of charge)
    ṡoc    = −I / (3600 · capacity_ah)

I_max 24 A at f_ref 51.5 N is the T200 at 16 V (bluerov2.md §3: 23.8 A at 1900 µs, 51.5 N);
4S Li-ion 16.8 V full / 12.8 V empty, 18 Ah, 30 mΩ pack + wiring are ASSUMPTIONS in the
range of the Blue Robotics 14.8 V 18 Ah pack. The voltage feeds back into the thrust curve
(T200 force at a given PWM drops with the voltage), which is what makes a low battery matter.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class BatteryParams:
    capacity_ah: float = 18.0
    v_full_v: float = 16.8
    v_empty_v: float = 12.8
    resistance_ohm: float = 0.03
    hotel_current_a: float = 1.5  # electronics, lights off, camera
    thruster_current_at_ref_a: float = 24.0
    thruster_ref_force_n: float = 51.5
    initial_soc: float = 0.9  # state of charge at the start of the log, 0..1

    def __post_init__(self):
        if not 0.0 <= self.initial_soc <= 1.0:
            raise ValueError("battery.initial_soc must be in [0, 1]")
        if not self.capacity_ah > 0 or not self.v_full_v > self.v_empty_v:
            raise ValueError("battery: need capacity_ah > 0 and v_full_v > v_empty_v")


def current_a(p: BatteryParams, forces_n: np.ndarray) -> float:
    """Pack current [A] for the thrusters' actual forces [N]."""
    x = np.abs(np.asarray(forces_n, dtype=float)) / p.thruster_ref_force_n
    return float(p.hotel_current_a + p.thruster_current_at_ref_a * np.sum(x * np.sqrt(x)))


def terminal_voltage_v(p: BatteryParams, soc: float, current: float) -> float:
    v_oc = p.v_empty_v + max(0.0, min(1.0, soc)) * (p.v_full_v - p.v_empty_v)
    return v_oc - p.resistance_ohm * current


def soc_after(p: BatteryParams, soc: float, current: float, dt_s: float) -> float:
    return max(0.0, soc - current * dt_s / (3600.0 * p.capacity_ah))
