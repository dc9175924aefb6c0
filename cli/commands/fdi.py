"""``mares-analyze fdi``: thruster fault detection and identification on one log."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from mares_logs.errors import InputError

from ._common import add_fail_on, fail_on_code, print_json, want_progress

ORDER = 20


def register(sub) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "fdi", help="detect and identify a vertical-thruster fault in a log",
        description="Replay the log through the EKF with loss-of-effectiveness factors γ_s, γ_b "
                    "(docs/method.md, paper section III), compute the fault measure δ (eq. 12) and decide: "
                    "which thruster failed, when, how sure. Stretches where a thruster was idle or "
                    "signals were missing are reported as undecidable. Prints a summary (verdict first, "
                    "then filter consistency and the configuration hash); --trace writes every filter "
                    "step (state, covariance, innovations, NIS) as Parquet. --fail-on fault|mismatch|undecidable "
                    "exits 3, 4 or 5 when the verdict is that (undecidable: no stretch could be judged).",
    )
    p.add_argument("log", metavar="LOG", help="a vehicle log (MCAP, .tlog, .bin) or a saved frame (.parquet)")
    p.add_argument("--config", metavar="FILE", help="analysis TOML (default: the shipped analysis.toml)")
    p.add_argument("--vehicle", metavar="FILE", help="vehicle TOML (default: shipped MARES defaults)")
    p.add_argument("--trace", metavar="OUT.parquet", help="write the full EKF trace here")
    p.add_argument("--mode", choices=["threshold", "integrated"], help="decision mode (default: from config)")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    add_fail_on(p)
    p.set_defaults(func=run)
    return p


def _load(path: str):
    try:
        from mares_logs.ingest import load_input  # the ingest branch; logs and frames
    except ImportError:
        load_input = None
    if load_input is not None:
        return load_input(path)
    p = Path(path)
    if not p.exists():
        raise InputError(f"{p}: no such file")
    if p.suffix.lower() != ".parquet":
        raise InputError(f"{p}: log ingestion is not available in this build; give a saved frame (.parquet)")
    from mares_logs.frame import load_frame

    return load_frame(p)


def run(args) -> int:
    from mares_logs.estimation import load_analysis_config
    from mares_logs.estimation.fdi import format_summary, run_fdi
    from mares_logs.vehicle import load_vehicle

    acfg = load_analysis_config(args.config)
    vp = load_vehicle(args.vehicle)
    frame = _load(args.log)
    if not frame.meta.source_path:
        frame = frame.with_meta(source_path=str(args.log))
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
        res = run_fdi(frame, vp, acfg, mode=args.mode, progress=progress)
    finally:
        if bar is not None:
            bar.close()
    if args.trace:
        res.trace.save(args.trace)
    if args.json:
        out = res.to_dict()
        out["trace_path"] = args.trace
        print_json(out)
    else:
        print(format_summary(res))
        if args.trace:
            print(f"trace: {args.trace} ({len(res.trace)} steps)")
    return fail_on_code(args, [res.status])
