"""``mares-analyze fdi``: thruster fault detection and identification on one log."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from mares_logs.errors import InputError

from ._common import print_json, want_progress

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
                    "step (state, covariance, innovations, NIS) as Parquet.",
    )
    p.add_argument("log", metavar="LOG", help="a vehicle log (MCAP, .tlog, .bin) or a saved frame (.parquet)")
    p.add_argument("--config", metavar="FILE", help="analysis TOML (default: the shipped analysis.toml)")
    p.add_argument("--vehicle", metavar="FILE|NAME",
                   help="vehicle TOML or shipped name (mares, bluerov2, bluerov2_heavy); default: the vehicle the "
                        "log names (ArduSub FRAME_CONFIG), else MARES")
    p.add_argument("--trace", metavar="OUT.parquet", help="write the full EKF trace here")
    p.add_argument("--mode", choices=["threshold", "integrated"], help="decision mode (default: from config)")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=run)
    return p


def _load(path: str, vehicle=None):
    try:
        from mares_logs.ingest import load_input  # the ingest branch; logs and frames
    except ImportError:
        load_input = None
    if load_input is not None:
        from mares_logs.ingest import is_frame_file

        # the vehicle's thrust curve and density apply at ingest too (as in 'report')
        return load_input(path) if is_frame_file(path) else load_input(path, vehicle=vehicle)
    p = Path(path)
    if not p.exists():
        raise InputError(f"{p}: no such file")
    if p.suffix.lower() != ".parquet":
        raise InputError(f"{p}: log ingestion is not available in this build; give a saved frame (.parquet)")
    from mares_logs.frame import load_frame

    return load_frame(p)


def _suggested_vehicle(frame) -> str | None:
    """The shipped vehicle the log itself names (ArduSub FRAME_CONFIG), else None (MARES)."""
    v = ((frame.meta.extra or {}).get("ardusub") or {}).get("vehicle") or {}
    return v.get("name") or None


def _run_any_layout(args, frame, vp, acfg) -> int:
    """Vehicles without the paper's stern/bow pair: one γ per thruster (estimation.fdi_n)."""
    from mares_logs.estimation.fdi_n import format_summary_n, run_fdi_n

    res = run_fdi_n(frame, vp, acfg, mode=args.mode)
    if args.trace:
        res.trace.save(args.trace)
    if args.json:
        print_json({**res.to_dict(), "trace_path": args.trace})
    else:
        print(format_summary_n(res))
        if args.trace:
            print(f"trace: {args.trace} ({res.trace.t.size} steps)")
    return 0


def run(args) -> int:
    from mares_logs.estimation import load_analysis_config
    from mares_logs.estimation.fdi import format_summary, run_fdi
    from mares_logs.vehicle import load_vehicle

    acfg = load_analysis_config(args.config)
    # a given --vehicle (file or shipped name) applies at ingest too: thrust curve, density
    frame = _load(args.log, load_vehicle(args.vehicle) if args.vehicle else None)
    if not frame.meta.source_path:
        frame = frame.with_meta(source_path=str(args.log))
    vp = load_vehicle(args.vehicle or _suggested_vehicle(frame))
    if not (vp.has_vertical_pair and frame.has("thrust_stern_n") and frame.has("thrust_bow_n")):
        return _run_any_layout(args, frame, vp, acfg)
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
    return 0
