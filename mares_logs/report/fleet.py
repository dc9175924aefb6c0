"""Many logs: one report per log, the Parquet results dataset, and an index page (``index.html``).

:func:`write_fleet` runs every log as one task of the fleet engine (:mod:`mares_logs.fleet.engine`:
a local Dask cluster, an existing one, or this process), gathered as they finish; a log that
cannot be read is listed in the index with its one-line error and gets an error row in the
dataset; the others still get their reports. Logs unchanged since the last run (same bytes,
same options) are not analysed again. The index is a sortable table (inline script, no external
JS): log, start date, duration, verdict, faulty thruster, peak δ, each row linking to its report,
then the γ trends per thruster across the dives (:mod:`mares_logs.fleet.trends`). A log on
which the filter does not fit (the FDI stage's model mismatch) reads "model mismatch", never
"FAULT", and names no faulty thruster.
"""

from __future__ import annotations

import datetime as _dt
import math
import re
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from html import escape
from pathlib import Path
from typing import Any
from urllib.parse import quote

from .. import __version__
from ..errors import InputError
from ..outputs import write_text
from . import templates
from .summary import fmt_duration

LOG_SUFFIXES = (".mcap", ".tlog", ".bin", ".parquet", ".bag", ".db3", ".ulg")
INDEX_NAME = "index.html"
INDEX_CSS = """
table.fleet { width: 100%; font-size: 13px; }
table.fleet th, table.fleet td { border-bottom: 1px solid #ddd; padding: 4px 10px 4px 0; text-align: left;
                                 vertical-align: top; }
tr.st-fault td:nth-child(4) b { color: #b00020; }
tr.st-no_fault td:nth-child(4) b { color: #1b7f3b; }
tr.st-undecidable td:nth-child(4) b { color: #a86400; }
tr.st-model_mismatch td:nth-child(4) b { color: #9a5b00; background: #fff0c8; padding: 0 3px; }
td.input-damaged b { color: #5a3400; background: #fff0c8; border: 1px solid #a86400; padding: 0 3px; }
td.input-intact { color: #1b7f3b; }
"""


@dataclass
class FleetEntry:
    log: str
    report: str = ""  # path of the written report, relative to the index
    summary: dict[str, Any] = field(default_factory=dict)
    error: str = ""
    seconds: float = 0.0
    log_hash: str = ""
    cached: bool = False  # unchanged since the last run into the same folder: not analysed again

    @property
    def ok(self) -> bool:
        return not self.error

    def to_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


@dataclass
class FleetResult:
    index: str
    entries: list[FleetEntry]
    results: str = ""  # the Parquet results dataset (folder)
    engine: dict[str, Any] = field(default_factory=dict)
    wall_s: float = 0.0
    trends: list[dict[str, Any]] = field(default_factory=list)

    @property
    def failed(self) -> list[FleetEntry]:
        return [e for e in self.entries if not e.ok]

    def to_dict(self) -> dict[str, Any]:
        return {"index": self.index, "reports": sum(e.ok for e in self.entries),
                "failed": len(self.failed), "unchanged": sum(e.cached for e in self.entries),
                "results": self.results, "engine": self.engine, "wall_s": self.wall_s,
                "trend_warnings": sum(bool(t.get("warning")) for t in self.trends),
                "damaged": sum(bool(e.summary.get("damaged")) for e in self.entries if e.ok),
                "entries": [e.to_dict() for e in self.entries]}


def find_logs(directory: str | Path) -> list[Path]:
    """Log files (and saved frames) under ``directory``, recursively, sorted; hidden files skipped."""
    directory = Path(directory)
    if not directory.is_dir():
        raise InputError(f"{directory}: not a directory")
    out = [p for p in directory.rglob("*") if p.is_file() and p.suffix.lower() in LOG_SUFFIXES
           and not any(part.startswith(".") for part in p.relative_to(directory).parts)]
    return sorted(out)


_UNSAFE = re.compile(r"[^\w.+-]")


def report_name(log: Path, root: Path) -> str:
    """Readable report file name: the log's path below root, '/' -> '__', characters other
    than letters, digits and ``._+-`` -> '_', + '.html' (see :func:`report_names` for
    unique names)."""
    try:
        rel = log.relative_to(root)
    except ValueError:
        rel = Path(log.name)
    return "__".join(_UNSAFE.sub("_", part) for part in rel.parts) + ".html"


def report_names(logs: list[Path], root: Path) -> list[str]:
    """:func:`report_name` of each log, made unique (``a/b.mcap`` and ``a__b.mcap`` both read
    ``a__b.mcap``: the second becomes ``a__b.mcap-2.html``), case-insensitively so that they
    stay distinct on case-insensitive file systems too."""
    seen: set[str] = {INDEX_NAME}
    out = []
    for log in logs:
        base = report_name(log, root)
        name, k = base, 2
        while name.lower() in seen:
            name = f"{base.removesuffix('.html')}-{k}.html"
            k += 1
        seen.add(name.lower())
        out.append(name)
    return out


def _href(name: str) -> str:
    """A link to a report beside the index: always a relative path ('./', percent-encoded),
    so a log named 'javascript:alert(1).mcap' cannot become a javascript: URL."""
    return "./" + quote(name)


def write_fleet(logs: Iterable[str | Path], out_dir: str | Path, *, root: str | Path | None = None,
                jobs: int | None = None, scheduler: str | None = None, client: Any = None, reports: bool = True,
                on_done: Callable[[FleetEntry], None] | None = None, on_start: Callable[[Any], None] | None = None,
                force_cluster: bool = False, **opts: Any) -> FleetResult:
    """Analyse every log, write a report per log, ``out_dir/results`` (the Parquet results
    dataset), the cache ``out_dir/cache`` and ``out_dir/index.html`` (mares_logs.fleet.engine).

    ``logs``: paths or fsspec URLs. ``jobs``: workers of the local Dask cluster (default all
    cores; 1 runs in this process); ``scheduler``: the address of an existing Dask cluster;
    ``client``: a ``distributed.Client`` to use. ``reports=False``: no HTML per log (the dataset
    and the index only). ``opts`` go to :func:`~mares_logs.pipeline.run_pipeline` (vehicle,
    analysis, mapping, ...; ``report_settings``). A log whose bytes and options are unchanged
    since the last run into ``out_dir`` is not analysed again. ``on_done(entry)`` is called as
    each log finishes (progress bars); ``on_start(engine)`` once the engine is up. The reports
    share one plotly.js (``out_dir/plotly.min.js``): keep it beside them when moving the folder.
    """
    from ..fleet import engine as eng
    from ..fleet.results import write_results
    from ..fleet.trends import trends_from_rows, trends_section

    logs = [str(p) for p in logs]
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    root_s = str(root) if root is not None else (str(Path(logs[0]).parent) if logs else str(out_dir))
    names = report_names([Path(p) for p in logs], Path(root_s))
    rhash = eng.run_hash(opts)
    old = eng.load_manifest(out_dir)
    manifest: dict[str, Any] = {}
    tasks = []
    for log, name in zip(logs, names):
        m = old.get(eng.log_key(log))
        fresh = (m and m.get("status") == "done" and m.get("run_hash") == rhash and m.get("reports") == reports
                 and (not reports or (out_dir / name).is_file()))
        tasks.append((log, m["log_hash"] if fresh else ""))
    if tasks and reports:
        templates.write_plotly_js(out_dir)  # one copy for all reports (they sit beside it)
    name_of = dict(zip(logs, names))
    entries: list[FleetEntry] = []
    rows: list[dict[str, Any]] = []
    stats_dir = out_dir / eng.CACHE_DIR / eng.STATS_DIR

    def take(r: dict[str, Any]) -> None:
        log, key = r["log"], eng.log_key(r["log"])
        if r["status"] == "unchanged":
            m = old[key]
            e = FleetEntry(**m["entry"])
            e.cached = True
            rows.extend(m["rows"])
            manifest[key] = m
        elif r["status"] == "done":
            name = name_of[log]
            if reports:
                (out_dir / name).write_bytes(r["html"])
            stats = ""
            if r.get("stats") is not None:
                stats_dir.mkdir(parents=True, exist_ok=True)
                (stats_dir / f"{key}.npz").write_bytes(r["stats"])
                stats = f"{eng.STATS_DIR}/{key}.npz"
            summ = dict(r["summary"])
            summ["path"] = str(out_dir / name) if reports else ""
            e = FleetEntry(log=log, report=name if reports else "", summary=summ, seconds=r["seconds"],
                           log_hash=r["log_hash"])
            rows.extend(r["rows"])
            manifest[key] = {"log": log, "log_hash": r["log_hash"], "run_hash": rhash, "status": "done",
                             "reports": reports, "stats": stats, "entry": e.to_dict(), "rows": r["rows"]}
        else:
            e = FleetEntry(log=log, error=r["error"] or "unknown error", seconds=r.get("seconds", 0.0),
                           log_hash=r.get("log_hash", ""))
            rows.extend(r["rows"])
            manifest[key] = {"log": log, "log_hash": e.log_hash, "run_hash": rhash, "status": "error",
                             "reports": reports, "stats": "", "entry": e.to_dict(), "rows": r["rows"]}
        entries.append(e)
        if on_done:
            on_done(e)

    todo = sum(not c for _, c in tasks)
    engine = eng.start_engine(jobs, todo, scheduler, client, force_cluster)
    if on_start:
        on_start(engine)
    t0 = time.perf_counter()
    try:
        eng.run_tasks(engine, tasks, opts, rhash, reports, take)
    finally:
        engine.close()
    wall = time.perf_counter() - t0
    eng.save_manifest(out_dir, manifest, {"run_hash": rhash})
    results = write_results(rows, out_dir)
    order = {p: i for i, p in enumerate(logs)}
    entries.sort(key=lambda e: order[e.log])
    trends = trends_from_rows(rows)
    index = out_dir / INDEX_NAME
    write_text(index, render_index(entries, root_s, trends_html=trends_section(trends)),
               protect=[Path(p) for p in logs if "://" not in p], what="fleet index")
    return FleetResult(index=str(index), entries=entries, results=str(results), engine=engine.to_dict(),
                       wall_s=wall, trends=[t.to_dict() for t in trends])


# -- the index page -----------------------------------------------------------------------

_STATUS_TEXT = {"fault": "FAULT", "model_mismatch": "model mismatch", "no_fault": "no fault",
                "undecidable": "undecidable", "not_analysed": "not analysed"}


def _fmt(v: Any, fmt: str) -> tuple[str, str]:
    """(shown text, sort key) of a number that may be missing."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "—", "-1"
    return format(v, fmt), repr(float(v))


def _detail(s: dict[str, Any]) -> str:
    """The verdict's text (the same line fdi, the report and --json show), then why."""
    head = s.get("headline", "")
    detail = s.get("detail", "")
    if detail:
        head += f" ({detail[:160]}{'…' if len(detail) > 160 else ''})"
    return head


def _damage_cell(s: dict[str, Any]) -> str:
    """The input column: "intact", or a flag with the count of damaged records/samples and
    the ingest's warnings (a damaged log is never shown as clean); an entry written before
    damage was recorded reads "not checked"."""
    if "damaged" not in s:
        return "<td class='input-unknown' data-sort='-1'><span class='note'>not checked</span></td>"
    if not s["damaged"]:
        return "<td class='input-intact' data-sort='0'>intact</td>"
    n = int(s.get("damage_count") or 0)
    what = [f"{n:,} skipped"] if n else []
    if s.get("truncated"):
        what.append("truncated")
    tip = "; ".join(s.get("damage") or [])
    return (f"<td class='input-damaged' data-sort='{n + 1}' data-damage-count='{n}' title='{escape(tip)}'>"
            f"<b>&#9888; DAMAGED</b> {escape(', '.join(what))}"
            f"<br><span class='note'>{escape(tip[:200])}{'…' if len(tip) > 200 else ''}</span></td>")


def render_index(entries: list[FleetEntry], root: str | Path, trends_html: str = "") -> str:
    ok = [e for e in entries if e.ok]
    bad = [e for e in entries if not e.ok]
    counts: dict[str, int] = {}
    for e in ok:
        counts[e.summary["status"]] = counts.get(e.summary["status"], 0) + 1
    rows = []
    for e in ok:
        s = e.summary
        name = Path(e.log).relative_to(root) if Path(e.log).is_relative_to(root) else Path(e.log).name
        link = (f"<a href='{escape(_href(e.report))}'>{escape(str(name))}</a>" if e.report
                else escape(str(name)))
        peak, peak_key = _fmt(s.get("peak_delta"), ".2f")
        dur = s.get("duration_s", float("nan"))
        rows.append(
            f"<tr class='st-{escape(s['status'])}'>"
            f"<td>{link}</td>"
            f"<td>{escape(s.get('start_utc') or '—')}</td>"
            f"<td data-sort='{dur!r}'>{escape(fmt_duration(dur))}</td>"
            f"<td data-sort='{escape(s['status'])}'>"
            f"<b>{escape(_STATUS_TEXT.get(s['status'], s['status']))}</b>"
            f" <span class='note'>{escape(_detail(s))}</span></td>"
            f"<td>{escape(', '.join(s.get('faulty_thrusters') or []) or '—')}</td>"
            f"<td data-sort='{peak_key}'>{peak}</td>{_damage_cell(s)}</tr>")
    table = ("<table class='fleet sortable'><thead><tr><th>log</th><th>start (UTC)</th><th>duration</th>"
             "<th>verdict</th><th>faulty thruster</th><th>peak δ</th><th>input</th></tr></thead>"
             f"<tbody>{''.join(rows)}</tbody></table>") if rows else "<p class='note'>No report written.</p>"
    failed = ""
    if bad:
        items = "".join(f"<tr><td>{escape(Path(e.log).name)}</td><td><code>{escape(e.error)}</code></td></tr>"
                        for e in bad)
        failed = ("<section class='part' id='failed'><h2 class='sec'>"
                  f"Logs that could not be read ({len(bad)})</h2><table class='fleet sortable'>"
                  "<thead><tr><th>log</th><th>error</th></tr></thead>"
                  f"<tbody>{items}</tbody></table></section>")
    damaged = sum(bool(e.summary.get("damaged")) for e in ok)
    tally = ", ".join(f"{n} {escape(_STATUS_TEXT.get(k, k))}" for k, n in sorted(counts.items()))
    written = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M:%S UTC")
    body = (f"<section class='part' id='summary'><p><b>{len(entries)}</b> logs: {tally or 'no reports'}"
            f"{f', {len(bad)} could not be read' if bad else ''}"
            f"{f'; <b>{damaged} with damaged input</b> (column input)' if damaged else ''}"
            ". Click a column title to sort.</p>"
            f"{table}</section>{trends_html}{failed}")
    header = (f"<h1>Fleet index: {escape(str(root))}</h1>"
              f"<span class='sub'>written {escape(written)} · mares-logs {escape(__version__)}</span>")
    css = f"<style>{INDEX_CSS}</style>"
    return templates.page("mares-logs fleet index", header, css + body, with_plotly=False)
