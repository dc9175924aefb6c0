"""``mares-analyze diagnose LOG``: what is wrong with the vehicle model, by how much, how sure."""

from __future__ import annotations

import argparse
from pathlib import Path

from ._common import print_json, want_progress
from ._ingest_args import add_input_arguments, load_log, progress_bar

ORDER = 28


def register(sub) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "diagnose",
        help="estimate vehicle-model corrections (buoyancy, trim, lever arm, damping, gains)",
        description=(
            "Estimate corrections of the vehicle model from the healthy parts of a log: buoyancy margin, "
            "pitch trim moment, depth-sensor lever arm (and offset from a surface stretch), heave and pitch "
            "damping scales, stern and bow thruster gains, lift scales; each with a 95 % interval, and "
            "warnings for what this log cannot tell apart. Method: nonlinear least squares of the "
            "vertical-plane model over short windows of the recorded data (README 'Model-error diagnosis'). "
            "Also says whether a model error or a thruster fault explains the log better, writes a "
            "corrected vehicle file (-o) and measures what it buys on a held-out part of the log "
            "(EKF innovations, NIS, false-alarm margin)."
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("log", metavar="LOG", help="log file (MCAP, .tlog, .bin) or a saved frame (.parquet)")
    add_input_arguments(p)
    p.add_argument(
        "--settings",
        metavar="FILE",
        help="diagnosis TOML (windows, identifiability, attribution; default: shipped diagnose.toml)",
    )
    p.add_argument(
        "-o",
        "--output",
        metavar="FILE",
        help="write the corrected vehicle file here (loadable with --vehicle by every command)",
    )
    p.add_argument("--json", action="store_true", help="machine-readable output on stdout")
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    from mares_logs.analysis import diagnose, header_lines, load_diagnose_config, write_corrected_vehicle
    from mares_logs.estimation import load_analysis_config
    from mares_logs.vehicle import load_vehicle

    vp = load_vehicle(args.vehicle)
    ana = load_analysis_config(args.config)
    cfg = load_diagnose_config(args.settings)
    show = want_progress(args)
    with progress_bar(show, "reading") as prog:
        frame = load_log(args, args.log, prog)
    with progress_bar(show, "diagnosing") as prog:
        diag = diagnose(frame, vp, ana, cfg, progress=prog)
    written = None
    if args.output:
        if diag.status == "ok" and diag.corrected_vehicle is not None:
            written = write_corrected_vehicle(
                args.output, vp, diag.corrected_vehicle, header_lines(diag, str(args.log))
            )
            load_vehicle(written)  # what we hand out must load
    if args.json:
        d = diag.to_dict()
        d["corrected_vehicle_file"] = str(written) if written else None
        print_json(d, "diagnose")
    else:
        print("\n".join(diag.summary_lines()))
        if written:
            print(f"corrected vehicle file: {written}")
        elif args.output:
            print(f"no corrected vehicle file written ({Path(args.output).name}): no estimates")
    return 0 if diag.status == "ok" else 1
