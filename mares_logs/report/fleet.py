"""Many logs: one report per log plus an index page (``index.html``).

Each log goes through :func:`mares_logs.report.pipeline.analyze_log` and
:func:`mares_logs.report.html.write_report` in its own worker process
(``concurrent.futures.ProcessPoolExecutor``, ``jobs`` workers, default all cores). A log
that cannot be read is listed in the index with its one-line error; the others still get
their reports. The index is a sortable table (inline script, no external JS): log, start
date, duration, verdict, faulty thruster, peak δ, each row linking to its report. A log on
which the filter does not fit (the FDI stage's model mismatch) reads "model mismatch", never
"FAULT", and names no faulty thruster.
"""

from __future__ import annotations

import datetime as _dt
import math
import os
import re
import time
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from html import escape
from pathlib import Path
from typing import Any
from urllib.parse import quote

from .. import __version__
from ..errors import InputError, MaresError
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
"""


@dataclass
class FleetEntry:
    log: str
    report: str = ""  # path of the written report, relative to the index
    summary: dict[str, Any] = field(default_factory=dict)
    error: str = ""
    seconds: float = 0.0

    @property
    def ok(self) -> bool:
        return not self.error

    def to_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


@dataclass
class FleetResult:
    index: str
    entries: list[FleetEntry]

    @property
    def failed(self) -> list[FleetEntry]:
        return [e for e in self.entries if not e.ok]

    def to_dict(self) -> dict[str, Any]:
        return {"index": self.index, "reports": sum(e.ok for e in self.entries),
                "failed": len(self.failed), "entries": [e.to_dict() for e in self.entries]}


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


def _one(log: str, out: str, opts: dict[str, Any]) -> FleetEntry:
    """Worker: analyse one log and write its report; errors become the entry's one line."""
    from .html import write_report
    from .pipeline import analyze_log

    t0 = time.perf_counter()
    entry = FleetEntry(log=log, report=Path(out).name)
    try:
        inputs = analyze_log(log, **opts)
        entry.summary = write_report(inputs, out, plotly_src=templates.PLOTLY_FILE).to_dict()
    except MaresError as exc:
        entry.error, entry.report = str(exc), ""
    except Exception as exc:  # a bug in a stage must not stop the other logs
        entry.error, entry.report = f"internal error: {exc.__class__.__name__}: {exc}", ""
    entry.seconds = time.perf_counter() - t0
    return entry


def write_fleet(logs: Iterable[str | Path], out_dir: str | Path, *, root: str | Path | None = None,
                jobs: int | None = None, on_done: Callable[[FleetEntry], None] | None = None,
                **opts: Any) -> FleetResult:
    """Write a report per log into ``out_dir`` and ``out_dir/index.html``.

    ``jobs``: worker processes (default ``os.cpu_count()``; 1 runs in this process).
    ``opts`` go to :func:`~mares_logs.report.pipeline.analyze_log` (vehicle, analysis, mapping).
    ``on_done(entry)`` is called as each log finishes (progress bars). The reports share one
    plotly.js (``out_dir/plotly.min.js``) instead of inlining 4.8 MB each: keep it beside them
    when moving the folder.
    """
    logs = [Path(p) for p in logs]
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    root = Path(root) if root is not None else (logs[0].parent if logs else out_dir)
    jobs = max(1, jobs or os.cpu_count() or 1)
    tasks = [(str(p), str(out_dir / name)) for p, name in zip(logs, report_names(logs, root))]
    if tasks:
        templates.write_plotly_js(out_dir)  # one copy for all reports (they sit beside it)
    entries: list[FleetEntry] = []
    if jobs == 1 or len(tasks) <= 1:
        for log, out in tasks:
            e = _one(log, out, opts)
            entries.append(e)
            if on_done:
                on_done(e)
    else:
        with ProcessPoolExecutor(max_workers=min(jobs, len(tasks))) as pool:
            futures = [pool.submit(_one, log, out, opts) for log, out in tasks]
            for fut in as_completed(futures):
                e = fut.result()
                entries.append(e)
                if on_done:
                    on_done(e)
    order = {str(p): i for i, p in enumerate(logs)}
    entries.sort(key=lambda e: order[e.log])
    index = out_dir / INDEX_NAME
    write_text(index, render_index(entries, root), protect=logs, what="fleet index")
    return FleetResult(index=str(index), entries=entries)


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


def render_index(entries: list[FleetEntry], root: Path) -> str:
    ok = [e for e in entries if e.ok]
    bad = [e for e in entries if not e.ok]
    counts: dict[str, int] = {}
    for e in ok:
        counts[e.summary["status"]] = counts.get(e.summary["status"], 0) + 1
    rows = []
    for e in ok:
        s = e.summary
        name = Path(e.log).relative_to(root) if Path(e.log).is_relative_to(root) else Path(e.log).name
        peak, peak_key = _fmt(s.get("peak_delta"), ".2f")
        dur = s.get("duration_s", float("nan"))
        rows.append(
            f"<tr class='st-{escape(s['status'])}'>"
            f"<td><a href='{escape(_href(e.report))}'>{escape(str(name))}</a></td>"
            f"<td>{escape(s.get('start_utc') or '—')}</td>"
            f"<td data-sort='{dur!r}'>{escape(fmt_duration(dur))}</td>"
            f"<td data-sort='{escape(s['status'])}'>"
            f"<b>{escape(_STATUS_TEXT.get(s['status'], s['status']))}</b>"
            f" <span class='note'>{escape(_detail(s))}</span></td>"
            f"<td>{escape(', '.join(s.get('faulty_thrusters') or []) or '—')}</td>"
            f"<td data-sort='{peak_key}'>{peak}</td></tr>")
    table = ("<table class='fleet sortable'><thead><tr><th>log</th><th>start (UTC)</th><th>duration</th>"
             "<th>verdict</th><th>faulty thruster</th><th>peak δ</th></tr></thead>"
             f"<tbody>{''.join(rows)}</tbody></table>") if rows else "<p class='note'>No report written.</p>"
    failed = ""
    if bad:
        items = "".join(f"<tr><td>{escape(Path(e.log).name)}</td><td><code>{escape(e.error)}</code></td></tr>"
                        for e in bad)
        failed = ("<section class='part' id='failed'><h2 class='sec'>"
                  f"Logs that could not be read ({len(bad)})</h2><table class='fleet sortable'>"
                  "<thead><tr><th>log</th><th>error</th></tr></thead>"
                  f"<tbody>{items}</tbody></table></section>")
    tally = ", ".join(f"{n} {escape(_STATUS_TEXT.get(k, k))}" for k, n in sorted(counts.items()))
    written = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M:%S UTC")
    body = (f"<section class='part' id='summary'><p><b>{len(entries)}</b> logs: {tally or 'no reports'}"
            f"{f', {len(bad)} could not be read' if bad else ''}. Click a column title to sort.</p>"
            f"{table}</section>{failed}")
    header = (f"<h1>Fleet index: {escape(str(root))}</h1>"
              f"<span class='sub'>written {escape(written)} · mares-logs {escape(__version__)}</span>")
    css = f"<style>{INDEX_CSS}</style>"
    return templates.page("mares-logs fleet index", header, css + body, with_plotly=False)
