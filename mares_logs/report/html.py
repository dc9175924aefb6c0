"""``render(inputs) -> str`` and ``write_report(inputs, path)``: the self-contained HTML report.

Page order (the first screen answers "was anything wrong, what, when, how sure"):

1. verdict: fault events (thruster, onset, detection time, γ with its 95 % interval,
   peak δ against the threshold), or "model mismatch" (the filter does not fit the log,
   so γ and δ are no evidence; the detector's events only as "not trusted"), or "no
   fault" with the share of the dive that could be judged, or the undecidable
   stretches; or why no fault analysis was run;
2. mission summary and data quality (gaps, dropped/corrupt records, time fixes,
   unmapped channels);
3. the time-series plots on one shared time axis (depth + reference, pitch, thruster
   commands, mode, γ_s/γ_b with 95 % bands, δ with threshold and detections,
   normalized innovations, NIS);
4. simulated versus recorded (when a comparison is given), model-error diagnosis (when
   given), the log's events;
5. the effective configuration and the provenance (tool version, sha256 of the log,
   configuration hash).
"""

from __future__ import annotations

import datetime as _dt
import math
from dataclasses import dataclass, field
from html import escape
from pathlib import Path
from typing import TYPE_CHECKING, Any

from . import plots, sections, templates
from .adapt import (
    DetectionView,
    comparison_view,
    detection_view,
    detection_view_n,
    diagnosis_view,
    gamma_view,
    gamma_view_n,
    innovation_view,
)
from .inputs import ReportInputs
from .summary import mission_summary, verdict_lines

if TYPE_CHECKING:
    from ..estimation.verdict import Verdict


@dataclass
class ReportSummary:
    """What the fleet index and ``report --json`` need from one written report: the verdict, as
    the estimation stage built it (``headline`` is its text)."""

    path: str
    name: str
    start_utc: str
    duration_s: float
    status: str  # the verdict's kind
    headline: str  # the verdict's text
    faulty_thrusters: list[str]
    peak_delta: float
    threshold: float
    detail: str = ""  # the first sentence under the headline, for "not analysed", "undecidable", "model mismatch"
    model_fit: dict[str, Any] | None = None  # the verdict's model-fit figures (ModelFit.to_dict())
    config_hash: str = ""  # the fault-detection stage's configuration hash (as fdi prints it)
    verdict: dict[str, Any] | None = None  # the whole verdict (Verdict.to_dict())
    # the input's damage (mares_logs.ingest.damage.damage_summary): never shown as a clean log
    damaged: bool = False
    damage_count: int = 0
    truncated: bool = False
    damage: list[str] = field(default_factory=list)

    @property
    def model_mismatch(self) -> bool:
        return self.status == "model_mismatch"

    def to_dict(self) -> dict[str, Any]:
        return {**self.__dict__, "model_mismatch": self.model_mismatch}


def _vehicle_name(config: dict[str, Any]) -> str:
    vehicle = config.get("vehicle")
    return str(vehicle.get("name", "")) if isinstance(vehicle, dict) else ""


def _detection(inputs: ReportInputs) -> DetectionView | None:
    if inputs.pair is not None:
        return detection_view(inputs.pair.detection)
    if inputs.any_layout is not None:
        return detection_view_n(inputs.any_layout)
    return None


def _timeseries_rows(inputs: ReportInputs, det: DetectionView | None, trusted: bool = True) -> list[plots.Row]:
    """The main figure's rows, top to bottom; a row whose data is absent is left out."""
    frame = inputs.frame
    rows = [plots.depth_row(frame), plots.pitch_row(frame), plots.thrust_row(frame), plots.thrust_row_any(frame),
            plots.mode_row(frame)]
    if inputs.pair is not None:
        rows.append(plots.gamma_row(gamma_view(inputs.pair.trace), det))
    elif inputs.any_layout is not None:  # any thruster layout: γ per thruster, δ = max δ_i
        rows.append(plots.gamma_row(gamma_view_n(inputs.any_layout.trace), det, bands=False))
    if det is not None:
        title = plots.DELTA_TITLE if inputs.pair is not None else plots.DELTA_TITLE_N
        rows += [plots.delta_row(det, trusted, title), plots.statistic_row(det)]
    if inputs.fdi is not None:
        iv = innovation_view(inputs.fdi.trace)
        rows += [plots.innovation_row(iv), plots.nis_row(iv)]
    return [r for r in rows if r is not None]


def _build(inputs: ReportInputs, plotly_src: str | None = None) -> tuple[str, Verdict, list[str], dict[str, Any]]:
    frame = inputs.frame
    det = _detection(inputs)
    v = inputs.verdict
    damage = inputs.damage
    # the damage is shown once, under the headline (damage_banner), not again as a caveat
    lines = verdict_lines(v, [w for w in inputs.warnings if w not in damage["damage"]])
    summ = mission_summary(frame, inputs.ingest_report, vehicle_name=_vehicle_name(inputs.config),
                           log_path=inputs.provenance.log_path, gap_factor=inputs.settings.gap_factor)
    summ["quality"]["damaged"] = damage["damaged"]
    rows = _timeseries_rows(inputs, det, trusted=not v.model_mismatch)
    events: list[tuple[float, str]] = []
    for e in v.events + v.untrusted_events:
        if math.isfinite(e.onset_s):
            why = " (not trusted)" if v.model_mismatch else ""
            events.append((e.onset_s, f"{e.thruster} onset{why}"))
    t_range = (0.0, max(frame.duration_s, 1e-3))
    body = [sections.verdict_box(v, lines, damage),
            "<div class='row'>", sections.mission_box(summ), sections.quality_box(summ), "</div>"]
    if rows:
        fig = plots.figure(rows, events=events, t_range=t_range,
                           event_color=plots.COLORS["untrusted"] if v.model_mismatch else None)
        fig["timeaxis"] = True
        body.append("<section class='plots' id='timeseries'><h2 class='sec'>Time series</h2>"
                    "<p class='note'>One shared time axis: drag to zoom any row, double-click to reset. "
                    "Long logs are drawn with the minimum and maximum of each screen bucket, so no spike "
                    "is hidden; the analysis used every sample. Grey bands: stretches the detector could "
                    "not judge.</p>" + sections.plot_div("main", fig) + "</section>")
    # later stages: rendered when their results are present
    body.append("<section class='part' id='comparison'><h2 class='sec'>Simulated versus recorded</h2>")
    if inputs.comparison is not None:
        cv = comparison_view(inputs.comparison)
        cmp_rows = plots.comparison_rows(frame, [(r.label, r.simulated) for r in cv.runs])
        switches = [(t, f"{r.label}: {m}") for r in cv.runs for t, m in r.schedule[1:]]
        if cmp_rows:
            cfig = plots.figure(cmp_rows, events=switches, t_range=t_range)
            cfig["timeaxis"] = True
            body.append(sections.plot_div("comparison", cfig))
        body.append(sections.comparison_tables(cv))
    elif inputs.skipped.get("comparison"):
        body.append(sections.note(f"The comparison could not be run: {inputs.skipped['comparison']}"))
    else:
        body.append(sections.note("No simulation was compared with this log."))
    body.append("</section>")
    body.append("<section class='part' id='diagnosis'><h2 class='sec'>Model-error diagnosis</h2>")
    if inputs.diagnosis is not None:
        body.append(sections.diagnosis_section(diagnosis_view(inputs.diagnosis)))
    elif inputs.skipped.get("diagnosis"):
        body.append(sections.note(f"The diagnosis could not be run: {inputs.skipped['diagnosis']}"))
    else:
        body.append(sections.note("No model-error diagnosis was run for this log."))
    body.append("</section>")
    body.append("<section class='part' id='log-events'><h2 class='sec'>Events in the log</h2>"
                + sections.events_table(frame) + "</section>")
    body.append("<section class='part' id='configuration'><h2 class='sec'>Effective configuration</h2>"
                + sections.config_block(inputs.config) + "</section>")
    body.append("<section class='part' id='provenance'><h2 class='sec'>Provenance</h2>"
                + sections.provenance_table(inputs.provenance.rows()) + "</section>")
    name = inputs.name
    start = summ["start_utc"] or "start time unknown"
    header = (f"<h1>Post-dive report: {escape(name)}</h1>"
              f"<span class='sub'>{escape(summ['vehicle'])} · {escape(start)}"
              f" · mares-logs {escape(inputs.provenance.tool_version)}</span>")
    title = f"{escape(name)}: {escape(v.text)}" + (" [input damaged]" if damage["damaged"] else "")
    html = templates.page(title, header, "".join(body), plotly_src=plotly_src)
    summ["damage"] = damage
    return html, v, lines, summ


def _built(inputs: ReportInputs, max_points: int | None, plotly_src: str | None = None):
    tokens = (plots.MAX_POINTS.set(max_points or inputs.settings.max_points),
              plots.GAP_FACTOR.set(inputs.settings.gap_factor))
    try:
        return _build(inputs, plotly_src)
    finally:
        plots.GAP_FACTOR.reset(tokens[1])
        plots.MAX_POINTS.reset(tokens[0])


def render(inputs: ReportInputs, *, max_points: int | None = None) -> str:
    """The whole report as one HTML string; ``max_points`` per drawn trace overrides
    ``inputs.settings.max_points`` (display only)."""
    return _built(inputs, max_points)[0]


def write_report(inputs: ReportInputs, path: str | Path, *, max_points: int | None = None,
                 protect=(), plotly_src: str | None = None) -> ReportSummary:
    """Write the report to ``path`` (parents created); return what the fleet index shows.

    ``max_points``: points per drawn trace (min/max per bucket, display only); default
    ``inputs.settings.max_points``. ``plotly_src``: load plotly.js from this (relative) file
    instead of inlining it (the fleet's shared copy); default self-contained. Atomic; never
    onto the log (or a ``protect`` path)."""
    path = Path(path)
    if not inputs.provenance.created_utc:
        from dataclasses import replace

        inputs.provenance = replace(inputs.provenance,
                                    created_utc=_dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M:%S"))
    html, v, lines, summ = _built(inputs, max_points, plotly_src)
    from ..outputs import write_text

    write_text(path, html, protect=[inputs.provenance.log_path, inputs.frame.meta.source_path, *protect],
               what="report")
    return ReportSummary(path=str(path), name=inputs.name, start_utc=summ["start_utc"],
                         duration_s=summ["duration_s"], status=v.kind, headline=v.text,
                         faulty_thrusters=v.faulty_thrusters, peak_delta=v.peak_delta, threshold=v.delta_threshold,
                         detail=lines[0] if v.kind in ("not_analysed", "undecidable", "model_mismatch")
                         and lines else "", model_fit=v.model_fit.to_dict() if inputs.fdi is not None else None,
                         config_hash=inputs.fdi.config_hash if inputs.fdi is not None else "",
                         verdict=v.to_dict(), **summ["damage"])
