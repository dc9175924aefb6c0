"""``mares-analyze ingest LOG -o frame.parquet|frame.csv``: log -> standard frame; ``--raw TABLE``:
one raw log table -> CSV/Parquet."""

from __future__ import annotations

import argparse
from pathlib import Path

from ._common import print_json, want_progress
from ._ingest_args import add_input_arguments, ingest_kwargs, log_kwargs, progress_bar, time_range

ORDER = 12


def register(sub) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "ingest", help="convert a log into a standard frame (Parquet or CSV), or export one raw table",
        description="Decode a log (MCAP, MAVLink .tlog, DataFlash .bin), map it to the standard "
                    "frame with a built-in preset (chosen from the log's tables and printed) or "
                    "--mapping FILE, and save it as Parquet with units, provenance and an ingest "
                    "report (what was dropped and why) in its metadata. Every other command accepts "
                    "the saved frame in place of the log. -o decides the format by its extension: "
                    ".parquet, or .csv (one row per sample time, units in the header: 'depth_m [m]'; "
                    "events and provenance only in Parquet); other extensions are refused. --raw TABLE "
                    "exports one decoded table (a topic or message type as 'info' lists it) as it is in "
                    "the log: t_s (seconds since the log's first record), t_log (the log's clock) and every "
                    "field.",
    )
    p.add_argument("log", metavar="LOG", help="log file")
    p.add_argument("-o", "--output", metavar="FILE",
                   help="output file, .parquet or .csv (default: LOG's name with .parquet, in the current "
                        "folder; with --raw: LOG.TABLE.csv)")
    p.add_argument("--raw", metavar="TABLE",
                   help="export this raw log table (topic / message type, see 'info') instead of the frame")
    add_input_arguments(p, analysis_config=False)
    p.add_argument("--json", action="store_true", help="print a machine-readable summary")
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    from mares_logs.frame import output_format, select_time, write_frame
    from mares_logs.ingest import open_log

    if args.raw:
        return _raw(args)
    out = Path(args.output) if args.output else Path(Path(args.log).stem + ".parquet")
    output_format(out)  # refuse an unknown extension before reading the log
    kw = ingest_kwargs(args)
    with progress_bar(want_progress(args), "ingesting") as prog:
        res = open_log(args.log, progress=prog, **kw)
    frame = select_time(res.table, **time_range(args))  # columns: a log -> Parquet never needs pandas
    write_frame(frame, out)
    mr = res.mapping_report
    summary = {
        "output": str(out), "format": res.format, "mapping": res.preset_name, "notes": res.notes,
        "rows": frame.n_rows, "duration_s": frame.duration_s,
        "columns": {c.column: {"source": f"{c.source}.{c.field}", "samples": c.samples_out,
                               "invalid": c.invalid, "out_of_bounds": c.out_of_bounds,
                               "transform": c.transform} for c in mr.columns},
        "not_mapped": mr.missing, "events": len(frame.events),
        "decode": res.raw_report.to_dict(),
        "time": frame.meta.ingest_report.get("time_totals", {}),
    }
    if args.json:
        print_json(summary, "ingest")
        return 0
    for note in res.notes:
        print(note)
    print(f"wrote {out}: {frame.n_rows} rows, {frame.duration_s:.1f} s, "
          f"{len(mr.columns)} columns, {len(frame.events)} events")
    for c in mr.columns:
        dropped = c.invalid + c.out_of_bounds
        print(f"  {c.column:<18} <- {c.source}.{c.field} ({c.samples_out} samples"
              + (f", {dropped} dropped" if dropped else "") + ")")
    if mr.missing:
        print(f"  not mapped: {', '.join(mr.missing)}")
    t = summary["time"]
    if any(t.values()):
        print(f"  time fixes: {t.get('backwards_steps', 0)} backwards steps sorted, "
              f"{t.get('duplicate_times', 0)} duplicate times dropped, "
              f"{t.get('nonfinite_time', 0)} non-finite times dropped, "
              f"{t.get('outlier_times', 0)} outlier times (bad timestamps) dropped")
    dec = res.raw_report
    if dec.skipped:
        print(f"  skipped while decoding: {', '.join(f'{k} {v}' for k, v in dec.skipped.items())}")
    return 0


def _raw(args) -> int:
    import re

    from mares_logs.frame import output_format
    from mares_logs.ingest.api import decode_and_select, select_raw_time
    from mares_logs.ingest.export import write_raw_table

    safe = re.sub(r"[^A-Za-z0-9_.-]+", "_", args.raw).strip("_") or "table"
    out = Path(args.output) if args.output else Path(f"{Path(args.log).stem}.{safe}.csv")
    output_format(out)
    kw = log_kwargs(args)
    kw.pop("vehicle")
    with progress_bar(want_progress(args), "decoding") as prog:
        raw, _, notes = decode_and_select(args.log, progress=prog, **kw)
    raw = select_raw_time(raw, **time_range(args))
    path, rows = write_raw_table(raw, args.raw, out)
    if args.json:
        print_json({"output": str(path), "table": args.raw, "rows": rows, "format": raw.format, "notes": notes},
                   "ingest.raw")
    else:
        print(f"wrote {path}: {rows} rows of {args.raw} ({raw.format})")
    return 0
