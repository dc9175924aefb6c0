"""``mares-analyze thresholds OUT --false-alarms-per-hour X``: the detector threshold for a chosen
false-alarm rate, from the fleet's healthy dives (not ``diagnose --fit-vehicle``, which calibrates
the vehicle model)."""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

from mares_logs.errors import InputError

from ._common import add_fleet_output_folder, fleet_output_folder, print_json

ORDER = 33


def register(sub) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "thresholds", help="set the fault detector's threshold from a fleet's healthy dives for a false-alarm rate",
        description="Read the decision statistic of the dives that `report DIR -o OUT` analysed (OUT/cache), "
                    "take the healthy ones (verdict no fault), fit an extreme-value (Gumbel) law to the critical "
                    "threshold of each block of decidable time, and set [detector] delta_threshold so that the "
                    "expected false alarms per hour of decidable time is X. Writes a complete analysis file "
                    "(load it with --config) and measures what the new threshold costs on simulated loss faults "
                    "(detection delay), next to the base threshold. This is the detector's calibration; the "
                    "vehicle model's is `diagnose --fit-vehicle`. Method: docs/fleet.md.")
    add_fleet_output_folder(p)
    p.add_argument("--false-alarms-per-hour", type=float, required=True, metavar="X",
                   help="wanted false alarms per hour of decidable healthy time")
    p.add_argument("--config", metavar="FILE", help="the analysis file the fleet was analysed with (the base: "
                   "every other setting is kept; default the shipped analysis.toml)")
    p.add_argument("--fleet-config", metavar="FILE", help="fleet settings TOML ([thresholds]; default fleet.toml)")
    p.add_argument("--all-dives", action="store_true",
                   help="calibrate on every analysed stern/bow dive, not only those whose verdict is no fault "
                        "(for a campaign known to be healthy: the no-fault selection drops dives that already "
                        "false-alarmed)")
    p.add_argument("--fault-dives", type=int, metavar="N", help="simulated faults to measure the delay on "
                   "(default [thresholds] fault_dives; 0: skip)")
    p.add_argument("-o", "--output", metavar="TOML",
                   help="analysis file to write (default: OUT/analysis-calibrated.toml)")
    p.add_argument("--json", action="store_true", help="print the calibration as JSON")
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    from mares_logs import __version__
    from mares_logs.estimation import load_analysis_config
    from mares_logs.fleet import thresholds as th
    from mares_logs.fleet.trends import load_fleet_config
    from mares_logs.outputs import write_text

    out = fleet_output_folder(args)
    fc = load_fleet_config(args.fleet_config).thresholds
    base = load_analysis_config(args.config)
    dives, skipped = th.load_statistics(out, fc.verdicts, args.all_dives)
    cal = th.calibrate(dives, base.detector, args.false_alarms_per_hour, block_s=fc.block_s,
                       min_fraction=fc.min_block_fraction, min_blocks=fc.min_blocks, skipped=skipped)
    new = th.with_threshold(base, cal.threshold)
    target = Path(args.output) if args.output else out / "analysis-calibrated.toml"
    header = (f"Analysis file written by mares-logs {__version__}: mares-analyze {shlex.join(sys.argv[1:])}\n"
              f"[detector] delta_threshold = {cal.threshold:.4f} (was {cal.base_threshold:g}) for "
              f"{cal.target_per_h:g} false alarms per decidable hour ({cal.mode} mode), from {cal.blocks} blocks of "
              f"{cal.block_s:g} s in {cal.dives} healthy dives ({cal.hours:.2f} h; Gumbel loc {cal.loc:.4f}, "
              f"scale {cal.scale:.4f}); docs/fleet.md. Every other value is the base file's "
              f"({base.source or 'shipped analysis.toml'}).")
    write_text(target, th.analysis_toml(new, header), what="analysis file")
    load_analysis_config(target)  # what was written loads back
    n = fc.fault_dives if args.fault_dives is None else args.fault_dives
    if n < 0:
        raise InputError(f"--fault-dives {n}: must be at least 0")
    cost = th.fault_delays({"base": base, "calibrated": new}, n, fc.fault_gamma, fc.fault_seed0) if n else {}
    if args.json:
        print_json({"config": str(target), "calibration": cal.to_dict(), "delay": cost}, "thresholds")
        return 0
    print(f"[detector] delta_threshold {cal.base_threshold:g} -> {cal.threshold:.4f} for {cal.target_per_h:g} false "
          f"alarms per hour ({cal.mode} mode; {cal.blocks} blocks of {cal.block_s:g} s from {cal.dives} healthy dives, "
          f"{cal.hours:.2f} h; on those blocks {cal.calibration_rate_per_h:.1f}/h)")
    if skipped:
        print("not used: " + ", ".join(f"{k} {v}" for k, v in sorted(skipped.items())))
    for name, c in cost.items():
        med = "—" if c["delay_median_s"] is None else f"{c['delay_median_s']:.2f} s"
        mx = "—" if c["delay_max_s"] is None else f"{c['delay_max_s']:.2f} s"
        print(f"{name:10s}: {c['detected']}/{c['faults']} simulated {fc.fault_gamma:g} losses detected, delay median "
              f"{med}, max {mx}; {c['alarms_before_onset']} alarms before the onset")
    print(f"wrote {target} (use it with --config)")
    return 0
