"""How fast the closed-loop simulators run: a 1-hour mission at the 50 Hz control step.

Prints the wall time and the real-time factor (simulated seconds per wall second) of
``simulate`` (MARES, vertical plane) and of ``simulate_rov`` (BlueROV2 Heavy: ArduSub-like
controller, 8-motor mixer, 6-DOF model) in the same run, and of writing their files. No
peer simulator is run side by side: the figure of merit is the brief's "a 1-hour 50 Hz
mission in well under a minute".

    python benchmarks/sim_speed.py [--hours 1.0]
"""

from __future__ import annotations

import argparse
import tempfile
import time

from mares_logs import config
from mares_logs.sim import mission_from_dict, simulate
from mares_logs.sim.ardusub.loop import simulate_rov
from mares_logs.sim.ardusub.mission import RovMission
from mares_logs.sim.writers import write_logs
from mares_logs.sim.writers.ardusub_logs import write_rov_logs


def heavy_mission(T: float) -> RovMission:
    """ALT_HOLD at 3 m then 5 m, forward legs, a gradual loss on a vertical motor, waves."""
    return config.from_dict(RovMission, {
        "name": "bench_heavy", "duration_s": T, "seed": 1, "vehicle": "bluerov2_heavy",
        "reference": {"t_s": [0.0, 30.0, T / 4, T / 2, T / 2 + 30], "mode": [2, 2, 2, 2, 2],
                      "depth_m": [0.1, 3.0, 3.0, 3.0, 5.0], "forward": [0.0, 0.0, 0.4, 0.0, 0.0]},
        "faults": [{"thruster": "m7", "kind": "gradual", "onset_s": T / 3, "final_gamma": 0.6,
                    "ramp_s": T / 3}],
        "waves": {"period_s": [6.0], "heave_amplitude_n": [2.0], "pitch_amplitude_nm": [0.3]},
    }, where="bench_heavy")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--hours", type=float, default=1.0)
    args = ap.parse_args()
    T = args.hours * 3600
    m = mission_from_dict({
        "name": "bench", "duration_s": T, "seed": 1,
        "reference": {"t_s": [0.0, 30.0, T / 2, T / 2 + 30], "depth_m": [0.1, 3.0, 3.0, 5.0],
                      "surge_mps": [0.0, 0.8, 0.8, 0.8]},
        "faults": [{"thruster": "bow", "kind": "gradual", "onset_s": T / 3, "final_gamma": 0.6,
                    "ramp_s": T / 3}],
        "waves": {"period_s": [6.0], "heave_amplitude_n": [2.0], "pitch_amplitude_nm": [0.3]},
    })
    t0 = time.perf_counter()
    res = simulate(m)
    t_sim = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        write_logs(res, d)
        t_write = time.perf_counter() - t0
    print(f"mission {T:.0f} s at dt = {m.control_dt_s} s ({m.n_steps} steps)")
    print(f"simulate: {t_sim:.2f} s wall, real-time factor {T / t_sim:.0f}x, "
          f"{1e6 * t_sim / m.n_steps:.1f} µs/step")
    print(f"write mcap + tlog: {t_write:.2f} s wall")
    hm = heavy_mission(T)
    t0 = time.perf_counter()
    hres = simulate_rov(hm)
    t_sim_h = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        write_rov_logs(hres, d)
        t_write_h = time.perf_counter() - t0
    print(f"BlueROV2 Heavy: simulate_rov: {t_sim_h:.2f} s wall, real-time factor {T / t_sim_h:.0f}x, "
          f"{1e6 * t_sim_h / hm.n_steps:.1f} µs/step")
    print(f"BlueROV2 Heavy: write tlog + bin + truth: {t_write_h:.2f} s wall")
    print(f"real-time factor: MARES {T / t_sim:.0f}x, BlueROV2 Heavy {T / t_sim_h:.0f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
