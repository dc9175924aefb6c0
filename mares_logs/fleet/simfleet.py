"""Simulated dives for the fleet tests, the threshold calibration's delay figure and the scale
benchmark: MARES missions of depth ramps (0.2 m/s) between holds at 1–6 m at a 0.5–1 m/s surge,
so that both vertical thrusters work and γ is observable, optionally with a loss fault
(``[[faults]] kind = "loss"``) of a given size from a given time."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def dive_mission(seed: int, duration_s: float, *, loss: float = 0.0, thruster: str = "stern", onset_s: float = 0.0
                 ) -> dict:
    """The mission table (for :func:`mares_logs.sim.mission_from_dict`) of one seeded dive."""
    rng = np.random.default_rng([seed, 18])
    t, z = [0.0], [2.0]
    while t[-1] < duration_s:
        t.append(t[-1] + float(rng.uniform(4.0, 8.0)))
        z.append(z[-1])
        zn = float(np.clip(z[-1] + rng.uniform(-2.0, 2.0), 1.0, 6.0))
        t.append(t[-1] + max(abs(zn - z[-1]) / 0.2, 1.0))
        z.append(zn)
    u = float(rng.uniform(0.5, 1.0))
    m = {"name": f"fleet_dive_{seed}", "duration_s": float(duration_s), "seed": int(seed), "initial_depth_m": 2.0,
         "initial_surge_mps": u, "reference": {"t_s": t, "depth_m": z, "surge_mps": [u] * len(t)},
         "plant": {"buoyancy_delta_n": float(rng.uniform(-1.0, 1.0))}}
    if loss > 0:
        m["faults"] = [{"thruster": thruster, "kind": "loss", "onset_s": float(onset_s), "gamma": float(loss)}]
    return m


def simulate_dive(seed: int, duration_s: float, *, loss: float = 0.0, thruster: str = "stern", onset_s: float = 0.0,
                  start_unix_s: float | None = None):
    """The simulated frame of :func:`dive_mission` (with an absolute start time when given)."""
    from ..sim import mission_from_dict, simulate

    frame = simulate(mission_from_dict(dive_mission(seed, duration_s, loss=loss, thruster=thruster,
                                                    onset_s=onset_s))).frame
    if start_unix_s is not None:
        frame = frame.with_meta(start_time_unix_s=float(start_unix_s))
    return frame


def write_dive(path: str | Path, seed: int, duration_s: float, **kw) -> Path:
    """Simulate one dive and save it as a frame (.parquet), a log ``report DIR`` reads."""
    from ..frame import save_frame

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    save_frame(simulate_dive(seed, duration_s, **kw), path)
    return path
