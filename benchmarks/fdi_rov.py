"""FDI for any thruster layout on the built-in ArduSub ROV missions (issue 13, a first table).

Every built-in BlueROV2 / BlueROV2 Heavy mission (mares_logs/data/missions/rov/: healthy,
each fault kind on a vertical and a horizontal motor, a mis-set MOT_n_DIRECTION, a submerged
start, a low battery) is simulated with the ArduSub-like onboard controller, written as an
ArduSub DataFlash log, ingested as a real log would be (the log's own parameters, per-motor
T200 forces) and judged by the N-thruster EKF + detector with the SHIPPED vehicle file
(not calibrated: the simulator's plant is that file, so this grades the method, not the
calibration). Prints one row per mission: truth, verdict, identified thruster or ambiguity
set, detection delay.

    python benchmarks/fdi_rov.py               # all 28 missions (~3 min on 2 cores)
    python benchmarks/fdi_rov.py --only heavy  # names containing "heavy"
    python benchmarks/fdi_rov.py --seeds 3     # each mission with seeds 0..2 (new noise, phases)
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from mares_logs.estimation import load_analysis_config
from mares_logs.estimation.fdi_n import run_fdi_n
from mares_logs.ingest import load_input
from mares_logs.pipeline import suggested_vehicle
from mares_logs.sim.ardusub.mission import builtin_rov_missions, load_rov_mission
from mares_logs.sim.ardusub.samples import generate_rov_sample
from mares_logs.vehicle import load_vehicle


def judge(path: Path, seed: int | None, acfg, tmp: Path) -> dict:
    m = load_rov_mission(path)
    out = generate_rov_sample(m, tmp, formats=("bin",), seed=seed)
    frame = load_input(out.paths["bin"])
    frame = getattr(frame, "frame", frame)
    vname = suggested_vehicle(frame)
    res = run_fdi_n(frame, load_vehicle(vname), acfg)
    faults = [f for f in m.faults] if hasattr(m, "faults") else []
    truth = ", ".join(f"{f.kind} {f.thruster} @ {f.onset_s:g} s" for f in faults) or "healthy"
    if getattr(m, "ardusub", None) is not None and getattr(m.ardusub, "misset_direction", ()):
        truth += f" (MOT_DIRECTION mis-set: {list(m.ardusub.misset_direction)})"
    ev = res.detection.events
    onset = faults[0].onset_s if faults else None
    first = next((e for e in ev if onset is None or e.detected_s >= onset - 1.0), None)
    verdict = ("MISMATCH" if res.model_mismatch else "FAULT" if ev else
               "UNDECID." if res.detection.undecidable_fraction() >= 0.999 else "no fault")
    first_fault = faults[0] if faults else None
    vertical = bool(first_fault) and any(
        t.name == first_fault.thruster and abs(t.direction[2]) > 0.9 for t in load_vehicle(vname).thrusters)
    return {"mission": m.name, "seed": seed, "truth": truth, "verdict": verdict,
            "vehicle": vname, "kind": first_fault.kind if first_fault else "healthy",
            "motor": first_fault.thruster if first_fault else "", "where": (
                "vertical" if vertical else "horizontal") if first_fault else "",
            "named": (first_fault.thruster in (first.ambiguity if first else ())) if first_fault else None,
            "thruster": (first.thruster if first and len(first.ambiguity) < 2 else
                         ("/".join(first.ambiguity) if first else "")),
            "delay_s": (first.detected_s - onset) if (first and onset is not None) else None,
            "nis": res.nis_ratio, "decidable": 1 - res.detection.undecidable_fraction(),
            "reasons": "; ".join(r[:70] for r in res.mismatch_reasons)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--only", default="", help="only missions whose name contains this")
    ap.add_argument("--seeds", type=int, default=0, help="run each mission with seeds 0..N-1 (0: its own seed)")
    args = ap.parse_args()
    acfg = load_analysis_config()
    rows = []
    t0 = time.time()
    with tempfile.TemporaryDirectory() as d:
        for name, path in sorted(builtin_rov_missions().items()):
            if args.only not in name:
                continue
            for seed in (range(args.seeds) if args.seeds else [None]):
                rows.append(judge(path, seed, acfg, Path(d)))
    print(f"FDI on the built-in ArduSub ROV missions, DataFlash path, shipped vehicle files "
          f"({len(rows)} runs, {time.time() - t0:.0f} s)")
    print(f"{'mission':28s} {'truth':38s} {'verdict':9s} {'thruster':10s} {'delay':>6s} {'NIS':>5s} {'dec':>4s}")
    for r in rows:
        delay = f"{r['delay_s']:.2f}" if r["delay_s"] is not None else "-"
        print(f"{r['mission']:28s} {r['truth'][:38]:38s} {r['verdict']:9s} {r['thruster']:10s} {delay:>6s} "
              f"{r['nis']:5.2f} {r['decidable']:4.2f}" + (f"  {r['reasons']}" if r["reasons"] else ""))
    print()
    print("\n".join(summary(rows)))


def summary(rows: list[dict]) -> list[str]:
    """Per vehicle, fault kind and motor type: runs, FAULT verdicts (named right / wrong: the
    true motor alone or in the ambiguity set), MODEL MISMATCH, UNDECIDABLE."""
    out = [f"{'vehicle':15s} {'truth':9s} {'motor':10s} runs  FAULT (right/wrong)  MISMATCH  UNDECID."]
    keys = sorted({(r["vehicle"], r["kind"], r["where"]) for r in rows})
    for k in keys:
        rr = [r for r in rows if (r["vehicle"], r["kind"], r["where"]) == k]
        fault = [r for r in rr if r["verdict"] == "FAULT"]
        right = sum(1 for r in fault if r["named"])
        wrong = len(fault) - right if k[1] != "healthy" else 0
        mism = sum(r["verdict"] == "MISMATCH" for r in rr)
        und = sum(r["verdict"] == "UNDECID." for r in rr)
        out.append(f"{k[0]:15s} {k[1]:9s} {k[2]:10s} {len(rr):4d}  {len(fault):5d} ({right}/{wrong})"
                   f"{mism:13d}  {und:8d}")
    return out


if __name__ == "__main__":
    main()
