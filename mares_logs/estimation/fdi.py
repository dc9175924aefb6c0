"""One call for the whole fault-detection stage: frame -> EKF trace -> detection -> summary.

The CLI (``mares-analyze fdi``), the report and notebooks all use :func:`run_fdi`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from .. import config as _config
from ..vehicle import VehicleParams
from .config import AnalysisConfig
from .detector import DetectionResult, FaultEvent, detect
from .ekf import run_ekf
from .measures import NisSummary, trace_nis_summary
from .trace import Trace
from .verdict import ModelFit, Stretch, Verdict, VerdictEvent, gamma_medians, no_fault_text, peak_decidable


@dataclass
class FdiResult:
    trace: Trace
    detection: DetectionResult
    nis: NisSummary
    config: AnalysisConfig
    config_hash: str  # hash of the effective configuration (analysis + vehicle), no file paths
    model_fit: NisSummary  # NIS over the decidable stretch before the first event (whole log if none)
    model_fit_scope: str = "over the log"  # or "before the first event"
    verdict: Verdict = field(init=False)  # built once, from the fields above (estimation.verdict)

    def __post_init__(self) -> None:
        self.verdict = build_verdict(self)

    @property
    def nis_mismatch(self) -> bool:
        """The filter is grossly inconsistent before any fault. With an event but no clean
        stretch before it, the NIS mixes model error with the fault's own effect, so it
        cannot call a mismatch."""
        if self.detection.events and self.model_fit_scope != "before the first event":
            return False
        r = self.model_fit.ratio
        return bool(np.isfinite(r) and r > self.config.detector.max_nis_ratio)

    @property
    def implausible_events(self) -> list[FaultEvent]:
        """Events whose faulty thruster would have to push *harder* than the vehicle file
        says (whole 95 % interval of its γ below ``min_fault_gamma``): a fault only removes
        thrust, so these point at a wrong thrust curve or vehicle file."""
        lim = self.config.detector.min_fault_gamma
        return [e for e in self.detection.events
                if (e.gamma_stern_ci95 if e.thruster == "stern" else e.gamma_bow_ci95)[1] < lim]

    @property
    def model_mismatch(self) -> bool:
        """The vehicle file (or the signals' units/signs) does not describe this vehicle, so
        γ and δ are not evidence: the filter is inconsistent before any event, or every
        event needs a thruster stronger than modelled."""
        ev = self.detection.events
        return self.nis_mismatch or (bool(ev) and len(self.implausible_events) == len(ev))

    @property
    def status(self) -> str:
        """The verdict's kind (``self.verdict.kind``)."""
        return self.verdict.kind

    def to_dict(self) -> dict:
        d = self.detection.to_dict()
        return {
            "source": self.trace.source,
            "status": self.verdict.kind,
            "verdict": self.verdict.text,
            **d,
            "nis": self.nis.to_dict(),
            "model_fit": self.model_fit.to_dict(),
            "model_mismatch": self.verdict.model_mismatch,
            "verdict_detail": self.verdict.to_dict(),
            "surge_source": self.trace.surge_source,
            "warnings": self.trace.warnings,
            "counts": self.trace.counts,
            "duration_s": float(self.trace.t[-1] - self.trace.t[0]) if len(self.trace) else 0.0,
            "config_hash": self.config_hash,
            "config": {"analysis": _config.to_dict(self.config), "vehicle_source": self.trace.config.get(
                "vehicle_source", ""), "depth_lever_arm_m": self.trace.config.get("depth_lever_arm_m")},
        }


def judge(trace: Trace, det: DetectionResult, acfg: AnalysisConfig) -> FdiResult:
    """The stage's result from its EKF trace and detection: filter consistency, the model-fit
    check and the verdict (what :func:`run_fdi` does after the filter and the detector)."""
    h = _config.config_hash({"analysis": _config.to_dict(acfg), "ekf": trace.config_hash})
    before = det.decidable.copy()
    if det.events:
        before &= trace.t < det.events[0].onset_s
    enough = before.any() and float(np.sum(np.diff(trace.t)[before[1:]])) >= 10.0  # s of pre-event data
    batch = acfg.detector.nis_batch_s
    fit = trace_nis_summary(trace, mask=before if enough else None, batch_s=batch)
    scope = "before the first event" if enough and det.events else "over the log"
    return FdiResult(trace, det, trace_nis_summary(trace, batch_s=batch), acfg, h, fit, scope)


def run_fdi(frame, vehicle: VehicleParams, acfg: AnalysisConfig, *, mode: str | None = None,
            progress=None) -> FdiResult:
    """Replay the EKF over ``frame`` and run the detector (``mode`` overrides the config's)."""
    if mode is not None:
        acfg = replace(acfg, detector=replace(acfg.detector, mode=mode))
    trace = run_ekf(frame, vehicle, acfg.ekf, progress=progress)
    from ..ingest.damage import input_damage

    trace.warnings.extend(input_damage(frame.meta.ingest_report or {}))  # never silent about damage
    return judge(trace, detect(trace, acfg.detector), acfg)


def _event(e: FaultEvent, cfg) -> VerdictEvent:
    stern = e.thruster == "stern"
    g, ci = (e.gamma_stern, e.gamma_stern_ci95) if stern else (e.gamma_bow, e.gamma_bow_ci95)
    other = "bow" if stern else "stern"
    return VerdictEvent(thruster=e.thruster, candidates=(e.thruster,), onset_s=e.onset_s, detected_s=e.detected_s,
                        identified_s=e.identified_s, peak_s=e.peak_s, end_s=e.end_s, peak_delta=e.peak_delta,
                        gamma=float(g), gamma_ci95=(float(ci[0]), float(ci[1])),
                        gamma_others={other: float(e.gamma_bow if stern else e.gamma_stern)},
                        confidence=float(e.confidence), note=identification_note(e, cfg))


def _text(res: FdiResult) -> str:
    """The verdict line for a mismatch or a fault (None-free: the caller handles the rest)."""
    ev = res.detection.events
    if res.model_mismatch and not res.nis_mismatch:
        e = res.implausible_events[0]
        stern = e.thruster == "stern"
        g, ci = (e.gamma_stern, e.gamma_stern_ci95) if stern else (e.gamma_bow, e.gamma_bow_ci95)
        return (f"MODEL MISMATCH: the detected event(s) need the {e.thruster} thruster to push harder than "
                f"the vehicle file allows (γ_{e.thruster[0]} = {g:.2f} [{ci[0]:.2f}, {ci[1]:.2f}], limit "
                f"{res.config.detector.min_fault_gamma:g}); a fault only removes thrust, so the thrust curve "
                f"or vehicle file does not describe this vehicle ({len(ev)} event(s) below, unconfirmed)")
    if res.model_mismatch:
        return (f"MODEL MISMATCH: mean NIS/dof = {res.model_fit.ratio:.1f} {res.model_fit_scope} (limit "
                f"{res.config.detector.max_nis_ratio:g}): the vehicle file does not describe this vehicle "
                f"or its signals; γ and δ are not evidence of a thruster fault"
                + (f" ({len(ev)} event(s) below, unconfirmed)" if ev else ""))
    parts = []
    for e in ev:
        stern = e.thruster == "stern"
        g, ci = (e.gamma_stern, e.gamma_stern_ci95) if stern else (e.gamma_bow, e.gamma_bow_ci95)
        parts.append(f"FAULT on {e.thruster} thruster: onset ≈ t={e.onset_s:.1f} s, "
                     f"detected t={e.detected_s:.2f} s, γ_{e.thruster[0]} = {g:.2f} "
                     f"[{ci[0]:.2f}, {ci[1]:.2f}] (95%) at t={e.identified_s:.1f} s, "
                     f"δ peak {e.peak_delta:.1f} at t={e.peak_s:.1f} s")
    return "; ".join(parts)


def build_verdict(res: FdiResult) -> Verdict:
    """The stage's one verdict (:mod:`.verdict`) from its detection and model-fit check."""
    det, cfg = res.detection, res.config.detector
    events = tuple(_event(e, det.config) for e in det.events)
    stretches = tuple(Stretch(u.start_s, u.end_s, u.reason) for u in det.undecidable)
    frac = 1.0 - det.undecidable_fraction()
    reasons: list[str] = []
    if res.nis_mismatch:
        reasons.append(f"mean NIS/dof = {res.model_fit.ratio:.2f} {res.model_fit_scope} (limit "
                       f"{cfg.max_nis_ratio:g})")
    for e in res.implausible_events if res.model_mismatch else []:
        reasons.append(f"the event at t={e.detected_s:.1f} s needs the {e.thruster} thruster to push harder "
                       f"than the vehicle file allows (γ 95 % interval wholly below {cfg.min_fault_gamma:g})")
    if res.model_mismatch:
        kind, text = "model_mismatch", _text(res)
    elif events:
        kind, text = "fault", _text(res)
    else:
        main = _main_reasons(det)
        kind, text = no_fault_text(frac, cfg.min_decidable_fraction, main, bool(det.undecidable))
        if kind == "undecidable":
            reasons.append(main)
    fit = res.model_fit
    mf = ModelFit(nis_ratio=fit.ratio, lower=fit.lower, upper=fit.upper, probability=fit.probability,
                  limit=cfg.max_nis_ratio, scope=res.model_fit_scope, updates=fit.updates,
                  autocorrelation_time=fit.autocorrelation_time, mismatch=kind == "model_mismatch")
    peak, peak_t = peak_decidable(det.t, det.delta, det.decidable)
    mismatch = kind == "model_mismatch"
    return Verdict(kind=kind, text=text, stage="pair", events=() if mismatch else events,
                   untrusted_events=events if mismatch else (), undecidable=stretches, decidable_fraction=frac,
                   min_decidable_fraction=cfg.min_decidable_fraction, model_fit=mf, reasons=tuple(reasons),
                   delta_threshold=cfg.delta_threshold, peak_delta=peak, peak_delta_t_s=peak_t,
                   thrusters=("stern", "bow"), vehicle=str(res.trace.config.get("vehicle", {}).get("name", "")),
                   gamma_median=gamma_medians(("stern", "bow"), _gammas(res.trace), det.decidable))


def _gammas(trace: Trace) -> np.ndarray:
    names = list(trace.state_names)
    return np.asarray(trace.x)[:, [names.index("gamma_stern"), names.index("gamma_bow")]]


def verdict(res: FdiResult) -> str:
    """The first line of the summary: the verdict's text."""
    return res.verdict.text


IDENTIFY_AT_TEXT = {"last": "the last estimate of the event's evidence",
                    "peak": "the estimate at the peak of δ",
                    "window": "the largest δ within {w:g} s of the detection"}


def identification_note(e, cfg) -> str:
    """Where the thruster was identified from, and how much of the event's evidence agrees
    (each decidable estimate with δ > δ_thr read on its own)."""
    other = "bow" if e.thruster == "stern" else "stern"
    where = IDENTIFY_AT_TEXT.get(e.identify_at, e.identify_at).format(w=cfg.identify_window_s)
    note = f"identified from {where}"
    if not np.isfinite(e.agreement):
        return note
    off = (1.0 - e.agreement) * e.evidence_s
    note += f" ({100 * e.agreement:.0f} % of {e.evidence_s:.1f} s of evidence points to the {e.thruster}"
    return note + (f", {off:.1f} s to the {other})" if off >= 0.005 else ")")


def _main_reasons(det: DetectionResult, most: int = 3) -> str:
    """The undecidable reasons covering most time, longest first (reason texts up to ':')."""
    cover: dict[str, float] = {}
    for u in det.undecidable:
        key = u.reason.split(":")[0].split(" (")[0]
        cover[key] = cover.get(key, 0.0) + (u.end_s - u.start_s)
    top = sorted(cover, key=cover.get, reverse=True)[:most]
    return "; ".join(f"{k}: {cover[k]:.0f} s" for k in top) or "no usable signals"


def format_summary(res: FdiResult) -> str:
    """Readable summary: verdict, events, undecidable stretches, filter consistency, config hash."""
    lines = [res.verdict.text]
    det, tr = res.detection, res.trace
    for e in det.events:
        lines.append(f"  {e.thruster}: onset {e.onset_s:.2f} s, detected {e.detected_s:.2f} s ({e.mode}), "
                     f"peak δ {e.peak_delta:.2f} at {e.peak_s:.2f} s, until {e.end_s:.2f} s; "
                     f"{identification_note(e, det.config)}; at {e.identified_s:.2f} s "
                     f"γ_s = {e.gamma_stern:+.2f} "
                     f"[{e.gamma_stern_ci95[0]:+.2f}, {e.gamma_stern_ci95[1]:+.2f}], "
                     f"γ_b = {e.gamma_bow:+.2f} [{e.gamma_bow_ci95[0]:+.2f}, {e.gamma_bow_ci95[1]:+.2f}], "
                     f"confidence {e.confidence:.3f}")
    if det.undecidable:
        lines.append(f"undecidable: {len(det.undecidable)} stretch(es), "
                     f"{100 * det.undecidable_fraction():.0f}% of the log")
        for u in det.undecidable[:10]:
            lines.append(f"  {u.start_s:8.2f} – {u.end_s:8.2f} s  {u.reason}")
        if len(det.undecidable) > 10:
            lines.append(f"  … {len(det.undecidable) - 10} more (see --json)")
    dmax = float(np.nanmax(det.delta)) if det.delta.size else float("nan")
    if det.config.measure == "paper" or det.paper_delta is None:
        lines.append(f"δ max {dmax:.2f} (threshold {det.config.delta_threshold:g}, mode {det.config.mode})")
    else:  # the deciding measure is δ_H (estimation/glr.py); the paper's δ (eq. 12) beside it
        pmax = float(np.nanmax(det.paper_delta)) if det.paper_delta.size else float("nan")
        lines.append(f"δ max {dmax:.2f} (single-fault δ_H, σ_c {det.config.common_mode_sigma:g}; paper's eq. 12 "
                     f"δ max {pmax:.2f}; threshold {det.config.delta_threshold:g}, mode {det.config.mode})")
    n = res.nis
    per = ", ".join(f"{k} {v:.2f}" for k, v in n.per_measurement.items())
    lines.append(f"filter: mean NIS/dof = {n.ratio:.3f} over {n.updates} updates, "
                 f"{int(n.probability * 100)}% "
                 f"bounds [{n.lower:.3f}, {n.upper:.3f}] (NIS autocorrelation time τ = "
                 f"{n.autocorrelation_time:.2f}): {n.describe()}; per measurement ν²/S: {per}")
    for w in tr.warnings:
        lines.append(f"warning: {w}")
    lines.append(f"config hash {res.config_hash} (analysis {res.config.source or 'defaults'}, "
                 f"vehicle {tr.config.get('vehicle_source', '')}, "
                 f"lever arm {tr.config.get('depth_lever_arm_m')} m)")
    return "\n".join(lines)
