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
        help="diagnosis TOML (windows, identifiability, attribution; default: shipped diagnose.toml); with "
        "--fit-vehicle the calibration TOML (default: shipped calibrate.toml)",
    )
    p.add_argument(
        "-o",
        "--output",
        metavar="FILE",
        help="write the corrected vehicle file here (loadable with --vehicle by every command)",
    )
    p.add_argument(
        "--fit-vehicle",
        action="store_true",
        help=(
            "calibrate the vehicle file on this log, which you know to be healthy (any thruster layout: "
            "BlueROV2, Heavy, MARES): buoyancy, trim, damping and added mass per measured DOF, then effective "
            "thruster gains; write it with -o and use it with `fdi --vehicle FILE` (docs/calibration.md)"
        ),
    )
    p.add_argument(
        "--span",
        metavar="START:END",
        help="with --fit-vehicle: fit only this healthy part of the log, frame time in seconds (e.g. 20:300; "
        "either side may be empty)",
    )
    p.add_argument(
        "--cross-validate",
        action="store_true",
        help="with --fit-vehicle: calibrate on the first half of the span, judge the second half with the file's and "
        "the calibrated values (NIS/dof and verdict on both halves)",
    )
    p.add_argument("--json", action="store_true", help="machine-readable output on stdout")
    p.set_defaults(func=run)
    return p


def _span(text: str | None, frame) -> tuple[float, float] | None:
    from mares_logs.errors import InputError

    if not text:
        return None
    t = frame.data["t_s"]
    try:
        a, b = text.split(":")
        lo = float(a) if a.strip() else float(t.iloc[0])
        hi = float(b) if b.strip() else float(t.iloc[-1])
    except ValueError:
        raise InputError(f"--span {text!r}: expected START:END in seconds, e.g. 20:300") from None
    if not hi > lo:
        raise InputError(f"--span {text!r}: END must be after START")
    return lo, hi


def run_fit_vehicle(args) -> int:
    from mares_logs.analysis.calibrate import calibrate_vehicle, calibration_header, halves, load_calibrate_config
    from mares_logs.analysis.vehicle_file import write_corrected_vehicle
    from mares_logs.estimation import load_analysis_config
    from mares_logs.pipeline import suggested_vehicle
    from mares_logs.vehicle import load_vehicle

    ana = load_analysis_config(args.config)
    cfg = load_calibrate_config(args.settings)
    show = want_progress(args)
    with progress_bar(show, "reading") as prog:
        frame = load_log(args, args.log, prog)
    vp = load_vehicle(args.vehicle or suggested_vehicle(frame))  # as fdi picks it
    span = _span(args.span, frame)
    holdout = None
    if args.cross_validate:
        first, second = halves(frame, span)
        span, holdout = first, second
    with progress_bar(show, "calibrating") as prog:
        cal = calibrate_vehicle(frame, vp, ana, cfg, span_s=span, holdout_s=holdout)
    written = None
    if args.output and cal.status == "ok" and cal.vehicle is not None:
        written = write_corrected_vehicle(args.output, vp, cal.vehicle, calibration_header(cal, str(args.log)))
        load_vehicle(written)  # what we hand out must load
    if args.json:
        d = cal.to_dict()
        d["vehicle_file"] = str(written) if written else None
        print_json(d, "diagnose.fit_vehicle")
    else:
        print("\n".join(cal.summary_lines()))
        if written:
            print(f"calibrated vehicle file: {written} (use it: mares-analyze fdi LOG --vehicle {written})")
        elif args.output:
            print(f"no vehicle file written ({Path(args.output).name}): no calibration")
    return 0 if cal.status == "ok" else 1


def run(args) -> int:
    if args.output:  # a vehicle file, refused before anything is read
        from mares_logs.outputs import output_format

        output_format(args.output, (".toml",), "calibrated vehicle file" if args.fit_vehicle
                      else "corrected vehicle file")
    if args.fit_vehicle:
        return run_fit_vehicle(args)
    if args.span or args.cross_validate:
        from mares_logs.errors import InputError

        raise InputError("--span and --cross-validate go with --fit-vehicle")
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
