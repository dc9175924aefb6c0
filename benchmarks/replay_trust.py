"""Replay trust figures (issue 15): what-if switch timing, thrust residuals, NIS consistency.

Prints, on the shipped samples:

* the what-if run switching at the detection instant against the supervisor's time (detection +
  ``identify_window_s``): switch time, the largest |noise-free reading − z_d| after the switch,
  and over t > 80 s on bow_fault_hover (what the README quotes);
* the replay's model-fit verdict and thrust residuals (recorded − simulated command);
* the filter consistency of a simulated healthy hour (50 Hz) and of the fault samples: mean
  NIS/dof, the χ² bounds with and without the batch-means autocorrelation time τ.

    python benchmarks/replay_trust.py            # about a minute on 2 cores
"""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mares_logs.analysis.replay import load_replay_config, replay  # noqa: E402
from mares_logs.estimation import load_analysis_config, trace_nis_summary  # noqa: E402
from mares_logs.estimation.fdi import run_fdi  # noqa: E402
from mares_logs.ingest import load_input  # noqa: E402
from mares_logs.vehicle import load_vehicle  # noqa: E402

SAMPLES = ROOT / "sample_logs"


def what_if_timing(vp) -> None:
    print("what-if switch: at the detection vs at the supervisor's time (detection + identify_window_s)")
    for name, after in (("bow_fault_hover.mcap", 80.0), ("stern_dead_transit.mcap", None)):
        frame = load_input(SAMPLES / name)
        for how in ("detection", "supervisor"):
            rc = load_replay_config()
            rc = replace(rc, replay=replace(rc.replay, what_if_switch=how))
            wi = replay(frame, vp, "as_recorded", what_if=True, rcfg=rc).what_if
            tr = wi.result.truth
            t = tr["t_s"].to_numpy() + wi.schedule[0][0]
            reading = tr["z"].to_numpy() - vp.sensors.depth_x_m * np.sin(tr["theta"].to_numpy())
            err = np.abs(reading - tr["depth_ref_m"].to_numpy())
            t_sw = wi.schedule[-1][0]
            line = (f"  {name:26s} {how:10s} switch t = {t_sw:6.2f} s: max |reading − z_d| after it "
                    f"{100 * err[t > t_sw].max():5.1f} cm")
            if after is not None:
                late = t > after
                shallower = np.mean(reading[late] - tr["z"].to_numpy()[late])
                line += (f"; over t > {after:g} s {100 * err[late].max():4.1f} cm, true centre "
                         f"{100 * shallower:.1f} cm shallower than the reading")
            print(line)


def residuals(vp) -> None:
    print("replay model fit (as recorded): thrust residual recorded − simulated, mean / RMS [N]")
    for name in ("healthy_dive.mcap", "healthy_buoyancy_plus5n.mcap", "stern_dead_transit.mcap",
                 "bow_fault_hover.mcap", "bow_gradual_loss.mcap"):
        r = replay(load_input(SAMPLES / name), vp, "as_recorded")
        res = ", ".join(f"{x.thruster} {x.mean_n:+.2f} / {x.rms_n:.2f}" for x in r.fit.residuals)
        print(f"  {name:30s} depth RMSE {100 * r.run.comparison.whole['depth_m'].rmse:4.1f} cm; {res}; "
              f"{r.fit.verdict}")


def consistency(vp) -> None:
    from mares_logs.sim import mission_from_dict, simulate

    cfg = load_analysis_config()
    print("filter consistency: mean NIS/dof, 99 % bounds independent → with τ (batch means, "
          f"{cfg.detector.nis_batch_s:g} s batches)")
    d = 3600.0
    hour = simulate(mission_from_dict({
        "name": "healthy hour", "duration_s": d, "seed": 1,
        "reference": {"t_s": [0.0, 30.0, d / 2, d / 2 + 30], "depth_m": [0.1, 3.0, 3.0, 5.0],
                      "surge_mps": [0.0, 0.8, 0.8, 0.8]}})).frame
    for name, frame in (("simulated healthy hour", hour),
                        *((n, load_input(SAMPLES / n)) for n in ("healthy_dive.mcap", "bow_fault_hover.mcap",
                                                                 "stern_dead_transit.mcap"))):
        res = run_fdi(frame, vp, cfg)
        n, n0 = res.nis, trace_nis_summary(res.trace)
        print(f"  {name:26s} ratio {n.ratio:.3f}: [{n0.lower:.3f}, {n0.upper:.3f}] → τ = "
              f"{n.autocorrelation_time:5.2f} [{n.lower:.3f}, {n.upper:.3f}] {n.state}")


def main() -> None:
    vp = load_vehicle()
    what_if_timing(vp)
    residuals(vp)
    consistency(vp)


if __name__ == "__main__":
    main()
