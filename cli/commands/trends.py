"""``mares-analyze trends OUT``: γ per thruster across a fleet's dives, a fitted trend and warnings."""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

from mares_logs.errors import InputError

from ._common import add_fleet_output_folder, fleet_output_folder, print_json

ORDER = 32


def register(sub) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "trends", help="γ per thruster across a fleet's dives: fitted trend, warning with dives to a limit",
        description="Read the results dataset that `report DIR -o OUT` wrote (OUT/results) and, per vehicle and "
                    "thruster, fit a straight line to the dives' γ (mean over each dive's decidable time) in dive "
                    "order (by start time). Warn when the slope is significantly above zero ([trends] z_warn "
                    "standard errors) with the projected number of dives until γ reaches the limit. Writes "
                    "OUT/trends.html (γ against dive date with 95 % intervals and the fitted lines) unless -o says "
                    "otherwise. Exit code 6 with --fail-on-warning when a thruster is flagged.")
    add_fleet_output_folder(p)
    p.add_argument("--limit", type=float, metavar="GAMMA", help="γ at which a thruster needs service "
                   "(default: [trends] gamma_limit of the fleet settings, 0.5)")
    p.add_argument("--fleet-config", metavar="FILE", help="fleet settings TOML (default: the shipped fleet.toml)")
    p.add_argument("-o", "--output", metavar="HTML", help="the trend page (default: OUT/trends.html)")
    p.add_argument("--fail-on-warning", action="store_true", help="exit 6 when any thruster is flagged")
    p.add_argument("--json", action="store_true", help="print the trends as JSON")
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    from mares_logs.fleet.results import read_results
    from mares_logs.fleet.trends import load_fleet_config, trends_from_rows, trends_page
    from mares_logs.outputs import write_text

    out = fleet_output_folder(args)
    cfg = load_fleet_config(args.fleet_config).trends
    if args.limit is not None:
        if not 0 < args.limit <= 2:
            raise InputError(f"--limit {args.limit}: γ limit must be in (0, 2]")
        cfg = replace(cfg, gamma_limit=args.limit)
    df = read_results(out)
    trends = trends_from_rows(df, cfg)
    page = Path(args.output) if args.output else out / "trends.html"
    plotly = "plotly.min.js" if (page.parent / "plotly.min.js").is_file() else None
    write_text(page, trends_page(trends, f"γ trends: {out}", plotly_src=plotly), what="trend page")
    warnings = [t for t in trends if t.warning]
    if args.json:
        body = {"results": str(out / "results"), "page": str(page), "limit": cfg.gamma_limit,
                "dives": int(df["log"].nunique()), "warnings": [t.warning for t in warnings],
                "trends": [t.to_dict() for t in trends]}
        print_json(body, "trends")
    else:
        for t in trends:
            if t.note:
                print(f"{t.vehicle} {t.thruster}: no trend ({t.note})")
            else:
                print(f"{t.vehicle} {t.thruster}: {t.dives} dives, γ {t.slope_per_dive:+.4f}/dive ± {t.slope_se:.4f}, "
                      f"fitted {t.last_fitted:.3f} at the last dive" + (f"; WARNING: {t.warning}" if t.warning else ""))
        print(f"wrote {page} ({len(trends)} thrusters, {len(warnings)} flagged, limit γ = {cfg.gamma_limit:g})")
    return 6 if args.fail_on_warning and warnings else 0
