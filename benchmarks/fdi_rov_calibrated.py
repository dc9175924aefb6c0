"""Calibrate, then monitor: FDI on simulated BlueROV2 / BlueROV2 Heavy vehicles that are NOT
the shipped vehicle file (issue 13, item 5).

For each seeded trial a plant is drawn: buoyancy error ±10 % of the weight, all damping
× U(0.7, 1.3), all added mass × U(0.6, 1.4) (every DOF but surge, sim/disturbances.py). That
vehicle flies the calibration dive (mares_logs/data/missions/rov/*_calibration.toml) with the
ArduSub-like onboard controller; the log is written as DataFlash, ingested as a real log, and
the SHIPPED file is calibrated on it (`diagnose --fit-vehicle`: mares_logs.analysis.calibrate),
never given the plant's values. The same vehicle then flies two test missions (the built-in
dive / forward leg / turn / lateral leg / depth step, with random stick amplitudes and noise):
one healthy, one with a fault at a random time on a random motor (dead, reversed, a 30–80 %
loss, a gradual 20–60 s ramp to 80 %, stuck at a random force). Each test log is judged by the
N-thruster FDI with the calibrated file and, for comparison, with the shipped file.

    python benchmarks/fdi_rov_calibrated.py                    # 50 trials per vehicle (~15 min, 2 cores)
    python benchmarks/fdi_rov_calibrated.py --trials 5 --only heavy
    python benchmarks/fdi_rov_calibrated.py --rows            # also one line per test log

Printed: per vehicle and truth, verdict counts with each file; detection delay while the motor
is commanded (≥ 0.5 N at the onset); identification (the motor alone, or in the ambiguity set).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path

import numpy as np

VEHICLES = {"bluerov2": "rov2", "bluerov2_heavy": "heavy"}
KINDS = ("dead", "reversed", "loss", "gradual", "stuck")


def _frame(mission, tmp: Path, seed: int):
    from mares_logs.ingest import load_input
    from mares_logs.sim.ardusub.samples import generate_rov_sample

    out = generate_rov_sample(mission, tmp, formats=("bin",), seed=seed)
    fr = load_input(out.paths["bin"])
    return getattr(fr, "frame", fr)


def _scaled_reference(ref, rng):
    """The template's pilot sticks × random amplitudes (forward, yaw, lateral)."""
    out = {}
    for k in ("forward", "yaw", "lateral"):
        v = getattr(ref, k)
        if v:
            out[k] = tuple(float(np.clip(x * rng.uniform(0.5, 2.0), -0.8, 0.8)) for x in v)
    return replace(ref, **out)


def _fault(vp, rng, duration_s: float):
    from mares_logs.sim.ardusub.mission import ThrusterFault

    motor = str(rng.choice(vp.thruster_names))
    kind = str(rng.choice(KINDS))
    onset = float(rng.uniform(30.0, duration_s - 25.0))
    kw = {}
    if kind == "loss":
        kw["gamma"] = float(rng.uniform(0.3, 0.8))
    elif kind == "gradual":
        kw["final_gamma"], kw["ramp_s"] = 0.8, float(rng.uniform(20.0, 60.0))
    elif kind == "stuck":
        kw["stuck_force_n"] = float(rng.choice([-1, 1]) * rng.uniform(3.0, 10.0))
    return ThrusterFault(thruster=motor, kind=kind, onset_s=onset, **kw)


def _judge(frame, vp, acfg, fault) -> dict:
    from mares_logs.errors import MaresError
    from mares_logs.estimation.fdi_n import run_fdi_n

    try:
        res = run_fdi_n(frame, vp, acfg)
    except MaresError as exc:  # counted in the table, never stops the benchmark
        return {"verdict": "error", "nis": float("nan"), "decidable": 0.0, "named": None, "delay_s": None,
                "thruster": "", "events": [], "error": str(exc)[-120:]}
    ev = res.detection.events
    out = {"verdict": res.status, "nis": res.nis_ratio, "decidable": 1 - res.detection.undecidable_fraction(),
           "named": None, "delay_s": None, "thruster": "",
           "events": [(e.thruster, round(e.detected_s, 1), round(e.gamma, 2), round(e.gamma_ci95[0], 2),
                       round(e.peak_delta, 1), round(e.evidence_s, 1)) for e in ev]}
    if fault is not None:
        first = next((e for e in ev if e.detected_s >= fault.onset_s - 1.0), None)
        if first is not None:
            out["named"] = fault.thruster in first.ambiguity
            out["delay_s"] = first.detected_s - fault.onset_s
            out["thruster"] = "/".join(first.ambiguity)
        out["early_event"] = any(e.detected_s < fault.onset_s - 1.0 for e in ev)
    return out


def trial(vehicle: str, i: int, seed0: int) -> list[dict]:
    from mares_logs.analysis.calibrate import calibrate_vehicle
    from mares_logs.estimation import load_analysis_config
    from mares_logs.sim.ardusub.mission import builtin_rov_missions, load_rov_mission
    from mares_logs.sim.mission import PlantErrors
    from mares_logs.vehicle import load_vehicle

    rng = np.random.default_rng([seed0, i, len(vehicle)])
    shipped = load_vehicle(vehicle)
    acfg = load_analysis_config()
    W = shipped.rigid_body.W
    plant = PlantErrors(buoyancy_delta_n=float(rng.uniform(-0.1, 0.1) * W),
                        damping_scale=float(rng.uniform(0.7, 1.3)), added_mass_scale=float(rng.uniform(0.6, 1.4)))
    missions = builtin_rov_missions()
    prefix = VEHICLES[vehicle]
    rows = []
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        cal_m = replace(load_rov_mission(missions[f"{prefix}_calibration"]), plant=plant)
        cal_frame = _frame(cal_m, tmp, seed=int(rng.integers(1 << 30)))
        try:
            cal = calibrate_vehicle(cal_frame, shipped, acfg)
            cal_status = cal.status
        except Exception as exc:  # noqa: BLE001 - a benchmark row, not a crash
            cal, cal_status = None, f"error: {exc}"[:80]
        calibrated = cal.vehicle if cal is not None and cal.status == "ok" else shipped
        base = load_rov_mission(missions[f"{prefix}_healthy"])
        plant_s = f"ΔB {plant.buoyancy_delta_n:+5.1f} N, D×{plant.damping_scale:.2f}, M_A×{plant.added_mass_scale:.2f}"
        for faulty in (False, True):
            ref = _scaled_reference(base.reference, rng)
            fault = _fault(shipped, rng, base.duration_s) if faulty else None
            m = replace(base, name=f"{prefix}_{i}_{'fault' if faulty else 'healthy'}", reference=ref, plant=plant,
                        faults=(fault,) if fault else ())
            fr = _frame(m, tmp, seed=int(rng.integers(1 << 30)))
            row = {"vehicle": vehicle, "trial": i, "plant": plant_s, "calibration": cal_status,
                   "truth": "healthy" if fault is None else fault.kind,
                   "motor": fault.thruster if fault else "",
                   "where": "" if fault is None else ("vertical" if abs(shipped.thruster(fault.thruster).direction[2])
                                                      > 0.5 else "horizontal"),
                   "detail": "" if fault is None else _detail(fault), "onset_s": fault.onset_s if fault else None}
            if fault is not None:
                col = f"thrust_{fault.thruster}_n"
                t, f = fr.data["t_s"].to_numpy(), fr.data[col].to_numpy()
                win = (t >= fault.onset_s) & (t <= fault.onset_s + 2.0) & np.isfinite(f)
                row["commanded_n"] = float(np.mean(np.abs(f[win]))) if win.any() else 0.0
                after = (t >= fault.onset_s) & np.isfinite(f)
                row["loaded_after_s"] = float(np.sum(np.abs(f[after]) > 2.0) * 0.1)
            row["cal"] = _judge(fr, calibrated, acfg, fault)
            row["file"] = _judge(fr, shipped, acfg, fault)
            rows.append(row)
    return rows


def _detail(f) -> str:
    if f.kind == "loss":
        return f"{f.gamma:.0%}"
    if f.kind == "gradual":
        return f"ramp {f.ramp_s:.0f} s"
    if f.kind == "stuck":
        return f"{f.stuck_force_n:+.1f} N"
    return ""


def summary(rows: list[dict], key: str) -> list[str]:
    out = [f"{'vehicle':15s} {'truth':9s} {'motor':10s} runs  no_fault  FAULT (named/wrong)  MISMATCH  UNDECID."
           f"  error  delay≤2 s (commanded)  mean delay"]
    groups = sorted({(r["vehicle"], r["truth"], r["where"]) for r in rows})
    for g in groups:
        rr = [r for r in rows if (r["vehicle"], r["truth"], r["where"]) == g]
        v = [r[key] for r in rr]
        fault = [x for x in v if x["verdict"] == "fault"]
        named = sum(1 for x in fault if x["named"])
        wrong = len(fault) - named if g[1] != "healthy" else 0
        line = (f"{g[0]:15s} {g[1]:9s} {g[2]:10s} {len(rr):4d}  {sum(x['verdict'] == 'no_fault' for x in v):8d}  "
                f"{len(fault):5d} ({named}/{wrong})      {sum(x['verdict'] == 'model_mismatch' for x in v):8d}  "
                f"{sum(x['verdict'] == 'undecidable' for x in v):8d}  {sum(x['verdict'] == 'error' for x in v):5d}")
        if g[1] in ("dead", "reversed"):
            cmd = [r for r in rr if r.get("commanded_n", 0) >= 0.5]
            fast = sum(1 for r in cmd if r[key]["delay_s"] is not None and r[key]["delay_s"] <= 2.0 and r[key]["named"])
            d = [r[key]["delay_s"] for r in cmd if r[key]["delay_s"] is not None]
            line += f"  {fast:3d}/{len(cmd):<3d}             " + (f"{np.mean(d):5.2f} s" if d else "    -")
        out.append(line)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--trials", type=int, default=50, help="trials per vehicle (each: one healthy, one faulty)")
    ap.add_argument("--only", default="", help="only vehicles whose name contains this")
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--rows", action="store_true", help="one line per test log")
    args = ap.parse_args()
    t0 = time.time()
    tasks = [(v, i, args.seed) for v in VEHICLES if args.only in v for i in range(args.trials)]
    rows: list[dict] = []
    with ProcessPoolExecutor(max_workers=args.jobs) as ex:
        for part in ex.map(trial, *zip(*tasks)):
            rows += part
    print(f"Calibrate, then monitor: {len(tasks)} simulated vehicles (plant ≠ shipped file), {len(rows)} test logs "
          f"through the DataFlash path, {time.time() - t0:.0f} s")
    print(f"calibration status: {sum(r['calibration'] == 'ok' for r in rows) // 2}/{len(tasks)} ok")
    if args.rows:
        for r in rows:
            c, f = r["cal"], r["file"]
            dl = f"{c['delay_s']:.1f}" if c["delay_s"] is not None else "-"
            print(f"{r['vehicle']:15s} {r['trial']:3d} {r['plant']:34s} {r['truth']:8s} {r['motor']:3s} "
                  f"{r['detail']:10s} onset {r['onset_s'] or 0:5.1f} cmd {r.get('commanded_n', 0):4.1f} N | "
                  f"calibrated: {c['verdict']:14s} {c['thruster']:12s} {dl:>5s} NIS {c['nis']:.2f} | "
                  f"shipped: {f['verdict']}  events {c['events'][:3]}")
    print("\nwith the CALIBRATED file (fitted on a separate healthy calibration dive of the same vehicle):")
    print("\n".join(summary(rows, "cal")))
    print("\nwith the SHIPPED file (what a new user gets without calibrating):")
    print("\n".join(summary(rows, "file")))


if __name__ == "__main__":
    main()
