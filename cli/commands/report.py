"""``mares-analyze report``: the post-dive HTML report of one log, or of every log in a folder."""

from __future__ import annotations

import argparse
import os
import shlex
import sys
import textwrap
import time
from pathlib import Path

from mares_logs.errors import InputError

from ._common import add_fail_on, fail_on_code, print_json, want_progress
from ._ingest_args import add_input_arguments, ingest_kwargs, progress_bar, time_range

ORDER = 30


def _paragraphs(text: str) -> str:
    return "\n\n".join(textwrap.fill(par, 88) for par in text.split("\n\n"))


def register(sub) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "report", help="write the post-dive HTML report of a log (or of every log in a folder)",
        description=_paragraphs(
                    "Ingest LOG, run thruster fault detection on it and write one self-contained HTML "
                    "file that opens offline in any browser. Its first screen answers 'was anything wrong "
                    "on this dive, what, when, how sure': the verdict (fault events with thruster, time, "
                    "γ with its 95 % interval and confidence; or MODEL MISMATCH when the filter does "
                    "not fit the log before any event (mean NIS/dof above the detector's max_nis_ratio: the "
                    "vehicle file or the signals' units/signs do not describe this vehicle, so γ and δ are "
                    "not evidence and the detector's events are shown only as not trusted); or no fault; "
                    "or the stretches that could not be judged), the mission summary and the data "
                    "quality. Then interactive plots on "
                    "one time axis (depth, pitch, thruster commands, γ_s/γ_b with bands, δ with the "
                    "threshold and detections, innovations, NIS), the effective configuration and the "
                    "provenance (tool version, sha256 of the log, configuration hash).\n\n"
                    "Given a folder, it writes a report per log (searched recursively: .mcap .tlog .bin "
                    ".parquet) and an index.html with a sortable table (log, date, duration, verdict, "
                    "faulty thruster, peak δ; a model mismatch reads 'model mismatch', never 'FAULT'); "
                    "logs that cannot be read are listed with their error and "
                    "the others still get reports (exit code 2 if any log failed, unless --fail-on found its verdict "
                    "in some log: that code wins, the failed logs are still listed).\n\n"
                    "--fail-on fault|mismatch|undecidable exits 3, 4 or 5 when the report's verdict is that "
                    "(undecidable includes too little of the dive judged and 'not analysed'); for a folder, the most "
                    "serious verdict over its logs: fault, then mismatch, then undecidable."),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("log", metavar="LOG|DIR",
                   help="a vehicle log (MCAP, .tlog, .bin, .bag, .db3, .ulg, .csv; a ROS 2 bag folder or a folder "
                        "of CSV tables), a saved frame (.parquet), or a folder of logs")
    p.add_argument("-o", "--output", metavar="OUT",
                   help="report file for one log, .html, or a folder (existing, or DIR/) to write LOGNAME.html in "
                        "(default: LOGNAME.html in the current folder); output "
                        "folder for a folder of logs (default: ./reports)")
    p.add_argument("--jobs", "-j", type=int, default=None, metavar="N",
                   help="workers of the local Dask cluster for a folder of logs (default: all cores; 1: no "
                        "cluster, one log after the other in this process)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run a folder's logs on this existing Dask cluster (e.g. tcp://host:8786); its workers "
                        "must be able to read the logs (a shared folder or an fsspec URL such as s3://…)")
    p.add_argument("--no-reports", action="store_true",
                   help="for a folder: no HTML report per log, only the results dataset and the index")
    p.add_argument("--compare", action="store_true",
                   help="also replay the dive on the vehicle model (as recorded, and reconfigured at the "
                        "detected fault) and show simulated versus recorded")
    p.add_argument("--diagnose", action="store_true",
                   help="also run the model-error diagnosis and show its findings (slower)")
    p.add_argument("--report-config", metavar="FILE",
                   help="report settings TOML: points per trace, gap factor, least share of the dive "
                        "judged before 'no fault' is claimed (default: the shipped report.toml)")
    p.add_argument("--json", action="store_true", help="print what was written as JSON")
    add_input_arguments(p)
    add_fail_on(p)
    p.set_defaults(func=run)
    return p


def _opts(args) -> dict:
    kw = ingest_kwargs(args)
    return {"vehicle": args.vehicle, "analysis": args.config, "mapping": args.mapping,
            "format": kw["format"], "decoder_options": kw["decoder_options"], "params": kw["params"],
            **time_range(args),
            "report_settings": args.report_config, "compare": args.compare, "diagnose": args.diagnose}


def _one(args, path: Path) -> int:
    from mares_logs.report import write_report
    from mares_logs.report.pipeline import analyze_log

    out = Path(args.output) if args.output else Path.cwd() / f"{path.name}.html"
    if _is_folder(args.output or ""):
        out = out / f"{path.name}.html"
    t0 = time.perf_counter()
    with progress_bar(want_progress(args), f"reading {path.name}") as progress:
        inputs = analyze_log(path, command="mares-analyze " + shlex.join(sys.argv[1:]), progress=progress,
                             **_opts(args))
    t1 = time.perf_counter()
    summary = write_report(inputs, out)
    t2 = time.perf_counter()
    if args.json:
        print_json({**summary.to_dict(), "analysis_s": t1 - t0, "write_s": t2 - t1}, "report")
    else:
        print(f"{summary.headline}")
        if summary.damaged:
            from mares_logs.report.sections import damage_line

            print(f"WARNING: {damage_line(summary.to_dict())}")
        print(f"wrote {out} (analysis {t1 - t0:.1f} s, report {t2 - t1:.1f} s)")
    return fail_on_code(args, [summary.status])


def _many(args, root: Path) -> int:
    from mares_logs.fleet.engine import list_logs
    from mares_logs.report.fleet import write_fleet

    logs = list_logs(root)
    if not logs:
        raise InputError(f"{root}: no logs found (.mcap, .tlog, .bin, .parquet)")
    out = Path(args.output) if args.output else Path.cwd() / "reports"
    bar = None
    if want_progress(args):
        from tqdm import tqdm

        bar = tqdm(total=len(logs), desc="reports", unit="log", file=sys.stderr, leave=False)

    def done(entry):
        if bar is not None:
            bar.update(1)
            bar.set_postfix_str(Path(entry.log).name[:30])

    try:
        res = write_fleet(logs, out, root=root, jobs=args.jobs, scheduler=args.scheduler,
                          reports=not args.no_reports, on_done=done, **_opts(args))
    finally:
        if bar is not None:
            bar.close()
    if args.json:
        print_json(res.to_dict(), "report.fleet")
    else:
        for e in res.entries:
            line = e.summary.get("headline", "") if e.ok else f"could not be read: {e.error}"
            if e.ok and e.summary.get("damaged"):
                line += f" [INPUT DAMAGED: {int(e.summary.get('damage_count') or 0):,} skipped" \
                        f"{', truncated' if e.summary.get('truncated') else ''}]"
            print(f"{Path(e.log).name}: {line}")
        for t in res.trends:
            if t["warning"]:
                print(f"WARNING: {t['warning']}")
        unchanged = sum(e.cached for e in res.entries)
        eng = res.engine
        where = {"serial": "in this process", "local": f"on a local Dask cluster of {eng.get('workers')} workers",
                 "scheduler": f"on the Dask cluster {eng.get('address')}"}.get(eng.get("kind"), "")
        print(f"wrote {res.index} and {res.results} ({len(res.entries) - len(res.failed)} analysed, "
              f"{unchanged} unchanged since the last run, {len(res.failed)} failed; {where}, {res.wall_s:.1f} s)")
    gate = fail_on_code(args, [e.summary.get("status", "") for e in res.entries if e.ok])
    return gate or (2 if res.failed else 0)


def run(args) -> int:
    from mares_logs.fleet.engine import is_url
    from mares_logs.paths import check_input_file

    if args.jobs is not None and args.jobs < 1:
        raise InputError(f"--jobs {args.jobs}: must be at least 1")
    if is_url(args.log):  # a folder of logs behind an fsspec URL (file://, s3://, memory://, ...)
        _check_output(args.output, fleet=True)
        return _many(args, args.log)
    path = check_input_file(args.log, allow_dir=True, what="log file")
    from mares_logs.ingest.registry import folder_decoder

    # a ROS 2 bag folder or a folder of CSV tables is one log; any other folder is a fleet
    fleet = path.is_dir() and folder_decoder(path) is None
    _check_output(args.output, fleet=fleet)  # before the log is read
    return _many(args, path) if fleet else _one(args, path)


def _is_folder(output: str) -> bool:
    """-o names a folder: an existing one, or a name ending in '/'."""
    return bool(output) and (output.endswith(("/", os.sep)) or Path(output).is_dir())


def _check_output(output: str | None, *, fleet: bool) -> None:
    """-o for one log: an .html file, or a folder (existing, or ending in '/') to write LOGNAME.html in; for a folder of
    logs: a folder (created if missing), never an existing file or an .html name."""
    from mares_logs.errors import OutputError
    from mares_logs.outputs import output_format

    if not output:
        return
    out = Path(output)
    if not fleet:
        if not _is_folder(output):
            try:
                output_format(out, (".html",), "HTML report")
            except OutputError as exc:
                raise OutputError(f"{exc}, or a folder (DIR/)") from None
        return
    if out.exists() and not out.is_dir():
        raise OutputError(f"{out}: is a file; the report of a folder of logs needs an output folder "
                          "(reports, index.html, results)")
    if out.suffix.lower() in (".html", ".htm"):
        raise OutputError(f"{out}: the report of a folder of logs writes a folder (reports, index.html, "
                          "results), not one .html file; give a folder name")
