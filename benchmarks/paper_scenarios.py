"""The paper's fault-tolerant control scenarios (section V.B, Figs. 4-5), re-run in simulation.

Each scenario: dive with both vertical thrusters at u = 0, the stern thruster dies at t = 20 s,
the in-loop EKF + detector identify it, the vehicle switches to bow-only control with the
surge reference raised to 0.8 m/s, and holds z_d (0.6 m, 0.7 m) near the surface with waves,
a buoyancy error and the nose-mounted depth sensor. Printed: detection time, depth RMS error
and peak-to-peak after convergence (30 s after the switch). Then the integrator-leak study of
docs/method.md ("k_σ = 1.5 leaves ≈ 20 cm, k_σ = 1 ≈ 2 cm, k_σ = 0.5 over-corrects") on the z_d =
0.7 m scenario, plus the saturated sigmoid and no integrator at all.

    python benchmarks/paper_scenarios.py            # both scenarios + the leak study (~30 s)
    python benchmarks/paper_scenarios.py --quick    # the two scenarios only
"""

from __future__ import annotations

import argparse

from mares_logs.analysis.scenario import run_reconfiguration
from mares_logs.control.degraded_config import load_degraded_config
from mares_logs.sim.mission import resolve_mission

SCENARIOS = ("paper_bow_only_z060", "paper_bow_only_z070")
LEAK_STUDY = (
    ("k_σ = 1.5 (tanh)", {"k_sigma_per_s": 1.5}),
    ("k_σ = 1.0 (tanh, default)", {}),
    ("k_σ = 0.8 (tanh)", {"k_sigma_per_s": 0.8}),
    ("k_σ = 0.5 (tanh)", {"k_sigma_per_s": 0.5}),
    ("k_σ = 1.0 (sat)", {"sigmoid": "sat"}),
    ("no integrator (eq. 16)", {"integrator": False}),
)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="only the two scenarios")
    args = ap.parse_args()
    for name in SCENARIOS:
        _, fig, _ = run_reconfiguration(resolve_mission(name))
        print(fig.summary())
        print()
    if args.quick:
        return
    print("integrator leak on paper_bow_only_z070 (reading − z_d after convergence):")
    print(f"  {'variant':<28}{'mean cm':>9}{'RMS cm':>9}{'p-p cm':>9}{'true mean cm':>14}")
    for label, ov in LEAK_STUDY:
        cfg = load_degraded_config(overrides={**ov, "w_max_mps": 0.05})  # bound checked at 0.05 m/s
        _, fig, _ = run_reconfiguration(resolve_mission("paper_bow_only_z070"), degraded=cfg)
        r, t = fig.reading, fig.true_depth
        print(f"  {label:<28}{100 * r.mean_m:>+9.1f}{100 * r.rms_m:>9.1f}{100 * r.peak_to_peak_m:>9.1f}"
              f"{100 * t.mean_m:>+14.1f}")


if __name__ == "__main__":
    main()
