"""The first screen in data: the verdict's sentences, the mission summary and the data quality.

The verdict itself is the estimation stage's (:class:`~mares_logs.estimation.verdict.Verdict`);
this module words it for people (:func:`verdict_lines`) and never decides anything. Times are
seconds since log start (t_s).
"""

from __future__ import annotations

import datetime as _dt
import math
from typing import TYPE_CHECKING, Any

import numpy as np

from ..frame import Frame
from .decimate import GAP_FACTOR, gap_breaks

if TYPE_CHECKING:
    from ..estimation.verdict import ModelFit, Verdict, VerdictEvent
    from .inputs import ReportInputs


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


def event_sentence(ev: VerdictEvent, threshold: float) -> str:
    """One line a person reads: which thruster, when, how much force is left, how sure."""
    lo, hi = ev.gamma_ci95
    left = 1.0 - ev.gamma
    if ev.gamma > 1.0:
        effect = f"it pushes the wrong way, with about {-left:.0%} of the commanded force reversed"
    elif ev.gamma > 0.0:
        effect = f"it delivers about {max(left, 0):.0%} of the commanded force"
    else:
        effect = f"it delivers about {left:.0%} of the commanded force (more than commanded)"
    ratio = ev.peak_delta / threshold if threshold > 0 else float("nan")
    ci = f"95 % interval {lo:.2f} to {hi:.2f}" if math.isfinite(lo) and math.isfinite(hi) else "no interval"
    pair = ev.thruster in ("stern", "bow")
    sym = (lambda n: f"γ_{n[0]}") if pair else (lambda n: f"γ_{n}")
    others = "; ".join(f"{sym(n)} = {g:.2f}" for n, g in ev.gamma_others.items())
    sure = (f" Confidence that γ_s and γ_b differ: {fmt_confidence(ev.confidence)}."
            if math.isfinite(ev.confidence) else "")
    who = f"{ev.thruster.capitalize()} thruster" if pair else f"Thruster {ev.thruster}"
    if ev.ambiguous:
        who += f" (or {', '.join(ev.candidates[1:])}: the data cannot tell them apart)"
    return (f"{who}: fault from {fmt_t(ev.onset_s)}, detected at "
            f"{fmt_t(ev.detected_s)}. At {fmt_t(ev.identified_s)} (the estimate it was identified "
            f"from) {sym(ev.thruster)} = "
            f"{ev.gamma:.2f} ({ci}): {effect}{'; ' + others if others else ''}. "
            f"δ peaked at {ev.peak_delta:.1f} at {fmt_t(ev.peak_s)}, {ratio:.1f} × the threshold "
            f"{threshold:g}.{sure}")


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


def _fit_sentence(fit: ModelFit) -> str:
    p = f"{100 * fit.probability:.0f} %" if math.isfinite(fit.probability) else "χ²"
    return (f"mean NIS/dof = {fit.nis_ratio:.2f} ({fit.scope}, {fit.updates:,} updates), where a filter "
            f"that fits gives about 1 ({p} bounds [{fit.lower:.2f}, {fit.upper:.2f}], NIS autocorrelation "
            f"time {fit.autocorrelation_time:.1f}; model mismatch above {fit.limit:g})")


def verdict_lines(v: Verdict, warnings: list[str] = ()) -> list[str]:
    """The sentences under the verdict's headline (:attr:`Verdict.text`), all read from the verdict."""
    lines: list[str] = []
    stretches = len(v.undecidable)
    und_s = sum(u.end_s - u.start_s for u in v.undecidable)
    what = f"{stretches} undecidable stretch{'es' if stretches > 1 else ''}"
    why = f" ({'; '.join(sorted({u.reason.split(' (')[0].split(':')[0] for u in v.undecidable})[:4])})" \
        if v.undecidable else ""
    if v.kind == "not_analysed":
        lines += list(v.reasons)
    elif v.kind == "model_mismatch":
        lines += [f"Reason: {r}." for r in v.reasons]
        lines.append(f"The filter's fit: {_fit_sentence(v.model_fit)}.")
        lines.append("So γ and δ are not evidence of a thruster fault, nor of its absence: the vehicle file, or "
                     "the signals' units or signs, do not describe this vehicle.")
        if v.untrusted_events:
            n = len(v.untrusted_events)
            thr = sorted({e.thruster for e in v.untrusted_events})
            lines.append(f"The detector flagged {n} event{'s' if n > 1 else ''} ({', '.join(thr)}); "
                         f"{'they are' if n > 1 else 'it is'} listed below as not trusted.")
        lines.append(MISMATCH_ADVICE)
    elif v.kind == "fault":
        lines += [event_sentence(e, v.delta_threshold) for e in v.events]
        lines += [f"Ambiguity: {e.note}" for e in v.events if e.ambiguous and e.note]
    else:
        frac = v.decidable_fraction
        if frac > 1e-3:
            lines.append(f"δ stayed below the threshold {v.delta_threshold:g} in the {pct(frac)} of the dive that "
                         f"could be judged (peak {v.peak_delta:.2f} at {fmt_t(v.peak_delta_t_s)}).")
        if v.kind == "undecidable":
            lines.append(f"{fmt_duration(und_s)} ({what}) could not be judged{why}; no fault is claimed "
                         "either way." if stretches else "The γ estimates never had the evidence to decide.")
        elif stretches:
            lines.append(f"{fmt_duration(und_s)} ({what}) could not be judged{why}; no claim is made about them.")
    if v.stage == "any_layout":
        lines.append(f"Judged with one γ per thruster ({', '.join(v.thrusters)}) of {v.vehicle}; "
                     f"{pct(v.decidable_fraction)} of the dive decidable.")
    if v.gamma_median:
        sym = (lambda n: f"γ_{n[0]}") if v.stage == "pair" else (lambda n: n)
        lines.append("γ median over decidable time: " + ", ".join(f"{sym(n)} {g:+.2f}"
                                                                for n, g in v.gamma_median.items()))
    if v.kind not in ("not_analysed", "model_mismatch"):
        fit = v.model_fit
        if math.isfinite(fit.nis_ratio):
            lines.append(f"Filter fit: {_fit_sentence(fit)}.")
    lines += [f"Caveat: {w}" for w in warnings]
    return lines


def inputs_verdict(inputs: ReportInputs) -> Verdict:
    """The verdict of a :class:`~mares_logs.report.inputs.ReportInputs`: the estimation stage's own
    (``inputs.fdi.verdict``), the one the HTML report, the fleet index, ``--json`` and the rerun
    recording all show."""
    return inputs.verdict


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
