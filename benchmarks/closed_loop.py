"""Closed-loop benchmark of the in-loop supervisor (issue 19): seeded missions in the paper's
setting (dive at u = 0 to a shallow depth in waves, then hold), with waves ×0.5–2 of the paper
scenario's, model errors the controller does not know, and a fault at a random time (or none).

Per mission (seed s): fault class by s mod 4 (none, dead, reversed γ ∈ [1.5, 2.5], loss
γ ∈ [0.6, 0.9]) on the stern or the bow, onset U(15, 45) s; waves: the paper scenario's
(5 s / 3 s, 4 N / 1.5 N heave at the surface) × U(0.5, 2); buoyancy error U(0, 4) N, damping
×U(0.8, 1.25), added mass ×U(0.9, 1.1); z_d ∈ U(0.6, 3.0) m reached at t = 12 s; 100 s; the
vehicle file's sensor noise and nose lever arm.

Scored on the true state (``SimResult.truth``):

* switch: the supervisor's first reconfiguration; *false* when no fault was injected or it
  named the healthy thruster; time to reconfigure = switch − fault onset;
* held: after the last switch + 20 s (after 30 s without a switch) the noise-free sensor
  reading stays within 0.5 m of z_d (what the controller holds; the paper plots the same);
* aborted: a failsafe or the supervisor turned the thrusters off (the vehicle floats up);
* lost: the true depth ever exceeds z_d + 2 m, or at the end the vehicle is neither held nor
  surfaced (z < 0.3 m);
* per final mode: steady error (mean of reading − z_d over the last 20 s) and oscillation
  (its peak-to-peak over the last 20 s).

    python benchmarks/closed_loop.py                 # 100 missions, about 3 min on one core
    python benchmarks/closed_loop.py --quick         # 24 missions
    python benchmarks/closed_loop.py --write-readme  # also replace the README's table
"""

from __future__ import annotations

import argparse
import math
import re
import sys
from collections import defaultdict
from multiprocessing import Pool
from pathlib import Path

import numpy as np

from mares_logs.analysis.scenario import run_reconfiguration
from mares_logs.sim.mission import mission_from_dict

CLASSES = ("none", "dead", "reversed", "loss")
HOLD_M = 0.5
README = Path(__file__).resolve().parents[1] / "README.md"
BEGIN = "<!-- closed-loop-table:begin (benchmarks/closed_loop.py --write-readme) -->"
END = "<!-- closed-loop-table:end -->"


def make_mission(seed: int):
    rng = np.random.default_rng(10_000 + seed)
    cls = CLASSES[seed % 4]
    thruster = ("stern", "bow")[int(rng.integers(2))]
    onset = float(rng.uniform(15.0, 45.0))
    k_w = float(rng.uniform(0.5, 2.0))
    zd = float(rng.uniform(0.6, 3.0))
    faults = []
    if cls == "dead":
        faults = [dict(thruster=thruster, kind="dead", onset_s=onset)]
    elif cls == "reversed":
        faults = [dict(thruster=thruster, kind="reversed", onset_s=onset, gamma=float(rng.uniform(1.5, 2.5)))]
    elif cls == "loss":
        faults = [dict(thruster=thruster, kind="loss", onset_s=onset, gamma=float(rng.uniform(0.6, 0.9)))]
    plant = dict(buoyancy_delta_n=float(rng.uniform(0.0, 4.0)), damping_scale=float(rng.uniform(0.8, 1.25)),
                 added_mass_scale=float(rng.uniform(0.9, 1.1)))
    m = mission_from_dict(dict(
        name=f"closed_loop_{seed:03d}", duration_s=100.0, seed=seed,
        reference=dict(t_s=[0.0, 2.0, 12.0], depth_m=[0.1, 0.1, zd], surge_mps=[0.0, 0.0, 0.0]),
        faults=faults, plant=plant,
        waves=dict(period_s=[5.0, 3.0], heave_amplitude_n=[4.0 * k_w, 1.5 * k_w],
                   pitch_amplitude_nm=[0.6 * k_w, 0.3 * k_w])))
    return m, dict(seed=seed, cls=cls, thruster=thruster if faults else None, onset=onset if faults else None,
                   k_waves=k_w, z_d=zd)


def run_one(seed: int) -> dict:
    m, info = make_mission(seed)
    res, _, sup = run_reconfiguration(m)
    tr = res.truth
    t = tr["t_s"].to_numpy()
    z = tr["z"].to_numpy()
    zd = tr["depth_ref_m"].to_numpy()
    err = tr["depth_reading_clean_m"].to_numpy() - zd
    switches = [(ts, a) for ts, a in sup.actions if a not in ("dropped", "abort")]
    msgs = [str(x) for x in res.frame.events.loc[res.frame.events["kind"] == "message", "text"]]
    aborted = any(x.startswith("abort") for x in msgs) or any(a == "abort" for _, a in sup.actions)
    first = sup.detection
    false_switch = first is not None and (info["thruster"] is None or first.thruster != info["thruster"])
    t_last = switches[-1][0] if switches else None
    start = (t_last + 20.0) if t_last is not None else 30.0
    sel = t >= start
    held = bool(sel.any() and np.max(np.abs(err[sel])) <= HOLD_M) and not aborted
    tail = t >= t[-1] - 20.0
    lost = bool(np.any(z > zd + 2.0)) or not (held or z[-1] < 0.3)
    mode = str(res.frame.series("mode")[1][-1])
    return {**info, "switched": first is not None, "false_switch": false_switch,
            "n_switches": len(switches), "t_reconf": (first.switched_s - info["onset"])
            if first is not None and info["onset"] is not None and not false_switch else None,
            "held": held, "aborted": aborted, "lost": lost, "mode": mode,
            "steady_m": float(np.mean(err[tail])), "pp_m": float(np.ptp(err[tail])),
            "max_err_after_m": float(np.max(np.abs(err[sel]))) if sel.any() else math.nan}


def _fmt_t(v: list[float]) -> str:
    return f"{np.median(v):.1f} [{min(v):.1f}, {max(v):.1f}]" if v else "–"


def table(rows: list[dict]) -> str:
    out = ["| injected | missions | switched (right thruster) | false switches "
           "| time to reconfigure, s: median [min, max] | held within 0.5 m after it | aborted (safe) | lost |",
           "|---|---:|---:|---:|---|---:|---:|---:|"]
    by = defaultdict(list)
    for r in rows:
        by[r["cls"]].append(r)
    for cls in CLASSES + ("all",):
        rs = rows if cls == "all" else by[cls]
        if not rs:
            continue
        right = sum(r["switched"] and not r["false_switch"] for r in rs)
        fs = sum(r["false_switch"] for r in rs)
        fs_lost = sum(r["false_switch"] and r["lost"] for r in rs)
        tt = [r["t_reconf"] for r in rs if r["t_reconf"] is not None]
        out.append(f"| {cls} | {len(rs)} | {sum(r['switched'] for r in rs)} ({right}) | {fs} ({fs_lost} lost) | "
                   f"{_fmt_t(tt)} | {sum(r['held'] for r in rs)} | {sum(r['aborted'] for r in rs)} | "
                   f"{sum(r['lost'] for r in rs)} |")
    out += ["", "| final mode | missions | steady error, cm: median of abs(mean) [max] "
                "| oscillation p-p, cm: median [95th pct] | paper (Figs. 4–5) |",
            "|---|---:|---|---|---|"]
    for mode in ("normal", "bow_only", "stern_only", "other"):
        rs = [r for r in rows if r["mode"] == mode and not r["aborted"]]
        if not rs:
            continue
        se = np.abs([r["steady_m"] for r in rs]) * 100
        pp = np.array([r["pp_m"] for r in rs]) * 100
        paper = "oscillation < 10 cm" if mode == "bow_only" else ""
        out.append(f"| {mode} | {len(rs)} | {np.median(se):.1f} [{se.max():.1f}] | "
                   f"{np.median(pp):.1f} [{np.percentile(pp, 95):.1f}] | {paper} |")
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=100, help="number of missions (default 100)")
    ap.add_argument("--quick", action="store_true", help="24 missions")
    ap.add_argument("--seed0", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=1, help="worker processes (default 1)")
    ap.add_argument("--list", action="store_true", help="also print one line per mission")
    ap.add_argument("--write-readme", action="store_true", help="replace the table in README.md")
    args = ap.parse_args(argv)
    n = 24 if args.quick else args.n
    if n < 1 or args.jobs < 1:
        print("closed_loop.py: --n and --jobs must be >= 1", file=sys.stderr)
        return 2
    seeds = range(args.seed0, args.seed0 + n)
    if args.jobs > 1:
        with Pool(args.jobs) as pool:
            rows = pool.map(run_one, seeds)
    else:
        rows = [run_one(s) for s in seeds]
    if args.list:
        for r in rows:
            print(f"seed {r['seed']:3d} {r['cls']:8s} {str(r['thruster']):5s} waves ×{r['k_waves']:.2f} "
                  f"z_d {r['z_d']:.2f}: switched {r['switched']} false {r['false_switch']} mode {r['mode']} "
                  f"held {r['held']} aborted {r['aborted']} lost {r['lost']} max err {r['max_err_after_m']:.2f}")
    tab = table(rows)
    print(f"closed-loop benchmark: {n} missions, seeds {args.seed0}–{args.seed0 + n - 1}")
    print(tab)
    if args.write_readme:
        text = README.read_text(encoding="utf-8")
        if BEGIN not in text or END not in text:
            print("closed_loop.py: README.md has no closed-loop table markers", file=sys.stderr)
            return 2
        text = re.sub(re.escape(BEGIN) + r".*?" + re.escape(END), lambda _: f"{BEGIN}\n{tab}\n{END}", text,
                      flags=re.S)
        README.write_text(text, encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
