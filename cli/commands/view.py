"""``mares-analyze view``: a rerun recording (.rrd) of one log, optionally opened in the viewer."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ._common import print_json, want_progress
from ._ingest_args import add_input_arguments, ingest_kwargs, progress_bar, time_range

ORDER = 35


def register(sub) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "view", help="write a rerun recording (.rrd) of a log: frame, EKF, γ, δ, fault events",
        description="Ingest LOG, run thruster fault detection and write a rerun recording: the frame's "
                    "signals, the EKF states and innovations, γ_s and γ_b with their σ, δ and its "
                    "threshold, fault events and undecidable stretches, as time series on one timeline "
                    "('dive_time', seconds since log start; 'utc' too when the log has absolute time). "
                    "Entity paths are named by meaning: /nav/depth_m, /nav/pitch_rad, /thrusters/stern_n, "
                    "/ekf/gamma/stern, /fdi/delta, /fdi/events, /events ... Open the file with 'rerun FILE' "
                    "or pass --spawn.",
    )
    p.add_argument("log", metavar="LOG", help="a vehicle log (MCAP, .tlog, .bin) or a saved frame (.parquet)")
    p.add_argument("-o", "--output", metavar="OUT.rrd", help="recording file (default: LOGNAME.rrd here)")
    p.add_argument("--spawn", action="store_true",
                   help="open the recording in the rerun viewer (only where a display exists)")
    p.add_argument("--compare", action="store_true",
                   help="also replay the dive on the vehicle model and record the simulated signals "
                        "below /sim (as recorded) and /sim_2 (what-if reconfiguration)")
    p.add_argument("--json", action="store_true", help="print the entity paths and sample counts as JSON")
    add_input_arguments(p)
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    from mares_logs.outputs import output_format

    if args.output:
        output_format(args.output, (".rrd",), "rerun recording")  # before the log is read
    from mares_logs.report.pipeline import analyze_log
    from mares_logs.report.rerun_rec import display_available, spawn_viewer, write_recording

    path = Path(args.log)
    out = Path(args.output) if args.output else Path.cwd() / f"{path.stem}.rrd"
    with progress_bar(want_progress(args), f"reading {path.name}") as progress:
        kw = ingest_kwargs(args)
        inputs = analyze_log(path, vehicle=args.vehicle, analysis=args.config, mapping=args.mapping,
                             format=kw["format"], decoder_options=kw["decoder_options"], params=kw["params"],
                             **time_range(args), compare=args.compare, progress=progress)
    counts = write_recording(inputs, out)
    spawned = False
    if args.spawn:
        if display_available():
            spawn_viewer(out)
            spawned = True
        else:
            print(f"mares-analyze: note: no display here (DISPLAY/WAYLAND_DISPLAY unset); open {out} "
                  "with 'rerun FILE' on a machine with a screen", file=sys.stderr)
    v = inputs.verdict
    if args.json:
        print_json({"recording": str(out), "entities": counts, "spawned": spawned,
                    "analysis_skipped": inputs.analysis_skipped, "status": v.kind, "headline": v.text,
                    "model_mismatch": v.model_mismatch,
                    "model_fit": v.model_fit.to_dict() if inputs.fdi is not None else None,
                    "config_hash": inputs.fdi.config_hash if inputs.fdi is not None else "",
                    "verdict": v.to_dict()}, "view")
        return 0
    print(v.text)
    if inputs.analysis_skipped:
        print(f"note: {inputs.analysis_skipped}")
    print(f"wrote {out}: {len(counts)} entities, {sum(counts.values()):,} samples")
    return 0
