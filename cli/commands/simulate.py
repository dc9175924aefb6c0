"""``mares-analyze simulate``: replay a recorded dive with a chosen controller and compare,
or run a mission (e.g. the paper's fault-tolerant control scenarios) with the in-loop
fault detection and reconfiguration."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from mares_logs.errors import ConfigError

from ._common import print_json, want_progress
from ._ingest_args import add_input_arguments, load_log, progress_bar

ORDER = 25

CONTROLLER_CHOICES = ("normal", "bow_only", "stern_only", "as_recorded")


def register(sub) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "simulate", help="replay a log with a chosen controller, or run a fault-tolerant control mission",
        description=(
            "Two uses. (1) simulate LOG: take the recorded initial state, references, surge speed and "
            "thruster health (EKF + detector on the log) and simulate the chosen controller: normal, "
            "bow_only, stern_only, or as_recorded (switching at the logged mode changes; at the detected "
            "fault if the log has no mode). Prints RMSE, maximum error, steady-state error, oscillation "
            "amplitude and settling time of depth, pitch and thruster commands, simulated vs recorded, "
            "over the whole log and per segment (split at mode changes and reference steps), the thrust "
            "residuals (recorded − simulated command, mean and RMS per thruster) and a model-fit verdict "
            "from them. --what-if adds a run that reconfigures where the in-loop supervisor would (the "
            "detection + its identification window; replay.toml what_if_switch): what a vehicle that kept its "
            "normal controller would have done; it is refused (exit 1, with the reason) when the FDI verdict "
            "does not trust its events (model mismatch) or found none. (2) simulate --mission NAME --reconfigure: "
            "run a mission with "
            "the EKF and detector inside the loop; on a detected fault the controller switches to the "
            "one-thruster mode and the surge speed is raised; prints the depth RMS error and "
            "peak-to-peak after convergence (the paper's scenarios: paper_bow_only_z060, "
            "paper_bow_only_z070)."),
        epilog="examples:\n"
               "  mares-analyze simulate dive.mcap --controller as_recorded --what-if -o sim.parquet\n"
               "  mares-analyze simulate --mission paper_bow_only_z070 --reconfigure",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("log", metavar="LOG", nargs="?",
                   help="a vehicle log (MCAP, .tlog, .bin) or a saved frame (.parquet) to replay")
    p.add_argument("--controller", choices=CONTROLLER_CHOICES, default=None,
                   help="controller to simulate (LOG: default as_recorded; --mission: default normal)")
    p.add_argument("--what-if", action="store_true",
                   help="LOG: also simulate reconfiguring at the detected fault time")
    p.add_argument("--health", choices=["healthy", "detected"],
                   help="LOG: plant thruster health (default: replay.toml, 'detected')")
    p.add_argument("--mission", metavar="NAME_OR_FILE", help="run a mission instead of replaying a log")
    p.add_argument("--reconfigure", action="store_true",
                   help="--mission: run the EKF + detector in the loop and switch controller on a fault")
    p.add_argument("--settle-s", type=float, default=30.0,
                   help="--mission: figures are computed from this long after the switch [s] (default 30)")
    p.add_argument("--config", metavar="FILE",
                   help="degraded-mode controller TOML (default: shipped controller_degraded.toml)")
    p.add_argument("--analysis", metavar="FILE", help="analysis TOML for the EKF/detector (default: shipped)")
    p.add_argument("--replay-config", metavar="FILE",
                   help="replay/compare TOML (default: shipped replay.toml)")
    p.add_argument("-o", "--output", metavar="OUT.parquet",
                   help="write the simulated signals as a frame, .parquet or .csv by extension "
                        "(what-if run: OUT.what_if.parquet)")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    add_input_arguments(p, analysis_config=False)  # --config here is the degraded-mode controller TOML
    p.set_defaults(func=run)
    return p


def _progress(args, desc: str):
    if not want_progress(args):
        return None, None
    from tqdm import tqdm

    bar = tqdm(total=1, desc=desc, unit="step", file=sys.stderr, leave=False)

    def progress(done, total):
        bar.total = total
        bar.n = done
        bar.refresh()
    return bar, progress


def _write(frame, path: Path) -> None:
    from mares_logs.frame import write_frame

    write_frame(frame, path)  # .parquet or .csv, by extension


def run(args) -> int:
    from mares_logs.control.degraded_config import load_degraded_config
    from mares_logs.estimation import load_analysis_config
    from mares_logs.vehicle import VerticalModel, load_vehicle

    if bool(args.log) == bool(args.mission):
        raise ConfigError("simulate: give either LOG (replay) or --mission NAME_OR_FILE, not both or neither")
    vp = load_vehicle(args.vehicle)
    mdl = VerticalModel.from_params(vp)
    degraded = load_degraded_config(args.config, model=mdl)
    analysis = load_analysis_config(args.analysis)
    out = Path(args.output) if args.output else None
    if out is not None:
        from mares_logs.frame import output_format

        output_format(out)  # refuse an unknown extension before simulating
    if args.mission:
        return _run_mission(args, vp, mdl, degraded, analysis, out)
    if args.reconfigure:
        raise ConfigError("simulate: --reconfigure goes with --mission (for a log use --what-if)")

    from dataclasses import replace

    from mares_logs.analysis.replay import load_replay_config, replay

    rcfg = load_replay_config(args.replay_config)
    if args.health:
        rcfg = replace(rcfg, replay=replace(rcfg.replay, health=args.health))
    with progress_bar(want_progress(args), "reading") as prog:
        frame = load_log(args, args.log, prog)
    bar, progress = _progress(args, "EKF on the log")
    try:
        res = replay(frame, vp, args.controller or "as_recorded", what_if=args.what_if, rcfg=rcfg,
                     analysis=analysis, degraded=degraded, progress=progress)
    finally:
        if bar is not None:
            bar.close()
    written = {}
    if out is not None:
        _write(res.run.simulated, out)
        written["simulated"] = str(out)
        if res.what_if is not None:
            p2 = out.with_name(out.stem + ".what_if" + (out.suffix or ".parquet"))
            _write(res.what_if.simulated, p2)
            written["what_if"] = str(p2)
    if args.json:
        print_json({**res.to_dict(), "written": written}, "simulate.replay")
    else:
        print(res.summary())
        for k, v in written.items():
            print(f"wrote {k} frame: {v}")
    if res.what_if_refused:  # asked for a what-if the FDI stage cannot back: an analysis failure (exit 1)
        print(f"mares-analyze: error: {args.log}: what-if refused: {res.what_if_refused}", file=sys.stderr)
        return 1
    return 0


def _run_mission(args, vp, mdl, degraded, analysis, out) -> int:
    from mares_logs.analysis.scenario import run_reconfiguration, scenario_figures
    from mares_logs.control.registry import build_controllers
    from mares_logs.sim.closed_loop import simulate
    from mares_logs.sim.mission import resolve_mission

    mission = resolve_mission(args.mission)
    bar, progress = _progress(args, f"simulating {mission.name}")
    try:
        if args.reconfigure:
            if args.controller not in (None, "normal"):
                raise ConfigError("simulate: --reconfigure starts with the normal controller; "
                                  "leave --controller out")
            res, fig, _ = run_reconfiguration(mission, vp, degraded, analysis, settle_s=args.settle_s,
                                              progress=progress)
        else:
            name = args.controller or "normal"
            if name == "as_recorded":
                raise ConfigError("simulate: --controller as_recorded needs a LOG")
            from dataclasses import replace

            from mares_logs.control.normal import load_gains

            ctrl = build_controllers(mdl, degraded, load_gains(overrides=mission.controller))[name]
            if hasattr(ctrl, "required_surge_mps"):
                a = mission.reference
                surge = tuple(max(v, ctrl.required_surge_mps) for v in (a.surge_mps or (0.0,) * len(a.t_s)))
                mission = replace(mission, reference=replace(a, surge_mps=surge))
            res = simulate(mission, vp, controller=ctrl, progress=progress)
            fig = scenario_figures(res, None, None, settle_s=args.settle_s)
    finally:
        if bar is not None:
            bar.close()
    if out is not None:
        _write(res.frame, out)
    if args.json:
        print_json({**fig.to_dict(), "written": str(out) if out else None}, "simulate.mission")
    else:
        print(fig.summary())
        if out is not None:
            print(f"wrote simulated frame: {out}")
    return 0
