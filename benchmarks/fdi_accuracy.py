"""Accuracy of the fault detector on seeded simulated missions (issue 5, item 4).

Generates N faulty and N healthy missions with the project simulator (mares_logs.sim):
random depth profiles (ramps at 0.05–0.2 m/s, 30 % starting at the surface, 30 % with
small waves), surge speeds 0–1.2 m/s, fault onset times, kinds (dead, reversed,
loss, gradual, stuck), sizes and thrusters, and plant model errors (buoyancy ±5 N, damping
±30 %, true depth-sensor lever arm 0.4–1.0 m while the vehicle file says 0.7 m). Runs the
EKF + detector with the shipped analysis.toml (or --config) and prints, per fault kind:
detection rate (all / while the faulty thruster is commanded), identification accuracy,
detection delay mean/max, onset error; and false alarms per hour on the healthy dives.

    python benchmarks/fdi_accuracy.py                 # 50 + 50 missions, seeds 1000-1049 (held out)
    python benchmarks/fdi_accuracy.py --seed0 0       # the tuning set (seeds 0-49)
    python benchmarks/fdi_accuracy.py --quick         # 10 + 10
    python benchmarks/fdi_accuracy.py --no-bias       # the paper's state only (no bias states)
    python benchmarks/fdi_accuracy.py --scenario hover-loss [--no-bias]   # the bias states' price
    python benchmarks/fdi_accuracy.py --scenario shallow-waves   # 0.6-0.9 m in 2-4 N waves
    python benchmarks/fdi_accuracy.py --via tlog      # through a written .tlog and the ingest
    python benchmarks/fdi_accuracy.py --kind stuck --n 300 --seed0 2000   # one fault kind, many seeds

Faulty missions end 20 s after the onset: without a supervisor the normal controller keeps
using the broken thruster and the simulated vehicle eventually tumbles, which says nothing
about the detector.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace

import numpy as np

from mares_logs.estimation import load_analysis_config, trace_nis_summary
from mares_logs.sim import mission_from_dict, simulate
from mares_logs.vehicle import load_vehicle

KINDS = ("dead", "reversed", "loss", "gradual", "stuck")
KIND_WEIGHTS = (0.25, 0.25, 0.25, 0.125, 0.125)
POST_FAULT_S = 20.0
HEALTHY_S = 120.0


def make_hover_loss(seed: int, faulty: bool) -> tuple[dict, dict]:
    """The bias states' price (docs/method.md): hovering at one depth (nearly constant commands),
    a 40-80 % loss of one thruster. A constant loss on a constant command looks like a bias."""
    rng = np.random.default_rng([seed, int(faulty), 7])
    onset = float(rng.uniform(20.0, 60.0))
    z0 = float(rng.uniform(1.5, 5.0))
    mission = {"name": f"hover_{seed}", "duration_s": onset + 40.0 if faulty else 100.0, "seed": seed,
               "initial_depth_m": z0, "reference": {"t_s": [0.0], "depth_m": [z0]},
               "plant": {"buoyancy_delta_n": float(rng.uniform(-5, 5)),
                         "damping_scale": float(rng.uniform(0.7, 1.3))}}
    truth = {"seed": seed, "faulty": faulty, "surge_mps": 0.0, "duration_s": mission["duration_s"],
             "from_surface": False, "waves": False, **mission["plant"], "depth_x_m": 0.7}
    if faulty:
        f = {"thruster": str(rng.choice(["stern", "bow"])), "kind": "loss", "onset_s": onset,
             "gamma": float(rng.uniform(0.4, 0.8))}
        mission["faults"] = [f]
        truth.update(f)
    return mission, truth


def make_shallow_waves(seed: int, faulty: bool) -> tuple[dict, dict]:
    """Like the built-in healthy_waves_shallow (the paper's field tests): from the surface down
    to 0.6-0.9 m at 0.6-1.0 m/s with three 4-8 s waves of 2-4 N; faulty dives get a dead or
    reversed thruster. Measures the wave-affected rule's both sides: false alarms on the healthy
    dives, and how many real faults in the top metre become undecidable."""
    rng = np.random.default_rng([seed, int(faulty), 11])
    onset = float(rng.uniform(30.0, 90.0))
    z, u = float(rng.uniform(0.6, 0.9)), float(rng.uniform(0.6, 1.0))
    duration = onset + POST_FAULT_S if faulty else HEALTHY_S
    mission = {"name": f"waves_{seed}", "duration_s": duration, "seed": seed,
               "reference": {"t_s": [0.0, 5.0, 15.0], "depth_m": [0.1, 0.1, z], "surge_mps": [0.0, 0.0, u]},
               "plant": {"buoyancy_delta_n": float(rng.uniform(-2, 2))},
               "waves": {"period_s": [float(x) for x in rng.uniform(4.0, 8.0, 3)],
                         "heave_amplitude_n": [float(x) for x in rng.uniform(2.0, 4.0, 3)],
                         "pitch_amplitude_nm": [float(x) for x in rng.uniform(0.4, 0.8, 3)]}}
    truth = {"seed": seed, "faulty": faulty, "surge_mps": u, "duration_s": duration,
             "from_surface": True, "waves": True, "buoyancy_delta_n": mission["plant"]["buoyancy_delta_n"],
             "damping_scale": 1.0, "depth_x_m": 0.7}
    if faulty:
        kind = str(rng.choice(["dead", "reversed"]))
        f = {"thruster": str(rng.choice(["stern", "bow"])), "kind": kind, "onset_s": onset}
        if kind == "reversed":
            f["gamma"] = float(rng.uniform(1.5, 2.5))
        mission["faults"] = [f]
        truth.update(f)
    return mission, truth


def make_mission(seed: int, faulty: bool, kind: str | None = None) -> tuple[dict, dict]:
    """A random mission (as a dict for mission_from_dict) and its ground-truth summary
    (``kind``: force that fault kind instead of drawing it; the other draws are unchanged)."""
    rng = np.random.default_rng([seed, int(faulty)])
    surge = float(rng.choice([0.0, rng.uniform(0.2, 1.2)], p=[0.3, 0.7]))
    onset = float(rng.uniform(15.0, 90.0)) if faulty else None
    duration = onset + POST_FAULT_S if faulty else HEALTHY_S
    # depth waypoints held 8-20 s between 1 and 8 m, ramps at 0.05-0.2 m/s between; 30 % of
    # the dives start floating at the surface (5 s at 0.1 m, then down to the first depth)
    from_surface = bool(rng.random() < 0.3)
    z_first = float(rng.uniform(1.0, 3.0))
    if from_surface:
        t, z = [0.0, 5.0], [0.1, 0.1]
        t.append(5.0 + (z_first - 0.1) / float(rng.uniform(0.05, 0.2)))
        z.append(z_first)
    else:
        t, z = [0.0], [z_first]
    while t[-1] < duration:
        t.append(t[-1] + float(rng.uniform(8.0, 20.0)))
        z.append(z[-1])
        z_next = float(np.clip(z[-1] + rng.uniform(-2.5, 2.5), 1.0, 8.0))
        t.append(t[-1] + max(abs(z_next - z[-1]) / float(rng.uniform(0.05, 0.2)), 1.0))
        z.append(z_next)
    u_ref = [0.0 if (from_surface and tk < 5.0) else surge for tk in t]
    mission = {
        "name": f"bench_{'fault' if faulty else 'healthy'}_{seed}", "duration_s": duration, "seed": seed,
        "initial_surge_mps": 0.0 if from_surface else surge,
        "reference": {"t_s": t, "depth_m": z, "surge_mps": u_ref},
        "plant": {"buoyancy_delta_n": float(rng.uniform(-5, 5)),
                  "damping_scale": float(rng.uniform(0.7, 1.3))},
        "sensors": {"depth_x_m": float(rng.uniform(0.4, 1.0))},
    }
    if not from_surface:
        mission["initial_depth_m"] = z_first
    waves = bool(rng.random() < 0.3)
    if waves:  # small surface waves (their loads decay with depth in the simulator)
        mission["waves"] = {"period_s": [float(rng.uniform(5.0, 8.0))],
                            "heave_amplitude_n": [float(rng.uniform(0.5, 2.0))],
                            "pitch_amplitude_nm": [float(rng.uniform(0.1, 0.4))]}
    truth = {"seed": seed, "faulty": faulty, "surge_mps": surge, "duration_s": duration,
             "from_surface": from_surface, "waves": waves,
             **{k: mission["plant"][k] for k in ("buoyancy_delta_n", "damping_scale")},
             "depth_x_m": mission["sensors"]["depth_x_m"]}
    if faulty:
        drawn = str(rng.choice(KINDS, p=KIND_WEIGHTS))  # drawn even when forced: same later draws
        kind = kind or drawn
        thruster = str(rng.choice(["stern", "bow"]))
        f = {"thruster": thruster, "kind": kind, "onset_s": onset}
        if kind == "loss":
            f["gamma"] = float(rng.uniform(0.4, 0.8))
        elif kind == "reversed":
            f["gamma"] = float(rng.uniform(1.5, 2.5))
        elif kind == "gradual":
            f["final_gamma"] = 1.0
            f["ramp_s"] = float(rng.uniform(5.0, 15.0))
        elif kind == "stuck":
            f["stuck_force_n"] = float(rng.uniform(-5.0, 5.0))
        mission["faults"] = [f]
        truth.update(f)
    return mission, truth


def run_one(args) -> dict:
    seed, faulty, cfg_path, overrides, scenario, via, kind = args
    acfg = load_analysis_config(cfg_path)
    if overrides:
        acfg = replace(acfg, ekf=replace(acfg.ekf, **overrides.get("ekf", {})),
                       detector=replace(acfg.detector, **overrides.get("detector", {})))
    vp = load_vehicle()
    mission, truth = (make_hover_loss(seed, faulty) if scenario == "hover-loss"
                      else make_shallow_waves(seed, faulty) if scenario == "shallow-waves"
                      else make_mission(seed, faulty, kind))
    out = dict(truth)
    try:
        sim = simulate(mission_from_dict(mission))
    except Exception as exc:  # the simulated vehicle blew up: counted, not hidden
        out["sim_failed"] = f"{exc.__class__.__name__}: {exc}"
        return out
    frame = sim.frame
    if via != "frame":  # the whole path: write the log file, ingest it back
        import tempfile

        from mares_logs.ingest import load_input
        from mares_logs.sim.writers import write_logs

        with tempfile.TemporaryDirectory() as tmp:
            frame = load_input(write_logs(sim, tmp, formats=(via,), stem="m")[via])
    from mares_logs.estimation.fdi import run_fdi

    fdi = run_fdi(frame, vp, acfg)
    trace, res = fdi.trace, fdi.detection
    out["model_mismatch"] = fdi.model_mismatch
    out["model_fit_nis"] = fdi.model_fit.ratio
    out["hours"] = float(trace.t[-1] - trace.t[0]) / 3600
    out["nis_ratio"] = trace_nis_summary(trace).ratio
    out["events"] = [(e.thruster, e.onset_s, e.detected_s, e.peak_delta) for e in res.events]
    out["delta_max"] = float(np.nanmax(res.delta[trace.t > trace.t[0] + acfg.detector.warmup_s]))
    if faulty:
        on = truth["onset_s"]
        cmd = trace.f_stern_cmd_n if truth["thruster"] == "stern" else trace.f_bow_cmd_n
        win = (trace.t >= on) & (trace.t < on + 2.0)
        out["commanded"] = bool(np.mean(np.abs(cmd[win]) >= acfg.detector.idle_force_n) >= 0.5)
        pre = trace.t < on
        sel = pre & (trace.t > trace.t[0] + acfg.detector.warmup_s)
        out["delta_max_pre"] = float(np.nanmax(res.delta[sel])) if sel.any() else 0.0
    return out


def summarize(results: list[dict]) -> dict:
    healthy = [r for r in results if not r["faulty"] and "sim_failed" not in r]
    faulty = [r for r in results if r["faulty"] and "sim_failed" not in r]
    hours = sum(r["hours"] for r in healthy)
    fa = sum(len(r["events"]) for r in healthy)
    # alarms in faulty missions before the onset also count as false alarms
    fa_pre = sum(sum(1 for e in r["events"] if e[2] < r["onset_s"]) for r in faulty)
    hours_pre = sum(r["onset_s"] / 3600 for r in faulty)
    def med(key):
        return float(np.median([r[key] for r in healthy])) if healthy else None

    summary = {"healthy": {"missions": len(healthy), "hours": hours, "false_alarms": fa,
                           "false_alarms_per_hour": fa / hours if hours else float("nan"),
                           "false_alarm_seeds": [r["seed"] for r in healthy if r["events"]],
                           "pre_onset_false_alarms": fa_pre, "pre_onset_hours": hours_pre,
                           "delta_max_median": med("delta_max"), "nis_ratio_median": med("nis_ratio")},
               "model_mismatch_flags": sum(bool(r.get("model_mismatch")) for r in results),
               "model_fit_nis_max": max((r.get("model_fit_nis", 0.0) for r in results
                                         if "sim_failed" not in r), default=None),
               "sim_failed": [r["seed"] for r in results if "sim_failed" in r], "kinds": {}}
    for kind in KINDS:
        rs = [r for r in faulty if r["kind"] == kind]
        if not rs:
            continue
        rows = []
        for r in rs:
            ev = [e for e in r["events"] if e[2] >= r["onset_s"]]
            rows.append({"commanded": r["commanded"], "detected": bool(ev),
                         "identified": bool(ev) and ev[0][0] == r["thruster"],
                         "delay": ev[0][2] - r["onset_s"] if ev else None,
                         "onset_err": ev[0][1] - r["onset_s"] if ev else None})
        cm = [x for x in rows if x["commanded"]]
        det = [x for x in rows if x["detected"]]
        det_cm = [x for x in cm if x["detected"]]
        delays = [x["delay"] for x in det_cm]
        summary["kinds"][kind] = {
            "missions": len(rows), "commanded": len(cm), "detected": len(det),
            "detected_commanded": len(det_cm),
            "identified_commanded": sum(x["identified"] for x in det_cm),
            "identified": sum(x["identified"] for x in det),
            "delay_mean_s": float(np.mean(delays)) if delays else None,
            "delay_max_s": float(np.max(delays)) if delays else None,
            "onset_err_mean_s": float(np.mean([x["onset_err"] for x in det_cm])) if det_cm else None,
            "missed_seeds": [r["seed"] for r, x in zip(rs, rows) if x["commanded"] and not x["detected"]],
            "wrong_id_seeds": [r["seed"] for r, x in zip(rs, rows) if x["detected"] and not x["identified"]],
        }
    return summary


def _f(v, fmt="{:.2f}"):
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else fmt.format(v)


def print_summary(s: dict, elapsed: float, args) -> None:
    h = s["healthy"]
    print(f"fdi accuracy: {h['missions']} healthy + {sum(k['missions'] for k in s['kinds'].values())} faulty "
          f"missions, seeds {args.seed0}..{args.seed0 + args.n - 1}, "
          f"config {args.config or 'shipped analysis.toml'}, via {args.via}"
          f"{', all faults ' + args.kind if args.kind else ''}"
          f"{' ' + json.dumps(args.overrides) if args.overrides else ''}  ({elapsed:.0f} s)")
    print(f"healthy: {h['false_alarms']} false alarms in {h['hours']:.2f} h = "
          f"{_f(h['false_alarms_per_hour'])}/h {h['false_alarm_seeds']}; "
          f"before fault onsets: {h['pre_onset_false_alarms']} in {h['pre_onset_hours']:.2f} h; "
          f"median max δ {_f(h['delta_max_median'])}, median NIS/dof {_f(h['nis_ratio_median'], '{:.3f}')}")
    print(f"model-mismatch verdicts: {s['model_mismatch_flags']} (largest pre-event NIS/dof "
          f"{_f(s['model_fit_nis_max'])})")
    if s["sim_failed"]:
        print(f"simulation failed (not scored): seeds {s['sim_failed']}")
    print(f"{'kind':9} {'n':>3} {'cmd':>4} {'det':>4} {'det|cmd':>8} {'id|cmd':>7} {'delay mean':>10} "
          f"{'delay max':>9} {'onset err':>9}  missed (commanded) / wrong id")
    for kind, k in s["kinds"].items():
        print(f"{kind:9} {k['missions']:>3} {k['commanded']:>4} {k['detected']:>4} "
              f"{k['detected_commanded']:>4}/{k['commanded']:<3} "
              f"{k['identified_commanded']:>4}/{k['detected_commanded']:<2} "
              f"{_f(k['delay_mean_s']):>10} {_f(k['delay_max_s']):>9} {_f(k['onset_err_mean_s']):>9}  "
              f"{k['missed_seeds']} / {k['wrong_id_seeds']}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=50, help="faulty missions and as many healthy ones (default 50)")
    ap.add_argument("--seed0", type=int, default=1000,
                    help="first seed (default 1000: held out; 0 = tuning set)")
    ap.add_argument("--quick", action="store_true", help="10 + 10 missions")
    ap.add_argument("--config", help="analysis.toml (default: the shipped one)")
    ap.add_argument("--no-bias", action="store_true", help="disable the bias states")
    ap.add_argument("--mode", choices=["threshold", "integrated"], help="override the detector mode")
    ap.add_argument("--set", action="append", default=[], metavar="TABLE.KEY=VALUE",
                    help="override one config value, e.g. --set ekf.q_gamma_1_s=0.01")
    ap.add_argument("--scenario", choices=["random", "hover-loss", "shallow-waves", "foreign"], default="random",
                    help="hover-loss: hovering at one depth with a 40-80 %% loss (the bias states' price); "
                         "shallow-waves: 0.6-0.9 m at 0.6-1 m/s in 4-8 s waves of 2-4 N, dead/reversed "
                         "faults (the wave-affected rule's price); foreign: issue 14's suite (a different "
                         "plant flown by a PID autopilot: dead/reversed at hover with the other thruster lightly "
                         "loaded, ramps to dead over 20-60 s, 30/50 %% losses, 2 h healthy)")
    ap.add_argument("--via-all", action="store_true",
                    help="foreign: every mission through both the MCAP and the tlog path")
    ap.add_argument("--variants", default="default",
                    help="foreign: comma-separated analysis variants judged on the same logs: "
                         + ", ".join(VARIANTS))
    ap.add_argument("--markdown", action="store_true", help="foreign: print the tables as Markdown")
    ap.add_argument("--via", choices=["frame", "mcap", "tlog"], default="frame",
                    help="mcap/tlog: write each simulated log in that format and ingest it back")
    ap.add_argument("--kind", choices=KINDS,
                    help="every faulty mission gets this fault kind (e.g. --kind stuck --n 300)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    ov: dict = {}
    if args.no_bias:
        ov.setdefault("ekf", {})["use_bias_states"] = False
    if args.mode:
        ov.setdefault("detector", {})["mode"] = args.mode
    for s in args.set:
        key, val = s.split("=", 1)
        table, name = key.split(".", 1)
        words = ("threshold", "integrated", "abs", "hypothesis", "last", "peak", "window", "paper", "single_fault")
        ov.setdefault(table, {})[name] = val if val in words else json.loads(val)
    args.overrides = ov
    if args.scenario == "foreign":
        if args.quick:
            args.n = 15
        args.vias = ["mcap", "tlog"] if args.via_all else [args.via]
        args.variants = [v.strip() for v in args.variants.split(",") if v.strip()]
        unknown = set(args.variants) - set(VARIANTS)
        if unknown:
            ap.error(f"unknown variant(s) {sorted(unknown)}; known: {list(VARIANTS)}")
        return main_foreign(args, ov)
    if args.quick:
        args.n = 10
    jobs = [(args.seed0 + i, f, args.config, ov, args.scenario, args.via, args.kind)
            for i in range(args.n) for f in (True, False)]
    t0 = time.perf_counter()
    if args.jobs > 1:
        with ProcessPoolExecutor(args.jobs) as ex:
            results = list(ex.map(run_one, jobs, chunksize=2))
    else:
        results = [run_one(j) for j in jobs]
    s = summarize(results)
    if args.json:
        json.dump({"summary": s, "missions": results}, sys.stdout, indent=1, default=str)
        print()
    else:
        print_summary(s, time.perf_counter() - t0, args)
    return 0



# --- the foreign-plant suite (issue 14) -------------------------------------------------------
VARIANTS = {"default": {}, "paper-delta": {"detector": {"measure": "paper"}},
            "paper": {"ekf": {"use_bias_states": False}, "detector": {"measure": "paper"}},
            "no-bias": {"ekf": {"use_bias_states": False}}}
"""Analysis variants every foreign mission is judged with (same log): name -> config overrides."""


def _with(acfg, ov):
    return replace(acfg, ekf=replace(acfg.ekf, **ov.get("ekf", {})),
                   detector=replace(acfg.detector, **ov.get("detector", {})))


def run_foreign(args) -> dict:
    cls, seed, cfg_path, overrides, variants, via = args
    import _foreign

    from mares_logs.estimation.fdi import run_fdi
    from mares_logs.sim.pid_autopilot import PitchPriorityPID

    vp = load_vehicle()
    mission, truth = _foreign.make(cls, seed, vp, _foreign.load_ranges())
    out = dict(truth)
    try:
        sim = simulate(mission_from_dict(mission), controller=PitchPriorityPID(vp))
    except Exception as exc:  # the simulated vehicle blew up: counted, not hidden
        out["sim_failed"] = f"{exc.__class__.__name__}: {exc}"
        return out
    frame = sim.frame
    if via != "frame":
        import tempfile

        from mares_logs.ingest import load_input
        from mares_logs.sim.writers import write_logs

        with tempfile.TemporaryDirectory() as tmp:
            frame = load_input(write_logs(sim, tmp, formats=(via,), stem="m")[via])
    base = _with(load_analysis_config(cfg_path), overrides)
    out["variants"] = {}
    for name, ov in variants.items():
        fdi = run_fdi(frame, vp, _with(base, ov))
        tr, res = fdi.trace, fdi.detection
        v = {"events": [(e.thruster, e.onset_s, e.detected_s) for e in res.events],
             "hours": float(tr.t[-1] - tr.t[0]) / 3600, "model_mismatch": fdi.model_mismatch,
             "model_fit_nis": fdi.model_fit.ratio}
        if truth["faulty"]:
            on, thr = truth["onset_s"], truth["thruster"]
            cmd = {"stern": tr.f_stern_cmd_n, "bow": tr.f_bow_cmd_n}
            pre = (tr.t >= on - 3.0) & (tr.t < on)
            v["load_n"] = float(np.mean(np.abs(cmd[thr][pre])))
            v["other_n"] = float(np.mean(np.abs(cmd["bow" if thr == "stern" else "stern"][pre])))
            post = tr.t >= on
            v["delta_max_post"] = float(np.nanmax(res.delta[post]))
            v["stat_ratio_post"] = float(np.nanmax(res.statistic[post & res.decidable], initial=0.0)
                                         / res.decision_threshold)
            soon = post & (tr.t < on + 5.0)
            v["undecidable_post"] = float(np.mean(res.undecidable_mask[soon])) if soon.any() else 1.0
            why = sorted({u.reason.split(" (")[0] for u in res.undecidable if u.end_s > on and u.start_s < on + 5})
            v["undecidable_why"] = why
            k = int(np.searchsorted(tr.t, on + 10.0)) - 1
            v["gamma_10s"] = tr.gamma[max(k, 0)].round(2).tolist()
        out["variants"][name] = v
    return out


def summarize_foreign(results: list[dict], variant: str) -> dict:
    ok = [r for r in results if "sim_failed" not in r]
    healthy = [r for r in ok if r["class"] == "healthy"]
    faulty = [r for r in ok if r["faulty"]]
    V = [r["variants"][variant] for r in healthy]
    s = {"healthy": {"missions": len(V), "hours": sum(v["hours"] for v in V),
                     "false_alarms": sum(len(v["events"]) for v in V),
                     "false_alarm_seeds": [r["seed"] for r, v in zip(healthy, V) if v["events"]]},
         "pre_onset": {"false_alarms": 0, "hours": 0.0, "seeds": []},
         "model_mismatch": sum(r["variants"][variant]["model_mismatch"] for r in ok),
         "sim_failed": [(r["class"], r["seed"]) for r in results if "sim_failed" in r], "rows": {}}
    rows: dict[str, list] = {}
    for r in faulty:
        v = r["variants"][variant]
        on = r["onset_s"]
        pre = [e for e in v["events"] if e[2] < on]
        s["pre_onset"]["false_alarms"] += len(pre)
        s["pre_onset"]["hours"] += on / 3600
        if pre:
            s["pre_onset"]["seeds"].append((r["class"], r["seed"]))
        ev = [e for e in v["events"] if e[2] >= on]
        if r["kind"] == "loss":
            key, scope = f"loss {int(round(100 * r['gamma']))} %", v["load_n"] >= 2.0
        elif r["kind"] == "gradual":
            key, scope = "ramp to dead 20-60 s", v["load_n"] >= 0.5
        else:
            key, scope = r["kind"], v["load_n"] >= 0.5
        x = {"seed": r["seed"], "scope": scope, "detected": bool(ev),
             "identified": bool(ev) and ev[0][0] == r["thruster"], "delay": ev[0][2] - on if ev else None,
             "load": v["load_n"], "other": v["other_n"], "surge": r["surge_mps"], "thruster": r["thruster"],
             "delta_max": v["delta_max_post"], "stat_ratio": v["stat_ratio_post"],
             "und": v["undecidable_post"], "why": v["undecidable_why"], "gamma_10s": v["gamma_10s"]}
        if r["kind"] == "gradual":
            x["ramp_s"] = r["ramp_s"]
            x["gamma_at_det"] = min(1.0, x["delay"] / r["ramp_s"]) if ev else None
        rows.setdefault(key, []).append(x)
    for key in sorted(rows, key=lambda k: ("dead", "reversed", "ramp to dead 20-60 s", "loss 50 %",
                                           "loss 30 %").index(k)):
        xs = rows[key]
        sc = [x for x in xs if x["scope"]]
        det = [x for x in sc if x["detected"]]
        idd = [x for x in det if x["identified"]]
        d = [x["delay"] for x in idd]
        row = {"missions": len(xs), "in_scope": len(sc), "detected": len(det), "identified": len(idd),
               "delay_mean": float(np.mean(d)) if d else None, "delay_max": float(np.max(d)) if d else None,
               "within_2s": sum(1 for x in idd if x["delay"] <= 2.0), "misses": [x for x in sc if not x["identified"]]}
        if key.startswith("ramp"):
            row["before_0.6"] = sum(1 for x in idd if x["gamma_at_det"] < 0.6)
            g = [x["gamma_at_det"] for x in idd]
            row["gamma_at_det_max"] = float(np.max(g)) if g else None
            row["misses"] = [x for x in sc if not (x["identified"] and x["gamma_at_det"] < 0.6)]
        elif key in ("dead", "reversed"):
            row["misses"] = [x for x in sc if not (x["identified"] and x["delay"] <= 2.0)]
        s["rows"][key] = row
    return s


TARGETS = {"dead": "all ≤ 2 s, mean ≤ 1 s", "reversed": "all ≤ 2 s, mean ≤ 1 s",
           "ramp to dead 20-60 s": "all before γ = 0.6", "loss 50 %": "≥ 80 %", "loss 30 %": "≥ 50 %"}


def _miss_text(x) -> str:
    t = (f"seed {x['seed']} {x['thruster']} at {x['load']:.1f} N (other {x['other']:.1f} N, u {x['surge']:.1f}): "
         + (f"detected at {x['delay']:.1f} s" + ("" if x["identified"] else " but wrong thruster")
            if x["detected"] else "not detected")
         + f"; δ max {x['delta_max']:.1f}, statistic max {x['stat_ratio']:.2f}× threshold"
         + f", γ at +10 s {x['gamma_10s']}")
    if x["und"] > 0.2:
        t += f"; undecidable {100 * x['und']:.0f} % of the 5 s after onset ({', '.join(x['why'])})"
    return t


def print_foreign(s: dict, variant: str, markdown: bool = False) -> None:
    h, p = s["healthy"], s["pre_onset"]
    print(f"[{variant}] healthy: {h['false_alarms']} false alarms in {h['hours']:.2f} h ({h['missions']} missions) "
          f"{h['false_alarm_seeds']}; before fault onsets: {p['false_alarms']} in {p['hours']:.2f} h {p['seeds']}; "
          f"model-mismatch verdicts {s['model_mismatch']}"
          + (f"; simulation failed: {s['sim_failed']}" if s["sim_failed"] else ""))
    if markdown:
        print("| case | missions | in scope | detected + identified | ≤ 2 s / before γ 0.6 | delay mean / max "
              "| target |")
        print("|---|---|---|---|---|---|---|")
    for key, r in s["rows"].items():
        hit = r.get("before_0.6", r["within_2s"])
        dl = f"{_f(r['delay_mean'])} / {_f(r['delay_max'])} s"
        if markdown:
            print(f"| {key} | {r['missions']} | {r['in_scope']} | {r['identified']}/{r['in_scope']} | "
                  f"{hit}/{r['in_scope']} | {dl} | {TARGETS[key]} |")
        else:
            print(f"  {key:22} n {r['missions']:3}  in scope {r['in_scope']:3}  detected+identified "
                  f"{r['identified']:3}/{r['in_scope']:<3} ≤2 s/before γ0.6 {hit:3}  delay {dl}"
                  + (f"  γ at detection max {_f(r['gamma_at_det_max'])}" if "gamma_at_det_max" in r else ""))
    for key, r in s["rows"].items():
        for x in r["misses"]:
            print(f"  miss [{key}] {_miss_text(x)}")


def main_foreign(args, ov) -> int:
    import _foreign

    variants = {k: VARIANTS[k] for k in args.variants}
    jobs = [(cls, seed, args.config, ov, variants, via) for via in args.vias
            for cls, seed in _foreign.jobs(args.n, args.seed0, _foreign.load_ranges())]
    t0 = time.perf_counter()
    if args.jobs > 1:
        with ProcessPoolExecutor(args.jobs) as ex:
            results = list(ex.map(run_foreign, jobs, chunksize=1))
    else:
        results = [run_foreign(j) for j in jobs]
    n_per = len(jobs) // len(args.vias)
    if args.json:
        json.dump(results, sys.stdout, indent=1, default=str)
        print()
        return 0
    print(f"fdi accuracy, foreign plant + PID autopilot (benchmarks/fdi_foreign.toml): seeds {args.seed0}.., "
          f"--n {args.n} ({n_per} missions per path), via {', '.join(args.vias)}, config "
          f"{args.config or 'shipped analysis.toml'}{' ' + json.dumps(ov) if ov else ''} "
          f"({time.perf_counter() - t0:.0f} s)")
    for i, via in enumerate(args.vias):
        part = results[i * n_per:(i + 1) * n_per]
        for name in variants:
            print(f"--- via {via}, analysis {name} {json.dumps(variants[name]) if variants[name] else ''}")
            print_foreign(summarize_foreign(part, name), name, markdown=args.markdown)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
