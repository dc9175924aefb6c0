"""``mares-analyze fdi``: thruster fault detection and identification on one log."""

from __future__ import annotations

import argparse
import sys

from ._common import add_fail_on, fail_on_code, print_json, want_progress
from ._ingest_args import add_input_arguments, load_log, progress_bar

ORDER = 20


def register(sub) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "fdi", help="detect and identify a thruster fault in a log",
        description="Replay the log through the EKF with loss-of-effectiveness factors γ_s, γ_b "
                    "(docs/method.md, paper section III; for vehicles without a stern/bow pair, one γ per "
                    "thruster of the vehicle file), compute the fault measure δ (eq. 12) and decide: "
                    "which thruster failed, when, how sure. Stretches where a thruster was idle or "
                    "signals were missing are reported as undecidable. Prints a summary (verdict first, "
                    "then filter consistency and the configuration hash); --trace writes every filter "
                    "step (state, covariance, innovations, NIS) as Parquet. --fail-on fault|mismatch|undecidable "
                    "exits 3, 4 or 5 when the verdict is that (undecidable: no stretch could be judged).",
    )
    p.add_argument("log", metavar="LOG", help="a vehicle log (MCAP, .tlog, .bin) or a saved frame (.parquet)")
    add_input_arguments(p)
    p.add_argument("--trace", metavar="OUT.parquet", help="write the full EKF trace here")
    p.add_argument("--mode", choices=["threshold", "integrated"], help="decision mode (default: from config)")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    add_fail_on(p)
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    from mares_logs.estimation import load_analysis_config
    from mares_logs.estimation.fdi import FdiResult, format_summary
    from mares_logs.estimation.fdi_n import format_summary_n
    from mares_logs.pipeline import fdi_stage, suggested_vehicle
    from mares_logs.vehicle import load_vehicle

    acfg = load_analysis_config(args.config)
    with progress_bar(want_progress(args), "reading") as prog:
        frame = load_log(args, args.log, prog)
    vp = load_vehicle(args.vehicle or suggested_vehicle(frame))
    bar = None
    progress = None
    if want_progress(args):
        from tqdm import tqdm

        bar = tqdm(total=1, desc="EKF replay", unit="step", file=sys.stderr, leave=False)

        def progress(done, total):
            bar.total = total
            bar.n = done
            bar.refresh()
    try:
        res = fdi_stage(frame, vp, acfg, mode=args.mode, progress=progress)
    finally:
        if bar is not None:
            bar.close()
    pair = isinstance(res, FdiResult)
    if args.trace:
        res.trace.save(args.trace)
    if args.json:
        if pair:
            print_json({**res.to_dict(), "trace_path": args.trace}, "fdi")
        else:
            print_json({**res.to_dict(), "trace_path": args.trace}, "fdi.any_layout")
    else:
        print(format_summary(res) if pair else format_summary_n(res))
        if args.trace:
            print(f"trace: {args.trace} ({res.trace.t.size} steps)")
    return fail_on_code(args, [res.verdict.kind])
