"""HTML fragments of the report, one function per section, each from typed results.

Every function returns a string of HTML (escaped where it shows user data). A section
whose result is absent renders a one-line note saying so, so the reader knows whether
"nothing shown" means "nothing wrong" or "not computed".
"""

from __future__ import annotations

import json
import math
from html import escape
from typing import TYPE_CHECKING, Any

from .summary import fmt_confidence, fmt_duration, fmt_t

if TYPE_CHECKING:
    from ..estimation.verdict import Verdict, VerdictEvent

STATUS_CLASS = {"fault": "v-fault", "model_mismatch": "v-mismatch", "no_fault": "v-ok",
                "undecidable": "v-undecidable", "not_analysed": "v-none"}


def _num(v: float, fmt: str = ".2f", unit: str = "") -> str:
    return "—" if v is None or not math.isfinite(v) else f"{v:{fmt}}{unit}"


def damage_line(d: dict[str, Any]) -> str:
    """The one-line warning of a damaged input (empty for an intact one), as the report's
    headline area and the fleet index word it."""
    if not d.get("damaged"):
        return ""
    n = int(d.get("damage_count") or 0)
    what = [f"{n:,} damaged record{'s' if n != 1 else ''} or sample{'s' if n != 1 else ''} skipped"] if n else []
    if d.get("truncated"):
        what.append("the file is truncated or unreadable past some point")
    return (f"INPUT DAMAGED: {'; '.join(what) or 'the ingest found damage'}. This log is not intact: "
            "the analysis used only what could be read.")


def damage_banner(d: dict[str, Any]) -> str:
    """The damage warning under the verdict's headline, with the ingest's warnings."""
    line = damage_line(d)
    if not line:
        return ""
    items = "".join(f"<li>{escape(w)}</li>" for w in d.get("damage") or [])
    return (f"<div id='input-damage' class='damage-warning' role='alert' data-damage-count="
            f"'{int(d.get('damage_count') or 0)}'>&#9888; {escape(line)}<ul>{items}</ul></div>")


def verdict_box(v: Verdict, lines: list[str], damage: dict[str, Any] | None = None) -> str:
    """The estimation stage's verdict: its text as the headline, the input's damage warning
    (:func:`damage_banner`, if any) right under it, ``lines`` (its sentences) below."""
    items = "".join(f"<li>{escape(line)}</li>" for line in lines)
    und = ""
    if v.undecidable:
        rows = "".join(
            f"<tr><td>{escape(fmt_t(u.start_s))}</td><td>{escape(fmt_t(u.end_s))}</td>"
            f"<td>{escape(fmt_duration(u.end_s - u.start_s))}</td><td>{escape(u.reason)}</td></tr>"
            for u in v.undecidable[:50])
        more = note(f"… and {len(v.undecidable) - 50} more.") if len(v.undecidable) > 50 else ""
        und = ("<details class='undecidable'><summary>Undecidable stretches "
               f"({len(v.undecidable)}; grey bands in the plots)</summary>"
               "<table><thead><tr><th>from</th><th>to</th><th>length</th><th>why</th></tr></thead>"
               f"<tbody>{rows}</tbody></table>{more}</details>")
    ev = _events_table(v.events) if v.events else ""
    untrusted = ""
    if v.untrusted_events:
        n = len(v.untrusted_events)
        untrusted = (f"<details class='untrusted'><summary>Detector events, NOT TRUSTED ({n}): the "
                     "vehicle model does not fit this log, so these are not evidence of a fault</summary>"
                     f"{_events_table(v.untrusted_events)}</details>")
    return (f"<section id='verdict' class='verdict {STATUS_CLASS[v.kind]}' data-status='{v.kind}'>"
            f"<h2 class='verdict-text'>{escape(v.text)}</h2>{damage_banner(damage or {})}"
            f"{ev}<ul>{items}</ul>{untrusted}{und}</section>")


def _events_table(events: tuple[VerdictEvent, ...]) -> str:
    rows = "".join(
        f"<tr><td><b>{escape(' or '.join(e.candidates))}</b></td><td>{escape(fmt_t(e.onset_s))}</td>"
        f"<td>{escape(fmt_t(e.detected_s))}</td><td>{_num(e.gamma)}</td>"
        f"<td>{_num(e.gamma_ci95[0])} … {_num(e.gamma_ci95[1])}</td>"
        f"<td>{_num(e.peak_delta, '.1f')}</td><td>{escape(fmt_confidence(e.confidence))}</td></tr>"
        for e in events)
    return ("<table class='events'><thead><tr><th>thruster</th><th>onset</th><th>detected</th>"
            "<th>γ identified</th><th>γ 95 % interval</th><th>peak δ</th><th>confidence</th></tr></thead>"
            f"<tbody>{rows}</tbody></table>")


def _kv_table(rows: list[tuple[str, str]], cls: str = "kv") -> str:
    body = "".join(f"<tr><th>{escape(k)}</th><td>{v}</td></tr>" for k, v in rows)
    return f"<table class='{cls}'><tbody>{body}</tbody></table>"


def mission_box(s: dict[str, Any]) -> str:
    modes = s["modes_s"]
    total = sum(modes.values()) or 1.0
    by_time = sorted(modes.items(), key=lambda kv: -kv[1])
    mode_txt = ", ".join(f"{escape(m)} {d / total:.0%}" for m, d in by_time)
    rates = ", ".join(f"{escape(c)} {r:.3g} Hz" for c, r in s["rates_hz"].items())
    rows = [
        ("vehicle model", escape(s["vehicle"])),
        ("log", f"{escape(s['source'] or '—')} <span class='note'>({escape(s['format'] or '?')}"
                f"{', mapping ' + escape(s['mapping']) if s['mapping'] else ''})</span>"),
        ("start", escape(s["start_utc"] or "unknown: the log has no absolute time")),
        ("duration", escape(fmt_duration(s["duration_s"]))),
        ("depth range", f"{_num(s['depth_min_m'])} m to {_num(s['depth_max_m'])} m"),
        ("modes", mode_txt or "<span class='note'>not logged</span>"),
        ("sample rates", rates or "—"),
    ]
    return f"<section id='mission' class='box'><h3>Mission</h3>{_kv_table(rows)}</section>"


def quality_box(s: dict[str, Any]) -> str:
    q = s["quality"]
    gaps = q["gaps"]
    gap_txt = "; ".join(f"{escape(c)}: {g['count']} gap{'s' if g['count'] > 1 else ''}, "
                        f"{g['total_s']:.1f} s, longest {g['longest_s']:.1f} s" for c, g in gaps.items())
    dropped = q["dropped"]
    drop_txt = ", ".join(f"{n:,} {escape(k.replace('_', ' '))}" for k, n in dropped.items())
    if q["records_read"]:
        drop_txt = (drop_txt + " of " if drop_txt else "none of ") + f"{q['records_read']:,} records"
    fixes = ", ".join(f"{n:,} {escape(k.replace('_', ' '))}" for k, n in q["time_fixes"].items())
    unm = q["unmapped"]
    unm_txt = (f"{len(unm)} table{'s' if len(unm) > 1 else ''}: " + ", ".join(escape(u) for u in unm[:12])
               + (" …" if len(unm) > 12 else "") if unm else "no tables")
    if q.get("unmapped_fields"):
        unm_txt += f"; {q['unmapped_fields']:,} unused fields in mapped tables"
    if not q.get("has_mapping_report"):
        unm_txt = "<span class='note'>no ingest report (saved frame or simulation)</span>"
    rows = [
        ("gaps", gap_txt or "none in depth, pitch, pitch rate or thruster commands"),
        ("dropped / corrupt", drop_txt or "none reported"),
        ("time fixes", fixes or "none (timestamps increasing)"),
        ("unmapped channels", unm_txt),
    ]
    chans = q.get("channels") or []
    if chans:
        bad_ch = [c for c in chans if not c.get("decodable") or c.get("why_not")]
        txt = f"{len(chans)} in the file, {len(chans) - len(bad_ch)} fully decoded"
        if bad_ch:
            txt += "; " + "; ".join(f"{escape(c['name'])} ({escape(c.get('schema') or '?')}, "
                                    f"{escape(c.get('encoding') or '?')}, {int(c.get('count') or 0):,} messages): "
                                    f"{escape(c.get('why_not') or 'not decoded')}" for c in bad_ch[:8])
            txt += " …" if len(bad_ch) > 8 else ""
        rows.append(("channels", txt))
    if q["missing"]:
        rows.append(("not in this log", "; ".join(f"{escape(c)} ({escape(why)})" if why else escape(c)
                                                 for c, why in q["missing"].items())))
    if q["stopped_early"]:
        rows.append(("file damaged", f"decoding stopped early: {escape(q['stop_reason'] or 'damaged data')}"))
    for n in q["notes"][:8]:
        rows.append(("note", escape(n)))
    bad = bool(gaps or dropped or q["stopped_early"] or q["missing"] or q.get("damaged")
               or any(not c.get("decodable") for c in chans))
    return (f"<section id='quality' class='box{' warn' if bad else ''}'><h3>Data quality</h3>"
            f"{_kv_table(rows)}</section>")


def _finite(o: Any) -> Any:
    """NaN/inf -> None anywhere in a (small) layout dict, so the JSON stays valid."""
    if isinstance(o, float) and not math.isfinite(o):
        return None
    if isinstance(o, dict):
        return {k: _finite(v) for k, v in o.items()}
    if isinstance(o, list | tuple):
        return [_finite(v) for v in o]
    return o


def plot_div(key: str, fig: dict[str, Any]) -> str:
    """The figure as inline JSON (the trace arrays are already NaN-free) and its div."""
    fig = {**fig, "layout": _finite(fig["layout"])}
    blob = json.dumps(fig, separators=(",", ":"), allow_nan=False).replace("</", "<\\/")
    return (f"<div class='plot' id='plot-{escape(key)}' data-fig='fig-{escape(key)}'></div>"
            f"<script type='application/json' id='fig-{escape(key)}'>{blob}</script>")


def note(text: str) -> str:
    return f"<p class='note'>{escape(text)}</p>"


def events_table(frame) -> str:
    ev = frame.events
    if ev is None or len(ev) == 0:
        return note("The log has no mode changes or operator messages.")
    rows = "".join(f"<tr><td>{escape(fmt_t(float(r.t_s)))}</td><td>{escape(str(r.kind))}</td>"
                   f"<td>{escape(str(r.text))}</td><td>{escape(str(r.source))}</td></tr>"
                   for r in ev.head(300).itertuples())
    more = note(f"… {len(ev) - 300} more events not shown.") if len(ev) > 300 else ""
    return ("<table class='log-events sortable'><thead><tr><th>t</th><th>kind</th><th>text</th>"
            f"<th>source</th></tr></thead><tbody>{rows}</tbody></table>{more}")


def config_block(cfg: dict[str, Any]) -> str:
    if not cfg:
        return note("No configuration was recorded.")
    text = json.dumps(cfg, indent=2, sort_keys=True, default=str)
    return f"<pre class='config'>{escape(text)}</pre>"


def provenance_table(rows: list[tuple[str, str]]) -> str:
    return _kv_table([(k, f"<code>{escape(v)}</code>") for k, v in rows], cls="kv provenance")


_METRIC_COLUMNS = (
    ("signal", "signal"), ("n", "samples"), ("rmse", "RMSE"), ("max_error", "max |error|"),
    ("steady_state_error", "steady error"), ("oscillation_recorded", "oscillation rec."),
    ("oscillation_simulated", "oscillation sim."), ("settling_recorded_s", "settling rec. [s]"),
    ("settling_simulated_s", "settling sim. [s]"),
)


def _cell(v: Any) -> str:
    if isinstance(v, float):
        return "—" if not math.isfinite(v) else f"{v:.4g}"
    return escape(str(v))


def comparison_tables(cv) -> str:
    """Per run: its error metrics (simulated − recorded, SI units) and the stage's notes."""
    out = []
    for run in cv.runs:
        if not run.metrics:
            continue
        keys = [k for k, _ in _METRIC_COLUMNS if any(k in m for m in run.metrics)]
        keys += [k for k in run.metrics[0] if k not in keys]
        names = dict(_METRIC_COLUMNS)
        head = "".join(f"<th>{escape(names.get(k, k))}</th>" for k in keys)
        body = "".join("<tr>" + "".join(f"<td>{_cell(m.get(k, ''))}</td>" for k in keys) + "</tr>"
                       for m in run.metrics)
        out.append(f"<h3>{escape(run.label)}</h3><table class='events sortable metrics'>"
                   f"<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>")
    if cv.fit:
        out.append("<ul class='replay-fit'>" + "".join(f"<li>{escape(n)}</li>" for n in cv.fit) + "</ul>")
    if cv.notes:
        out.append("<ul>" + "".join(f"<li>{escape(n)}</li>" for n in cv.notes) + "</ul>")
    out.append(note("Errors are simulated − recorded, in SI units (m, rad, N), over the whole log."))
    if cv.text:
        out.append(f"<details><summary>Full comparison (per segment)</summary><pre class='config'>"
                   f"{escape(cv.text)}</pre></details>")
    return "".join(out)


def diagnosis_section(dv) -> str:
    """Findings first, then the estimated corrections against the vehicle file."""
    out = []
    if dv.findings:
        out.append("<ul class='findings'>" + "".join(f"<li>{escape(f)}</li>" for f in dv.findings) + "</ul>")
    est = [p for p in dv.parameters if p.get("status", "estimated") == "estimated"]
    if est:
        rows = []
        for p in est:
            ci = p.get("ci95") or (math.nan, math.nan)
            cells = [escape(str(p.get("label", ""))), _cell(p.get("value", math.nan)),
                     f"{_cell(ci[0])} … {_cell(ci[1])}", _cell(p.get("nominal", math.nan)),
                     escape(str(p.get("unit", ""))), "yes" if p.get("significant") else ""]
            rows.append("<tr>" + "".join(f"<td>{c}</td>" for c in cells) + "</tr>")
        head = "".join(f"<th>{h}</th>" for h in ("correction", "estimate", "95 % interval", "vehicle file",
                                                 "unit", "differs significantly"))
        body = "".join(rows)
        out.append(f"<table class='events'><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>")
    elif dv.status and dv.status != "ok":
        out.append(note(f"No estimates ({dv.status})."))
    for w in dv.warnings:
        out.append(f"<p class='note'>warning: {escape(w)}</p>")
    if dv.lines:
        out.append("<details><summary>Full diagnosis</summary><pre class='config'>"
                   f"{escape(chr(10).join(dv.lines))}</pre></details>")
    return "".join(out) or note("The diagnosis returned no findings.")
