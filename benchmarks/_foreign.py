"""The foreign-plant scenarios of ``fdi_accuracy.py --scenario foreign`` (issue 14).

Ranges: ``benchmarks/fdi_foreign.toml``. Every mission's plant differs from the vehicle file
(added mass, damping, thruster lag and thrust curve, sensor offsets and lever arm) and is flown
by :class:`mares_logs.sim.pid_autopilot.PitchPriorityPID`, not by the project's controller.

Classes: ``healthy`` (d), ``dead`` (a: dead or reversed while hovering or in slow transit, the
other thruster lightly loaded), ``ramp`` (b: gradual to dead over 20-60 s), ``partial`` (c: 30 %
or 50 % loss at a steady command). The loads at the onset are set through the plant's buoyancy
and CG errors (static trim: F_s + F_b = B − W, −x_s F_s − x_b F_b = x_G W) and measured on the
log (what the targets' "commanded ≥" refers to).
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np

FOREIGN_FILE = Path(__file__).with_name("fdi_foreign.toml")
CLASSES = ("healthy", "dead", "ramp", "partial")


def load_ranges(path: Path = FOREIGN_FILE) -> dict:
    with open(path, "rb") as fh:
        return tomllib.load(fh)


def jobs(n: int, seed0: int, ranges: dict) -> list[tuple[str, int]]:
    out = []
    for cls in CLASSES:
        k = int(round(ranges[cls]["missions_per_n"] * n))
        out += [(cls, seed0 + i) for i in range(k)]
    return out


def _u(rng, r):
    return float(rng.uniform(r[0], r[1]))


def _plant(rng, R) -> tuple[dict, dict]:
    p = R["plant"]
    plant = {"added_mass_scale": _u(rng, p["added_mass_scale"]), "damping_scale": _u(rng, p["damping_scale"]),
             "thruster_lag_scale": _u(rng, p["thruster_lag_scale"]),
             "stern_gain": _u(rng, p["thrust_gain"]), "bow_gain": _u(rng, p["thrust_gain"]),
             "thrust_reverse_ratio": _u(rng, p["thrust_reverse_ratio"]),
             "thrust_deadband_n": _u(rng, p["thrust_deadband_n"])}
    sensors = {"depth_offset_m": _u(rng, p["depth_offset_m"]), "pitch_offset_rad": _u(rng, p["pitch_offset_rad"]),
               "depth_x_m": _u(rng, p["depth_x_m"])}
    return plant, sensors


def make(cls: str, seed: int, vp, R: dict) -> tuple[dict, dict]:
    """(mission dict, truth) for one mission of class ``cls``."""
    rng = np.random.default_rng([seed, CLASSES.index(cls), 14])
    plant, sensors = _plant(rng, R)
    truth: dict = {"class": cls, "seed": seed, "faulty": cls != "healthy"}
    if cls == "healthy":
        H = R["healthy"]
        duration = float(H["duration_s"])
        surge = 0.0 if rng.random() < 0.3 else _u(rng, H["surge_mps"])
        t, z = [0.0], [_u(rng, (1.0, 3.0))]
        while t[-1] < duration:
            t.append(t[-1] + _u(rng, (8.0, 25.0)))
            z.append(z[-1])
            z_next = float(np.clip(z[-1] + rng.uniform(-2.5, 2.5), 1.0, 8.0))
            t.append(t[-1] + max(abs(z_next - z[-1]) / _u(rng, (0.05, 0.2)), 1.0))
            z.append(z_next)
        plant["buoyancy_delta_n"] = _u(rng, H["buoyancy_delta_n"])
        plant["cg_x_delta_m"] = _u(rng, H["cg_x_delta_m"])
        mission = {"name": f"foreign_healthy_{seed}", "duration_s": duration, "seed": seed,
                   "initial_depth_m": z[0], "initial_surge_mps": surge,
                   "reference": {"t_s": t, "depth_m": z, "surge_mps": [surge] * len(t)},
                   "plant": plant, "sensors": sensors}
        if rng.random() < H["waves_fraction"]:
            mission["waves"] = {"period_s": [_u(rng, H["wave_period_s"])],
                                "heave_amplitude_n": [_u(rng, H["wave_heave_amplitude_n"])],
                                "pitch_amplitude_nm": [_u(rng, (0.1, 0.4))]}
        truth.update(surge_mps=surge, duration_s=duration, waves="waves" in mission)
        return mission, truth
    F, C = R["fault"], R[cls]
    onset = _u(rng, F["onset_s"])
    z0 = _u(rng, F["depth_m"])
    surge = _u(rng, F["transit_surge_mps"]) if rng.random() < F["transit_fraction"] else 0.0
    thr = str(rng.choice(["stern", "bow"]))
    other = "bow" if thr == "stern" else "stern"
    load = {thr: _u(rng, C["faulty_load_n"]), other: _u(rng, C["other_load_n"])}
    # static trim that gives these commands: forces = gain × command
    Fs, Fb = load["stern"] * plant["stern_gain"], load["bow"] * plant["bow_gain"]
    pos = {t.name: t.position_m[0] for t in vp.thrusters}
    W = vp.rigid_body.mass_kg * vp.rigid_body.g_m_s2
    plant["buoyancy_delta_n"] = Fs + Fb - vp.rigid_body.buoyancy_margin_n
    plant["cg_x_delta_m"] = (-pos["stern"] * Fs - pos["bow"] * Fb) / W
    fault: dict = {"thruster": thr, "onset_s": onset}
    end = onset + float(C.get("post_fault_s", F["post_fault_s"]))
    if cls == "dead":
        if rng.random() < C["reversed_fraction"]:
            fault.update(kind="reversed", gamma=_u(rng, C["reversed_gamma"]))
        else:
            fault["kind"] = "dead"
    elif cls == "ramp":
        fault.update(kind="gradual", final_gamma=1.0, ramp_s=_u(rng, C["ramp_s"]))
        end = onset + fault["ramp_s"] + float(F["post_fault_s"])
    else:
        fault.update(kind="loss", gamma=float(rng.choice(C["gammas"])))
    mission = {"name": f"foreign_{cls}_{seed}", "duration_s": end, "seed": seed, "initial_depth_m": z0,
               "initial_surge_mps": surge, "reference": {"t_s": [0.0], "depth_m": [z0], "surge_mps": [surge]},
               "plant": plant, "sensors": sensors, "faults": [fault]}
    truth.update(fault, surge_mps=surge, duration_s=end, design_load_n=load[thr], design_other_n=load[other])
    return mission, truth
