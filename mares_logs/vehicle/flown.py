"""The vehicle as flown: the vehicle file's thrusters with the log's motor directions applied.

A vehicle file gives each thruster's force limits for MOT_n_DIRECTION = +1: the propeller's
strong side (T200: 51.5 N at 16 V) pushes along +direction, the weak side (40 N) against it.
ArduSub drives a motor with MOT_n_DIRECTION = -1 the other way round, so along its direction
it reaches only the weak side's force, and against it the strong side's. The ingest already
logs such a motor's force as MOT_n_DIRECTION * T200(PWM) (along the direction); the limits
the detector compares it with must be swapped to match (the simulator does the same,
``sim/ardusub/loop.py``). Thruster ``m<n>`` is motor n, as in the ArduSub vehicle files.
"""

from __future__ import annotations

from dataclasses import replace

from .params import VehicleParams


def log_directions(frame) -> dict[int, float | list[float]]:
    """Motor number -> MOT_n_DIRECTION as the ingest applied it (a list when it changed
    during the log); empty for logs that are not ArduSub's."""
    per_motor = (((frame.meta.extra or {}).get("ardusub") or {}).get("motors") or {}).get("per_motor") or {}
    return {int(m): v.get("direction", 1.0) for m, v in per_motor.items()}


def flown_vehicle(vehicle: VehicleParams, frame) -> VehicleParams:
    """``vehicle`` with the force limits of every thruster ``m<n>`` whose motor ran with
    MOT_n_DIRECTION = -1 for the whole log swapped. A motor whose direction changed during
    the log keeps the file's limits. The EKF trace records the vehicle it ran with, so the
    limits used are in every run's recorded configuration."""
    dirs = log_directions(frame)
    if not dirs:
        return vehicle
    thrusters, swapped = [], False
    for t in vehicle.thrusters:
        n = int(t.name[1:]) if t.name[:1] == "m" and t.name[1:].isdigit() else None
        d = dirs.get(n) if n is not None else None
        if not isinstance(d, list) and d is not None and float(d) < 0:
            t = replace(t, max_forward_n=t.max_reverse_n, max_reverse_n=t.max_forward_n)
            swapped = True
        thrusters.append(t)
    return replace(vehicle, thrusters=tuple(thrusters)) if swapped else vehicle
