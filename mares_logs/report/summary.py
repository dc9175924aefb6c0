"""The first screen in data: the verdict, the mission summary and the data quality.

Plain dicts and dataclasses, so the same numbers feed the HTML report, the fleet index
and ``--json``. Everything here is read from the stage results; times are seconds since
log start (t_s).
"""

from __future__ import annotations

import datetime as _dt
import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from ..frame import Frame
from .adapt import DetectionView, EventView, ModelFitView, detection_view
from .decimate import GAP_FACTOR, gap_breaks

# "model_mismatch": the filter does not fit this log (FdiResult.model_mismatch), so no fault
# claim either way; it takes precedence over what the detector flagged
VERDICTS = ("fault", "model_mismatch", "no_fault", "undecidable", "not_analysed")


def fmt_t(t_s: float) -> str:
    """t = 75.2 s -> '75.2 s (1:15)'."""
    if not math.isfinite(t_s):
        return "—"
    m, s = divmod(abs(t_s), 60.0)
    h, m = divmod(m, 60.0)
    clock = f"{int(h)}:{int(m):02d}:{int(s):02d}" if h else f"{int(m)}:{int(s):02d}"
    return f"{t_s:.1f} s ({clock})"


def fmt_duration(d_s: float) -> str:
    if not math.isfinite(d_s):
        return "—"
    d_s = round(d_s, 1)  # so 599.98 s reads "10 min 00.0 s", not "9 min 60.0 s"
    m, s = divmod(d_s, 60.0)
    h, m = divmod(m, 60.0)
    if h:
        return f"{int(h)} h {int(m):02d} min {int(s):02d} s"
    if m:
        return f"{int(m)} min {s:04.1f} s"
    return f"{s:.1f} s"


def fmt_confidence(c: float) -> str:
    """0.95 -> '95.0 %'; never '100.0 %' for a probability short of 1 (0.99997 -> '> 99.9 %')."""
    if not math.isfinite(c):
        return "—"
    return "> 99.9 %" if 0.999 < c < 1.0 else f"{100 * c:.1f} %"


def event_sentence(ev: EventView, threshold: float) -> str:
    """One line a person reads: which thruster, when, how much force is left, how sure."""
    lo, hi = ev.gamma_ci
    left = 1.0 - ev.gamma
    if ev.gamma > 1.0:
        effect = f"it pushes the wrong way, with about {-left:.0%} of the commanded force reversed"
    elif ev.gamma > 0.0:
        effect = f"it delivers about {max(left, 0):.0%} of the commanded force"
    else:
        effect = f"it delivers about {left:.0%} of the commanded force (more than commanded)"
    ratio = ev.peak_delta / threshold if threshold > 0 else float("nan")
    ci = f"95 % interval {lo:.2f} to {hi:.2f}" if math.isfinite(lo) and math.isfinite(hi) else "no interval"
    other = "bow" if ev.thruster == "stern" else "stern"
    sure = (f" Confidence that γ_s and γ_b differ: {fmt_confidence(ev.confidence)}."
            if math.isfinite(ev.confidence) else "")
    return (f"{ev.thruster.capitalize()} thruster: fault from {fmt_t(ev.onset_s)}, detected at "
            f"{fmt_t(ev.detected_s)}. At {fmt_t(ev.identified_s)} (the estimate it was identified "
            f"from) γ_{ev.thruster[0]} = "
            f"{ev.gamma:.2f} ({ci}): {effect}; γ_{other[0]} = {ev.gamma_other:.2f}. "
            f"δ peaked at {ev.peak_delta:.1f} at {fmt_t(ev.peak_s)}, {ratio:.1f} × the threshold "
            f"{threshold:g}.{sure}")


@dataclass
class Verdict:
    status: str  # one of VERDICTS
    headline: str
    lines: list[str] = field(default_factory=list)
    events: list[dict[str, Any]] = field(default_factory=list)
    undecidable: list[dict[str, Any]] = field(default_factory=list)
    peak_delta: float = float("nan")
    peak_delta_t_s: float = float("nan")
    threshold: float = float("nan")
    decidable_fraction: float = float("nan")
    faulty_thrusters: list[str] = field(default_factory=list)
    # what the detector flagged while the filter did not fit the log: shown, not trusted
    untrusted_events: list[dict[str, Any]] = field(default_factory=list)
    model_fit: dict[str, Any] | None = None  # ModelFitView.to_dict() when the FDI stage gave one

    @property
    def model_mismatch(self) -> bool:
        return self.status == "model_mismatch"

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def pct(x: float) -> str:
    """0.003 -> '0.3 %', 0.97 -> '97 %' (whole percent unless that would read 0 % or 100 %)."""
    if not math.isfinite(x):
        return "—"
    p = 100.0 * x
    return f"{p:.1f} %" if (0 < p < 1 or 99 < p < 100) else f"{p:.0f} %"


MISMATCH_ADVICE = ("What to do: check the vehicle file (--vehicle) against this vehicle (mass, buoyancy, "
                   "thruster positions, limits and thrust curve) and the log's units and signs "
                   "(depth + down, pitch + nose up, vertical thrust + down); run "
                   "'mares-analyze diagnose LOG' (or 'mares-analyze report --diagnose') to estimate which "
                   "model parameters are off.")


def _mismatch(fit: ModelFitView, det: DetectionView, common: dict[str, Any]) -> Verdict:
    """The vehicle model does not fit the log (the FDI stage's verdict, for its reasons):
    γ and δ say nothing about faults, either way."""
    p = f"{100 * fit.probability:.0f} %" if math.isfinite(fit.probability) else "χ²"
    nis = (f"mean NIS/dof = {fit.ratio:.1f} ({fit.scope}, {fit.updates:,} updates), where a filter "
           f"that fits gives about 1 ({p} bounds [{fit.lower:.2f}, {fit.upper:.2f}]; model mismatch "
           f"above {fit.limit:g})")
    lines = []
    if fit.nis_mismatch:
        lines.append(f"The filter is inconsistent with this log: {nis}.")
    for e in fit.implausible_events:
        th, (lo, hi) = e["thruster"], e["gamma_ci95"]
        lines.append(f"The detected event needs the {th} thruster to push harder than the vehicle "
                     f"file allows: γ_{th[0]} = {e['gamma']:.2f} (95 % interval {lo:.2f} to {hi:.2f}, "
                     f"wholly below {fit.min_fault_gamma:g}); a fault only removes thrust.")
    if not fit.nis_mismatch:
        lines.append(f"The filter's fit: {nis}.")
    lines.append("So γ and δ are not evidence of a thruster fault, nor of its absence: the vehicle file, or "
                 "the signals' units or signs, do not describe this vehicle.")
    if det.events:
        thr = sorted({e.thruster for e in det.events})
        lines.append(f"The detector flagged {len(det.events)} event{'s' if len(det.events) > 1 else ''} "
                     f"({', '.join(thr)}); {'they are' if len(det.events) > 1 else 'it is'} listed below as "
                     "not trusted.")
    lines.append(MISMATCH_ADVICE)
    head = "MODEL MISMATCH: the vehicle model does not fit this log, no fault verdict"
    return Verdict("model_mismatch", head, lines, untrusted_events=[asdict(e) for e in det.events],
                   model_fit=fit.to_dict(), **common)


def verdict(det: DetectionView | None, skipped_reason: str = "", *,
            min_decidable_fraction: float = 0.5, model_fit: ModelFitView | None = None) -> Verdict:
    """The verdict from the detection result: fault, model_mismatch, no_fault, undecidable or
    not_analysed.

    ``model_fit``: the FDI stage's model-fit check; when it says mismatch
    (``FdiResult.model_mismatch``) the verdict is model_mismatch whatever the detector flagged.
    "No fault" is claimed only when at least ``min_decidable_fraction`` of the dive could be
    judged; below that the verdict is undecidable, with what was seen in the judged part."""
    if det is None:
        return Verdict("not_analysed", "Fault analysis not run",
                       [skipped_reason or "no estimation result was given to the report"])
    finite = np.isfinite(det.delta)
    if det.decidable is not None and det.decidable.shape == finite.shape and det.decidable.any():
        finite &= det.decidable  # the peak of the part that was judged
    peak, peak_t = float("nan"), float("nan")
    if finite.any():
        i = int(np.nanargmax(np.where(finite, det.delta, -np.inf)))
        peak, peak_t = float(det.delta[i]), float(det.t[i])
    t0, t1 = (float(det.t[0]), float(det.t[-1])) if det.t.size else (0.0, 0.0)
    span = t1 - t0
    frac = 1.0 - det.undecidable_fraction if math.isfinite(det.undecidable_fraction) else float("nan")
    und = (1.0 - frac) * span if math.isfinite(frac) else float("nan")
    und_rows = [{"start_s": a, "end_s": b, "reason": why} for a, b, why in det.undecidable]
    common = dict(undecidable=und_rows, peak_delta=peak, peak_delta_t_s=peak_t,
                  threshold=det.threshold, decidable_fraction=frac)
    if model_fit is not None and model_fit.mismatch:
        return _mismatch(model_fit, det, common)
    fit = {"model_fit": model_fit.to_dict()} if model_fit is not None else {}
    common.update(fit)
    if det.events:
        thr = sorted({e.thruster for e in det.events})
        first = min(det.events, key=lambda e: e.detected_s)
        head = (f"FAULT: {' and '.join(thr)} thruster{'s' if len(thr) > 1 else ''}, "
                f"detected at {fmt_t(first.detected_s)}")
        return Verdict("fault", head, [event_sentence(e, det.threshold) for e in det.events],
                       events=[asdict(e) for e in det.events], faulty_thrusters=thr, **common)
    reasons = sorted({why.split(" (")[0].split(":")[0] for _, _, why in det.undecidable if why})
    why = f" ({'; '.join(reasons[:4])})" if reasons else ""
    if not frac > 0.0 or not finite.any():
        return Verdict("undecidable", "Undecidable: no stretch of this dive could be judged",
                       [f"the γ estimates never had the evidence to decide{why}"], **common)
    seen = (f"δ stayed below the threshold {det.threshold:g} in the {pct(frac)} of the dive that could be "
            f"judged (peak {peak:.2f} at {fmt_t(peak_t)}).")
    plural = "es" if len(und_rows) > 1 else ""
    what = f"{len(und_rows)} undecidable stretch{plural}"
    if frac < min_decidable_fraction:
        return Verdict("undecidable", f"Mostly undecidable: only {pct(frac)} of the dive could be judged",
                       [seen, f"{fmt_duration(und)} ({what}) could not be judged{why}; no fault is claimed "
                              "either way."], **common)
    lines = [seen]
    if und_rows:
        lines.append(f"{fmt_duration(und)} ({what}) could not be judged{why}; no claim is made about them.")
    return Verdict("no_fault", "No thruster fault detected", lines, **common)


def verdict_n(res: Any) -> Verdict:
    """The verdict of the N-thruster stage (``FdiResultN``), as the report shows it: the stage's
    own verdict line, its reasons and ambiguity sets, γ per thruster over the decidable time."""
    det, tr = res.detection, res.trace
    frac = 1.0 - det.undecidable_fraction()
    head = res.verdict()
    status = ("model_mismatch" if res.model_mismatch else "fault" if det.events else
              "undecidable" if frac < 1e-3 else "no_fault")
    lines = [f"Judged with one γ per thruster ({', '.join(tr.thrusters)}) of {res.vehicle_name}; "
             f"mean NIS/dof {res.nis_ratio:.2f}; {100 * frac:.0f}% of the dive decidable."]
    lines += [f"Reason: {r}" for r in res.mismatch_reasons]
    lines += [f"Ambiguity: {e.ambiguity_reason}" for e in det.events if e.ambiguity_reason]
    g = tr.gamma[det.decidable] if det.decidable.any() else tr.gamma
    lines.append("γ median over decidable time: " + ", ".join(
        f"{n} {v:+.2f}" for n, v in zip(tr.thrusters, np.median(g, axis=0))))
    peak = float(np.nanmax(det.delta)) if np.isfinite(det.delta).any() else float("nan")
    thr = sorted({e.thruster for e in det.events}) if status == "fault" else []
    # the events stay in the headline and lines: the event table and panels read the two-thruster
    # event layout
    return Verdict(status, head, lines, peak_delta=peak, threshold=res.config.detector.delta_threshold,
                   decidable_fraction=frac, faulty_thrusters=thr)


def inputs_verdict(inputs: Any) -> Verdict:
    """The verdict of a :class:`~mares_logs.report.inputs.ReportInputs`: the one the HTML report,
    the fleet index, ``--json`` and the rerun recording all show."""
    if getattr(inputs, "fdi_n", None) is not None:
        return verdict_n(inputs.fdi_n)
    det = detection_view(inputs.detection) if inputs.detection is not None else None
    v = verdict(det, inputs.analysis_skipped, min_decidable_fraction=inputs.settings.min_decidable_fraction,
                model_fit=inputs.model_fit if det is not None else None)
    for w in getattr(inputs.trace, "warnings", None) or []:
        v.lines.append(f"Caveat: {w}")
    return v


# -- mission summary ---------------------------------------------------------------------

def _iso_utc(unix_s: float | None) -> str:
    if unix_s is None or not math.isfinite(unix_s):
        return ""
    return _dt.datetime.fromtimestamp(unix_s, tz=_dt.UTC).strftime("%Y-%m-%d %H:%M:%S UTC")


def mode_durations(frame: Frame) -> dict[str, float]:
    """Time spent in each reported mode [s], each sample holding until the next one."""
    t, m = frame.series("mode")
    if t.size == 0:
        return {}
    ends = np.append(t[1:], frame.t[-1])
    out: dict[str, float] = {}
    for name, a, b in zip(m, t, ends):
        out[str(name)] = out.get(str(name), 0.0) + float(b - a)
    return out


def signal_gaps(frame: Frame, columns: tuple[str, ...], gap_factor: float = GAP_FACTOR
                ) -> dict[str, dict[str, float]]:
    """Per signal: number of gaps longer than gap_factor × its median interval, their total [s]."""
    out = {}
    for c in columns:
        t, _ = frame.series(c)
        br = gap_breaks(t, gap_factor)
        if br.size:
            out[c] = {"count": int(br.size), "total_s": float(np.sum(t[br] - t[br - 1])),
                      "longest_s": float(np.max(t[br] - t[br - 1]))}
    return out


KEY_SIGNALS = ("depth_m", "pitch_rad", "pitch_rate_rad_s", "thrust_stern_n", "thrust_bow_n")


def _counts(d: Any) -> dict[str, int]:
    return {str(k): int(v) for k, v in (d or {}).items() if isinstance(v, int | float) and v}


def mission_summary(frame: Frame, ingest_report: dict[str, Any], vehicle_name: str = "",
                    log_path: str = "", gap_factor: float = GAP_FACTOR) -> dict[str, Any]:
    """Vehicle, start, duration, depth range, modes, and the data-quality counts."""
    t_d, depth = frame.series("depth_m")
    meta = frame.meta
    modes = mode_durations(frame)
    rep = {**meta.ingest_report, **(ingest_report or {})}
    time_totals = dict(rep.get("time_totals", {}))
    decode = rep.get("decode") or {}
    mapping = rep.get("mapping") or {}
    unmapped = list(mapping.get("unmapped_tables") or [])
    unmapped_fields = mapping.get("unmapped_fields") or {}
    n_unmapped_fields = sum(len(v) for v in unmapped_fields.values())
    missing = mapping.get("missing") or {}
    dropped = _counts(decode.get("skipped"))
    for c in mapping.get("columns") or []:
        for kind in ("invalid", "out_of_bounds"):
            if c.get(kind):
                key = f"{c.get('column')} {kind.replace('_', ' ')}"
                dropped[key] = dropped.get(key, 0) + int(c[kind])
    return {
        "vehicle": meta.vehicle or vehicle_name or "unknown",
        "source": meta.source_path or log_path,
        "format": meta.source_format or rep.get("format", ""),
        "mapping": meta.mapping or rep.get("preset", ""),
        "start_utc": _iso_utc(meta.start_time_unix_s),
        "duration_s": frame.duration_s,
        "depth_min_m": float(np.min(depth)) if depth.size else float("nan"),
        "depth_max_m": float(np.max(depth)) if depth.size else float("nan"),
        "modes_s": modes,
        "columns": frame.columns_present(),
        "rates_hz": {c: r for c in KEY_SIGNALS if (r := frame.native_rate_hz(c))},
        "quality": {
            "gaps": signal_gaps(frame, tuple(c for c in KEY_SIGNALS if frame.has(c)), gap_factor),
            "dropped": dropped,
            "records_read": int(decode.get("records_read", 0) or 0),
            "stopped_early": bool(decode.get("stopped_early", False)),
            "stop_reason": str(decode.get("stop_reason", "") or ""),
            "time_fixes": _counts(time_totals),
            "has_mapping_report": bool(mapping),
            "unmapped": [str(u) for u in unmapped],
            "unmapped_fields": n_unmapped_fields,
            "missing": {str(k): str(v) for k, v in dict(missing).items()},
            "channels": [dict(c) for c in rep.get("channels") or []],  # every channel of the file (issue 20)
            "notes": [str(n) for n in (decode.get("notes") or [])]
            + [str(n) for n in (mapping.get("notes") or [])] + [str(n) for n in (rep.get("notes") or [])],
        },
    }
