"""The fault-detection stage for any thruster layout: frame -> N-thruster EKF trace ->
detection -> verdict (issue 13). MARES logs with stern/bow columns keep the paper's stage
(:mod:`.fdi`); vehicles without that pair (BlueROV2, Heavy, any vehicle file) use this one.

A FAULT verdict must explain the data (issue 13, item 4); otherwise MODEL MISMATCH with its
reason:
- the innovations are inconsistent over the decidable log (mean NIS/dof > ``max_nis_ratio``);
- after the event, the other thrusters' γ are not healthy: their median |γ| exceeds
  ``[detector] max_healthy_gamma`` (a single fault leaves the others near 0; a model that does not
  describe the vehicle moves all of them);
- the identified thruster would have to push harder than modelled (its whole 95 % interval
  of γ below ``min_fault_gamma``: a fault only removes thrust);
- the ingest's own plausibility checks flagged motors whose direction contradicts the log's
  MOT_n_DIRECTION (then γ of those motors is not evidence).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace

import numpy as np

from .. import config as _config
from ..vehicle import VehicleParams
from .config import AnalysisConfig
from .detector_n import DetectionN, FaultEventN, detect_n
from .ekf_n import TraceN, replay_n
from .measures import NisSummary, trace_nis_summary
from .verdict import ModelFit, Verdict, VerdictEvent, gamma_medians, mask_stretches, no_fault_text, peak_decidable


@dataclass
class FdiResultN:
    trace: TraceN
    detection: DetectionN
    config: AnalysisConfig
    config_hash: str
    nis_ratio: float  # mean NIS/dof over the decidable steps
    mismatch_reasons: list[str]
    vehicle_name: str
    nis: NisSummary = field(default=None)  # the same ratio with its autocorrelation-aware χ² bounds
    verdict: Verdict = field(init=False)  # built once (estimation.verdict)

    def __post_init__(self) -> None:
        if self.nis is None:
            self.nis = trace_nis_summary(self.trace, mask=self.detection.decidable,
                                         batch_s=self.config.detector.nis_batch_s)
        self.verdict = build_verdict_n(self)

    @property
    def model_mismatch(self) -> bool:
        return bool(self.mismatch_reasons)

    @property
    def status(self) -> str:
        """The verdict's kind (``self.verdict.kind``)."""
        return self.verdict.kind

    def to_dict(self) -> dict:
        tr = self.trace
        g = tr.gamma[self.detection.decidable] if self.detection.decidable.any() else tr.gamma
        return {
            "source": tr.source, "status": self.verdict.kind, "verdict": self.verdict.text,
            "vehicle": self.vehicle_name, "model_mismatch": self.model_mismatch,
            "mismatch_reasons": self.mismatch_reasons,
            **self.detection.to_dict(),
            "events": [asdict(e) for e in self.detection.events],
            "gamma_median_decidable": dict(zip(tr.thrusters, np.median(g, axis=0).round(4).tolist())),
            "nis_ratio": self.nis_ratio, "nis": self.nis.to_dict(), "verdict_detail": self.verdict.to_dict(),
            "measurements": list(tr.meas_names), "warnings": tr.warnings,
            "duration_s": float(tr.t[-1] - tr.t[0]), "config_hash": self.config_hash,
        }


def _event_n(e: FaultEventN, tr: TraceN, note: str | None = None) -> VerdictEvent:
    k = int(np.clip(np.searchsorted(tr.t, e.identified_s), 0, tr.t.size - 1))
    others = {n: float(tr.gamma[k, j]) for j, n in enumerate(tr.thrusters) if n != e.thruster}
    cands = (e.thruster, *[c for c in e.ambiguity if c != e.thruster])
    return VerdictEvent(thruster=e.thruster, candidates=cands, onset_s=e.onset_s, detected_s=e.detected_s,
                        identified_s=e.identified_s, peak_s=e.peak_s, end_s=e.end_s, peak_delta=e.peak_delta,
                        gamma=float(e.gamma), gamma_ci95=(float(e.gamma_ci95[0]), float(e.gamma_ci95[1])),
                        gamma_others=others, note=e.ambiguity_reason if note is None else note)


def build_verdict_n(res: FdiResultN) -> Verdict:
    """The N-thruster stage's verdict (:mod:`.verdict`): the same type and rules as the paper stage's."""
    det, tr, cfg = res.detection, res.trace, res.config.detector
    ev = det.events
    events = tuple(_event_n(e, tr) for e in ev)
    frac = 1.0 - det.undecidable_fraction()
    why = "; ".join(det.undecidable_reasons) or "no usable signals"
    reasons = list(res.mismatch_reasons)
    if res.model_mismatch:
        kind = "model_mismatch"
        text = ("MODEL MISMATCH: " + "; ".join(res.mismatch_reasons) + "; γ and δ are not evidence of a thruster fault"
                + (f" ({len(ev)} event(s) below, unconfirmed)" if ev else ""))
    elif ev:
        kind, parts = "fault", []
        for e in ev:
            who = e.thruster if len(e.ambiguity) < 2 else " or ".join(e.ambiguity) + " (ambiguous)"
            parts.append(f"FAULT on {who}: onset ≈ t={e.onset_s:.1f} s, detected t={e.detected_s:.2f} s, "
                         f"γ_{e.thruster} = {e.gamma:.2f} [{e.gamma_ci95[0]:.2f}, {e.gamma_ci95[1]:.2f}] (95%) "
                         f"at t={e.identified_s:.1f} s, δ peak {e.peak_delta:.1f} at t={e.peak_s:.1f} s")
        text = "; ".join(parts)
    else:
        kind, text = no_fault_text(frac, cfg.min_decidable_fraction, why, frac < 1.0)
        if kind == "undecidable":
            reasons.append(why)
    n = res.nis
    mf = ModelFit(nis_ratio=res.nis_ratio, lower=n.lower, upper=n.upper, probability=n.probability,
                  limit=cfg.max_nis_ratio, scope="over the decidable log", updates=n.updates,
                  autocorrelation_time=n.autocorrelation_time, mismatch=kind == "model_mismatch")
    peak, peak_t = peak_decidable(tr.t, det.delta, det.decidable)
    mismatch = kind == "model_mismatch"
    # δ excursions whose γ never cleared [detector] min_confirmed_gamma are not faults: untrusted, with why
    unconfirmed = tuple(_event_n(e, tr, f"unconfirmed: γ_{e.thruster} never cleared {cfg.min_confirmed_gamma:g} with "
                                     "95 % confidence") for e in det.unconfirmed)
    return Verdict(kind=kind, text=text, stage="any_layout", events=() if mismatch else events,
                   untrusted_events=(events if mismatch else ()) + unconfirmed,
                   undecidable=mask_stretches(tr.t, ~det.decidable, why),
                   decidable_fraction=frac, min_decidable_fraction=cfg.min_decidable_fraction, model_fit=mf,
                   reasons=tuple(reasons), delta_threshold=cfg.delta_threshold, peak_delta=peak,
                   peak_delta_t_s=peak_t, thrusters=tuple(tr.thrusters), vehicle=res.vehicle_name,
                   gamma_median=gamma_medians(tr.thrusters, tr.gamma, det.decidable))


def _direction_flags(frame) -> list[str]:
    plaus = (frame.meta.extra or {}).get("ardusub", {}).get("plausibility", {})
    out = []
    for m in plaus.get("mixer", []) or []:
        if m.get("suspect_motors"):
            out.append(f"the ingest's mixer check: {m.get('result', '')}")
    return out


def run_fdi_n(frame, vehicle: VehicleParams, acfg: AnalysisConfig, *, mode: str | None = None) -> FdiResultN:
    """Replay the N-thruster EKF over ``frame`` and judge it (module docstring)."""
    if mode is not None:
        acfg = replace(acfg, detector=replace(acfg.detector, mode=mode))
    from ..vehicle.flown import flown_vehicle

    # the log's motor directions decide which side of each limit is the propeller's weak one
    tr = replay_n(frame, flown_vehicle(vehicle, frame), acfg.ekf)
    from ..ingest.damage import input_damage

    tr.warnings.extend(input_damage(frame.meta.ingest_report or {}))  # never silent about damage
    det = detect_n(tr, acfg.detector)
    dec = det.decidable
    nis = float(np.nansum(tr.nis[dec]) / max(1, tr.nis_dof[dec].sum())) if dec.any() else float("nan")
    reasons: list[str] = []
    lim = acfg.detector.max_nis_ratio
    if np.isfinite(nis) and nis > lim:
        reasons.append(f"mean NIS/dof = {nis:.1f} over the decidable log (limit {lim:g}): the vehicle file "
                       "does not describe this vehicle or its signals")
    thr = acfg.detector.delta_threshold
    for e in det.events:
        # the other thrusters' γ over the event's evidence (decidable, δ above threshold), each
        # while it was commanded: one step can catch a transient, the event's median cannot
        ev = dec & (det.delta > thr) & (tr.t >= e.detected_s) & (tr.t <= e.end_s)
        meds = [float(np.median(tr.gamma[ev & det.active[:, j], j])) for j, n in enumerate(tr.thrusters)
                if n not in e.ambiguity and (ev & det.active[:, j]).any()]
        if meds:
            med = float(np.median(np.abs(meds)))
            if med > acfg.detector.max_healthy_gamma:
                reasons.append(f"during the event at t={e.detected_s:.1f} s the other thrusters' median |γ| is "
                               f"{med:.2f} (healthy band {acfg.detector.max_healthy_gamma:g}): no single fault "
                               "explains the data")
        if e.gamma_ci95[1] < acfg.detector.min_fault_gamma:
            reasons.append(f"the event at t={e.detected_s:.1f} s needs {e.thruster} to push harder than modelled "
                           f"(γ = {e.gamma:.2f})")
    if det.events:  # the log's own PWMs contradict its motor directions: those γ are not evidence
        reasons += _direction_flags(frame)
    h = _config.config_hash({"analysis": _config.to_dict(acfg), "ekf": tr.config_hash})
    return FdiResultN(tr, det, acfg, h, nis, reasons, vehicle.name)


def format_summary_n(res: FdiResultN) -> str:
    tr, det = res.trace, res.detection
    lines = [res.verdict.text, f"vehicle: {res.vehicle_name}; thrusters monitored: {', '.join(tr.thrusters)}; "
             f"measurements: {', '.join(tr.meas_names)}"]
    for e in det.events:
        if e.ambiguity_reason:
            lines.append(f"  ambiguity: {e.ambiguity_reason}")
    for e in det.unconfirmed:
        lines.append(f"  unconfirmed (not a fault): δ above threshold at t={e.onset_s:.1f}–{e.end_s:.1f} s, peak "
                     f"{e.peak_delta:.1f}, but γ_{e.thruster} = {e.gamma:.2f} [{e.gamma_ci95[0]:.2f}, "
                     f"{e.gamma_ci95[1]:.2f}] never cleared {res.config.detector.min_confirmed_gamma:g} "
                     "with 95 % confidence")
    g = tr.gamma[det.decidable] if det.decidable.any() else tr.gamma
    lines.append("γ median over decidable time: " + ", ".join(f"{n} {v:+.2f}" for n, v in
                                                            zip(tr.thrusters, np.median(g, axis=0))))
    n = res.nis
    lines.append(f"filter consistency: mean NIS/dof {res.nis_ratio:.2f}, {int(n.probability * 100)}% bounds "
                 f"[{n.lower:.3f}, {n.upper:.3f}] (τ = {n.autocorrelation_time:.2f}): {n.describe()}; decidable "
                 f"{100 * (1 - det.undecidable_fraction()):.0f}% of {tr.t[-1] - tr.t[0]:.0f} s"
                 + (f" (undecidable: {'; '.join(det.undecidable_reasons)})" if det.undecidable_reasons else ""))
    for w in tr.warnings:
        lines.append(f"warning: {w}")
    lines.append(f"config hash: {res.config_hash}")
    return "\n".join(lines)
