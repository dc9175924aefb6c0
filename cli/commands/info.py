"""``mares-analyze info LOG``: what is in a log and what maps to which frame column."""

from __future__ import annotations

import argparse
import datetime as dt

from ._common import print_json, want_progress
from ._ingest_args import add_input_arguments, log_kwargs, progress_bar, time_range

ORDER = 10


def register(sub) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "info", help="describe a log: topics/messages, rates, gaps, mapping, drops",
        description="Decode a log (MCAP, MAVLink .tlog, DataFlash .bin, ROS .bag / .db3, PX4 .ulg, CSV or "
                    "Parquet tables) and report its duration, every channel (topic, message type or "
                    "table) with its schema, encoding, count, rate, first/last time and time gaps, "
                    "whether it could be decoded and why not, which "
                    "frame column each table/field maps to, what stayed unmapped, and every "
                    "record that was dropped or corrupted. Nothing is written.",
    )
    p.add_argument("log", metavar="LOG", help="log file (or a ROS 2 bag folder, a folder of CSV / Parquet tables)")
    add_input_arguments(p, analysis_config=False)
    p.add_argument("--max-tables", type=int, default=40, metavar="N",
                   help="list at most N tables and unmapped fields (default 40; --json lists all)")
    p.add_argument("--params", action="store_true",
                   help="list the log's parameters (ArduSub PARAM_VALUE / PARM: name, value) and "
                        "every change during the log with its time")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=run)
    return p


def _fmt_rate(r) -> str:
    return f"{r:8.2f} Hz" if r else "       - "


def run(args) -> int:
    from mares_logs.ingest import describe_log

    with progress_bar(want_progress(args), "reading") as prog:
        d = describe_log(args.log, progress=prog, max_fields=10_000 if args.json else 12,
                         **log_kwargs(args), **time_range(args))
    if args.json:
        if not args.params and "parameters" in d:  # the full list only when asked for
            d["parameters"] = {k: v for k, v in d["parameters"].items() if k != "values"}
        print_json(d, "info")
        return 0
    n = args.max_tables
    start = ""
    if d.get("start_time_unix_s"):
        start = ", starts " + dt.datetime.fromtimestamp(d["start_time_unix_s"], dt.UTC).strftime(
            "%Y-%m-%d %H:%M:%S UTC")
    print(f"{d['file']}: {d['format']}, {d['size_bytes'] / 1e6:.2f} MB, {d['duration_s']:.1f} s, "
          f"clock {d['clock']}{start}")
    for note in d["notes"]:
        print(f"  {note}")
    dec = d["decode"]
    skipped = ", ".join(f"{k} {v}" for k, v in dec["skipped"].items()) or "none"
    print(f"records: {dec['records_read']} read; skipped/corrupted: {skipped}")
    if dec["stopped_early"]:
        at = f" at byte {dec['stopped_at_byte']}" if dec.get("stopped_at_byte") is not None else ""
        print(f"PARTIAL FILE: stopped{at}: {dec['stop_reason']} "
              "(everything before it was read)")
    for note in dec["notes"]:
        print(f"  note: {note}")
    tables = d["tables"]
    by_name = {t["name"]: t for t in tables}
    chans = d.get("channels") or []
    listed = {c["name"] for c in chans}
    rows = [(c, by_name.get(c["name"])) for c in chans] + [(None, t) for t in tables if t["name"] not in listed]
    n_bad = sum(1 for c, _ in rows if c is not None and not c["decodable"])
    print(f"\nchannels ({len(rows)}" + (f"; {n_bad} not decoded" if n_bad else "") + "):  name, messages, rate, "
          "first-last [s], schema [encoding]")
    width = min(48, max([len(c["name"] if c else t["name"]) for c, t in rows[:n]] + [5]))
    for c, t in rows[:n]:
        if t is None:  # a channel with nothing decoded
            span = (f"{c['t_first_s']:.1f}-{c['t_last_s']:.1f}" if c.get("t_first_s") is not None else "-")
            print(f"  {c['name']:<{width}} {c['count']:8d} {_fmt_rate(c['rate_hz'])}  {span:>13}  "
                  f"{c['schema'] or '-'} [{c['encoding'] or '?'}]  NOT DECODED: {c['why_not'] or 'no messages'}")
            continue
        enc = f" [{c['encoding']}]" if c is not None and c.get("encoding") else f" [{t.get('encoding') or ''}]"
        span = (f"{t['t_first_s']:.1f}-{t['t_last_s']:.1f}" if t.get("t_first_s") is not None else "-")
        partial = ""
        if c is not None and c["why_not"]:
            partial = f"  {c['decoded']} of {c['count']} decoded: {c['why_not']}"
        gaps = ""
        if t["gaps"]:
            gaps = f"  {t['gaps']} gaps (largest {t['largest_gap_s']:.2f} s at {t['largest_gap_at_s']:.1f})"
        order = ""
        if t["backwards_steps"] or t["duplicate_times"]:
            order = f"  time back {t['backwards_steps']}x, dup {t['duplicate_times']}x"
        if t.get("time_outliers"):
            order += f"  {t['time_outliers']} bad timestamp(s) dropped"
        print(f"  {t['name']:<{width}} {t['count']:8d} {_fmt_rate(t['rate_hz'])}  {span:>13}  "
              f"{t['schema'] or '-'}{enc}{gaps}{order}{partial}")
    if len(rows) > n:
        print(f"  ... and {len(rows) - n} more (--max-tables or --json)")
    print(f"\nmapping: {d['mapping'] or 'none'}")
    for c in d["mapped"]:
        drops = []
        if c["invalid"]:
            per_field = ", ".join(f"{f} {n}" for f, n in (c.get("invalid_by_field") or {}).items() if n)
            drops.append(f"{c['invalid']} invalid" + (f" ({per_field})" if per_field else ""))
        if c["out_of_bounds"]:
            drops.append(f"{c['out_of_bounds']} out of bounds")
        extra = f"; dropped {', '.join(drops)}" if drops else ""
        note = f"; {c['note']}" if c.get("note") else ""
        print(f"  {c['column']:<18} <- {c['source']}.{c['field']}  [{c['transform']}]  "
              f"{c['samples_out']}/{c['samples_in']} samples{extra}{note}")
    for col, why in d.get("not_mapped_columns", {}).items():
        print(f"  {col:<18} not mapped: {why}")
    um = d["unmapped_tables"]
    if um:
        shown = ", ".join(um[:n])
        print(f"unmapped tables ({len(um)}): {shown}" + (" ..." if len(um) > n else ""))
    for table, fields in list(d["unmapped_fields"].items())[:n]:
        print(f"unmapped fields of {table}: {', '.join(fields[:12])}" + (" ..." if len(fields) > 12 else ""))
    if d.get("events"):
        print(f"events: {d['events']}")
    if "ardusub" in d:
        _print_ardusub(d)
    if args.params:
        _print_params(d)
    print(f"ingest would {d['ingest_would']}")
    return 0


def _print_params(d) -> None:
    p = d.get("parameters")
    if p is None:
        print("\nparameters: this mapping reads none")
        return
    print(f"\nparameters ({p['count']} from {p['source']}; first value each):")
    for name, v in p["values"].items():
        print(f"  {name:<18} {v:g}")
    print(f"parameter changes during the log ({len(p['changes'])}):")
    for c in p["changes"]:
        print(f"  t = {c['t_s']:9.3f} s  {c['name']:<18} {c['old']:g} -> {c['new']:g}")


def _print_ardusub(d) -> None:
    a = d["ardusub"]
    v = a.get("vehicle") or {}
    print(f"\nArduSub: vehicle {v.get('name') or 'unknown'} (from {v.get('from')})")
    print(f"  parameters: {d['parameters']['count']} from {d['parameters']['source']}, "
          f"{len(d['parameters']['changes'])} changes (--params lists them)")
    for x in a.get("defaults_assumed", []):
        print(f"  default assumed: {x}")
    tc = a.get("thrust_curve", {})
    volt = tc.get("voltage_v", {})
    vtxt = (f"battery {volt['median']} V median ({volt['min']}-{volt['max']}) from {tc['voltage_source']}"
            if "median" in volt else f"nominal {volt.get('nominal')} V")
    print(f"  thrust: {tc.get('curve', '?').upper()} curve at {vtxt}")
    mot = a.get("motors", {})
    for m, pm in mot.get("per_motor", {}).items():
        print(f"    m{m}: {pm['field']}  MOT_{m}_DIRECTION {pm['direction']} ({pm['direction_source']}), "
              f"PWM {pm['pwm_range_us'][0]:g}-{pm['pwm_range_us'][1]:g} µs")
    fl = a.get("fluid", {})
    print(f"  fluid: SPEC_GRAV {fl.get('spec_grav')} ({fl.get('source')}), {fl.get('pa_per_m'):g} Pa/m")
    dr = a.get("depth_reference", {})
    print(f"  depth: {dr.get('method')}" + (f"; {dr['formula']}" if dr.get("formula") else ""))
    for c in dr.get("cross_checks", []):
        print(f"    vs {c['against']}: median diff {c['median_diff_m']} m, max |diff| "
              f"{c['max_abs_diff_m']} m ({c['samples']} samples)")
    ab = dr.get("above_surface")
    if ab:
        state = (f"FLAG: {ab['samples']} of {ab['of']} samples above the surface by more than "
                 f"{ab['threshold_m']} m (min {ab['min_depth_m']} m)" if ab["flag"] else
                 f"never above the surface by more than {ab['threshold_m']} m")
        print(f"    {state}")
    pl = a.get("plausibility", {})
    for g in pl.get("mixer", []):
        print(f"  mixer check ({g.get('group', '')}): {g['result']}")
    h = pl.get("vertical_force_vs_heave", {})
    if h:
        corr = (f" (corr accel {h.get('corr_with_heave_accel')}, rate {h.get('corr_with_heave_rate')})"
                if h.get("corr_with_heave_accel") is not None else "")
        print(f"  vertical force vs heave: {h['result']}{corr}")
        for k, c in (h.get("if_reversed") or {}).items():
            print(f"    if {k} reversed: corr accel {c['corr_with_heave_accel']}, "
                  f"rate {c['corr_with_heave_rate']}")
    for n in a.get("notes", []):
        print(f"  note: {n}")
