"""One call for the whole fault-detection stage: frame -> EKF trace -> detection -> summary.

The CLI (``mares-analyze fdi``), the report and notebooks all use :func:`run_fdi`.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .. import config as _config
from ..vehicle import VehicleParams
from .config import AnalysisConfig
from .detector import DetectionResult, detect
from .ekf import run_ekf
from .measures import NisSummary, trace_nis_summary
from .trace import Trace


@dataclass
class FdiResult:
    trace: Trace
    detection: DetectionResult
    nis: NisSummary
    config: AnalysisConfig
    config_hash: str  # hash of the effective configuration (analysis + vehicle)
    model_fit: NisSummary  # NIS over the decidable stretch before the first event (whole log if none)
    model_fit_scope: str = "over the log"  # or "before the first event"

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
    def implausible_events(self) -> list:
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
        """The verdict's kind, as :func:`verdict` words it: "model_mismatch", "fault",
        "undecidable" (no stretch of the log could be judged) or "no_fault"."""
        if self.model_mismatch:
            return "model_mismatch"
        if self.detection.events:
            return "fault"
        if self.detection.undecidable_fraction() >= 0.999:
            return "undecidable"
        return "no_fault"

    def to_dict(self) -> dict:
        d = self.detection.to_dict()
        return {
            "source": self.trace.source,
            "status": self.status,
            "verdict": verdict(self),
            **d,
            "nis": self.nis.to_dict(),
            "model_fit": self.model_fit.to_dict(),
            "model_mismatch": self.model_mismatch,
            "surge_source": self.trace.surge_source,
            "warnings": self.trace.warnings,
            "counts": self.trace.counts,
            "duration_s": float(self.trace.t[-1] - self.trace.t[0]) if len(self.trace) else 0.0,
            "config_hash": self.config_hash,
            "config": {"analysis": _config.to_dict(self.config), "vehicle_source": self.trace.config.get(
                "vehicle_source", ""), "depth_lever_arm_m": self.trace.config.get("depth_lever_arm_m")},
        }


def run_fdi(frame, vehicle: VehicleParams, acfg: AnalysisConfig, *, mode: str | None = None,
            progress=None) -> FdiResult:
    """Replay the EKF over ``frame`` and run the detector (``mode`` overrides the config's)."""
    if mode is not None:
        acfg = replace(acfg, detector=replace(acfg.detector, mode=mode))
    trace = run_ekf(frame, vehicle, acfg.ekf, progress=progress)
    from ..ingest.damage import input_damage

    trace.warnings.extend(input_damage(frame.meta.ingest_report or {}))  # never silent about damage
    det = detect(trace, acfg.detector)
    h = _config.config_hash({"analysis": _config.to_dict(replace(acfg, source="")), "ekf": trace.config_hash})
    before = det.decidable.copy()
    if det.events:
        before &= trace.t < det.events[0].onset_s
    enough = before.any() and float(np.sum(np.diff(trace.t)[before[1:]])) >= 10.0  # s of pre-event data
    fit = trace_nis_summary(trace, mask=before if enough else None)
    scope = "before the first event" if enough and det.events else "over the log"
    return FdiResult(trace, det, trace_nis_summary(trace), acfg, h, fit, scope)


def verdict(res: FdiResult) -> str:
    """The first line of the summary."""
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
    if ev:
        parts = []
        for e in ev:
            stern = e.thruster == "stern"
            g, ci = (e.gamma_stern, e.gamma_stern_ci95) if stern else (e.gamma_bow, e.gamma_bow_ci95)
            parts.append(f"FAULT on {e.thruster} thruster: onset ≈ t={e.onset_s:.1f} s, "
                         f"detected t={e.detected_s:.2f} s, γ_{e.thruster[0]} = {g:.2f} "
                         f"[{ci[0]:.2f}, {ci[1]:.2f}] (95%) at t={e.identified_s:.1f} s, "
                         f"δ peak {e.peak_delta:.1f} at t={e.peak_s:.1f} s")
        return "; ".join(parts)
    frac = res.detection.undecidable_fraction()
    if frac >= 0.999:
        return "UNDECIDABLE: no stretch of the log could be judged (" + _main_reasons(res.detection) + ")"
    if res.detection.undecidable:
        return (f"no fault detected where decidable ({100 * (1 - frac):.0f}% of the log; "
                "see undecidable stretches)")
    return "no fault detected"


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
    lines = [verdict(res)]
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
    state = "consistent" if n.consistent else "NOT consistent (model error or mistuned noise)"
    per = ", ".join(f"{k} {v:.2f}" for k, v in n.per_measurement.items())
    lines.append(f"filter: mean NIS/dof = {n.ratio:.3f} over {n.updates} updates, "
                 f"{int(n.probability * 100)}% "
                 f"bounds [{n.lower:.3f}, {n.upper:.3f}]: {state}; per measurement ν²/S: {per}")
    for w in tr.warnings:
        lines.append(f"warning: {w}")
    lines.append(f"config hash {res.config_hash} (analysis {res.config.source or 'defaults'}, "
                 f"vehicle {tr.config.get('vehicle_source', '')}, "
                 f"lever arm {tr.config.get('depth_lever_arm_m')} m)")
    return "\n".join(lines)
