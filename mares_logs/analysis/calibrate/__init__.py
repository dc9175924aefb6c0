"""Calibrate a vehicle file on a dive the user says is healthy, then monitor later dives with
it (issue 13, item 3; docs/calibration.md).

    calibrate_vehicle(frame, vehicle, analysis, cfg, span_s=None) -> Calibration

1. The N-thruster EKF replays the log with the vehicle file (:mod:`mares_logs.estimation.ekf_n`):
   unmeasured surge/sway velocities for the trajectory, and NIS/dof with the file's values.
2. The trajectory (:mod:`.data`) and the corrections the configuration asks for on every
   measured, modelled DOF (:mod:`.params`) are fitted by integral equation error (:mod:`.fit`),
   with 95 % intervals and identifiability warnings.
3. Effective thruster gains (:mod:`.gains`): the EKF replays the span with the corrected file
   and each gain absorbs its thruster's median γ, until a healthy dive reads γ ≈ 0.
4. The corrected vehicle replays the same span: NIS/dof with the corrected values. A
   ``holdout_s`` span (cross-validation: e.g. calibrate on the first half, judge the second)
   is replayed with both files too.

The result is a :class:`Calibration` (``to_dict()`` for JSON, ``summary_lines()`` for people,
``vehicle`` for :func:`~mares_logs.analysis.vehicle_file.write_corrected_vehicle`).
"""

from __future__ import annotations

from dataclasses import dataclass

from ...errors import AnalysisError
from ...estimation import AnalysisConfig
from ...estimation.ekf_n import replay_n
from ...vehicle import VehicleParams
from ..validation import slice_frame
from .config import CalibrateConfig, load_calibrate_config
from .data import CalibData, build_calib_data
from .fit import CalEstimate, fit_corrections
from .gains import fit_gains
from .params import DOF_LABEL, candidates

__all__ = ["Calibration", "CalibrateConfig", "Judgement", "calibrate_vehicle", "calibration_header", "halves",
           "judge_span", "load_calibrate_config"]


@dataclass(frozen=True)
class Judgement:
    """The FDI stage on one span with one vehicle file."""

    span_s: tuple[float, float]
    vehicle: str  # "file" | "calibrated"
    verdict: str  # FdiResultN.status: fault | no_fault | undecidable | model_mismatch
    nis_ratio: float
    decidable_fraction: float

    def to_dict(self) -> dict:
        return {"span_s": list(self.span_s), "vehicle": self.vehicle, "verdict": self.verdict,
                "nis_per_dof": self.nis_ratio, "decidable_fraction": self.decidable_fraction}


def judge_span(frame, vp: VehicleParams, acfg: AnalysisConfig, span_s, label: str) -> Judgement:
    from ...estimation.fdi_n import run_fdi_n

    part = slice_frame(frame, *span_s) if span_s is not None else frame
    res = run_fdi_n(part, vp, acfg)
    t = res.trace.t
    return Judgement((float(t[0]), float(t[-1])), label, res.status, float(res.nis_ratio),
                     float(1 - res.detection.undecidable_fraction()))


@dataclass
class Calibration:
    source: str
    vehicle_name: str
    status: str  # "ok" | "no_estimates" | "unreliable" (estimates shown, no file: see reason)
    reason: str
    span_s: tuple[float, float]
    fitted_s: float
    n_windows: int
    dofs: tuple[str, ...]
    parameters: dict[str, CalEstimate]
    rms_nominal: dict[str, float]
    rms_fitted: dict[str, float]
    judgements: list[Judgement]
    warnings: list[str]
    notes: list[str]
    vehicle: VehicleParams | None = None
    config_source: str = ""

    def to_dict(self) -> dict:
        return {"source": self.source, "vehicle": self.vehicle_name, "status": self.status, "reason": self.reason,
                "span_s": list(self.span_s), "fitted_s": self.fitted_s, "windows": self.n_windows,
                "dofs": list(self.dofs), "parameters": {k: v.to_dict() for k, v in self.parameters.items()},
                "residual_rms": {d: {"file": self.rms_nominal.get(d), "calibrated": self.rms_fitted.get(d)}
                                 for d in self.dofs},
                "judgements": [j.to_dict() for j in self.judgements], "warnings": list(self.warnings),
                "notes": list(self.notes), "config": self.config_source}

    def summary_lines(self) -> list[str]:
        out = [f"vehicle calibration of {self.vehicle_name} on {self.source}",
               f"  span {self.span_s[0]:.1f}–{self.span_s[1]:.1f} s, {self.fitted_s:.0f} s fitted in "
               f"{self.n_windows} windows; DOFs: {', '.join(self.dofs) or 'none'}"]
        if self.status == "no_estimates":
            out.append(f"no calibration: {self.reason}")
            return out
        if self.status == "unreliable":
            out.insert(0, f"CALIBRATION UNRELIABLE: {self.reason}")
        out.append(f"  {'parameter':18s} {'file':>10s} {'calibrated':>11s} {'95 % interval':>24s}  unit")
        for e in self.parameters.values():
            if e.status == "estimated":
                ci = f"[{e.ci95[0]:.4g}, {e.ci95[1]:.4g}]"
                flag = " *" if e.significant else ""
                out.append(f"  {e.name:18s} {e.nominal:10.4g} {e.value:11.4g} {ci:>24s}  {e.unit}{flag}"
                           + (f"  ({e.note})" if e.note else ""))
        for e in self.parameters.values():
            if e.status != "estimated":
                shown = "(fixed)" if e.status == "fixed" else f"{e.value:.4g}"
                out.append(f"  {e.name:18s} {e.nominal:10.4g} {shown:>11s}  {e.note}")
        out.append("  (* the file's value is outside the interval)")
        out.append("  equation-error RMS per DOF, file → calibrated: " + ", ".join(
            f"{d} {self.rms_nominal[d]:.3g} → {self.rms_fitted[d]:.3g}" for d in self.dofs))
        for j in self.judgements:
            out.append(f"  FDI {j.span_s[0]:.0f}–{j.span_s[1]:.0f} s with the {j.vehicle} vehicle: {j.verdict}, "
                       f"NIS/dof {j.nis_ratio:.2f}, decidable {100 * j.decidable_fraction:.0f}%")
        out += [f"warning: {w}" for w in self.warnings]
        out += [f"note: {n}" for n in self.notes]
        return out


def calibrate_vehicle(frame, vp: VehicleParams, acfg: AnalysisConfig, cfg: CalibrateConfig | None = None, *,
                      span_s: tuple[float, float] | None = None,
                      holdout_s: tuple[float, float] | None = None) -> Calibration:
    """Fit ``vp`` on ``frame`` (within ``span_s``, frame time [s]); module doc."""
    cfg = cfg or load_calibrate_config()
    src = frame.meta.source_path or "frame"
    part = slice_frame(frame, *span_s) if span_s is not None else frame
    trace = replay_n(part, vp, acfg.ekf)
    data: CalibData = build_calib_data(part, vp, cfg.data, span_s=span_s, trace=trace)
    dofs = tuple(DOF_LABEL[j] for j in data.dofs)
    base = dict(source=src, vehicle_name=vp.name, span_s=data.span_s, fitted_s=data.fitted_s,
                n_windows=int(data.windows.shape[0]), dofs=dofs, notes=list(data.notes),
                config_source=cfg.source)
    if data.windows.shape[0] < cfg.data.min_windows:
        return Calibration(status="no_estimates", reason=(
            f"{data.windows.shape[0]} usable windows of {cfg.data.window_s:g} s (need {cfg.data.min_windows}): "
            f"deeper than {cfg.data.min_depth_m:g} m with every signal logged"), parameters={}, rms_nominal={},
            rms_fitted={}, judgements=[], warnings=[], **base)
    params = candidates(vp, data.dofs, cfg)
    if not params:
        raise AnalysisError(f"{src}: nothing to calibrate ([parameters] turns every kind off, or no DOF is measured)")
    out = fit_corrections(data, vp, params, cfg)
    calibrated = out.vehicle
    estimates = dict(out.estimates)
    notes = list(data.notes)
    if cfg.parameters.effective_gains:
        calibrated, gains, gnotes = fit_gains(part, calibrated, acfg, cfg.gains)
        estimates.update(gains)
        notes += gnotes
    base["notes"] = notes
    judgements = []
    span = data.span_s
    for label, v in (("file", vp), ("calibrated", calibrated)):
        judgements.append(judge_span(frame, v, acfg, span, label))
    if holdout_s is not None:
        for label, v in (("file", vp), ("calibrated", calibrated)):
            judgements.append(judge_span(frame, v, acfg, holdout_s, label))
    warnings = list(out.warnings)
    at_bound = [e.name for e in estimates.values() if e.status == "bound" and e.name.startswith("gain_")]
    unsettled = any(n.startswith("thruster gains did not settle") for n in notes)
    before, after = judgements[0], judgements[1]
    why = ""
    if at_bound or unsettled:
        # a gain that runs to its bound, or γ that never settles, means the file cannot describe the
        # vehicle with these data (a MOT_n_DIRECTION the log does not state, a wrong thrust curve):
        # a file written from it would be trusted for the wrong reason
        why = ((f"thruster gain(s) {', '.join(g[5:] for g in at_bound)} ran to their bounds" if at_bound
                else "the thrusters' γ did not settle") + ": the log's thrust and motion disagree more than a "
               "calibration can explain (a MOT_n_DIRECTION the log does not state, a wrong thrust curve or frame)")
    elif after.decidable_fraction < acfg.detector.min_decidable_fraction:
        why = (f"only {100 * after.decidable_fraction:.0f} % of the fitted span can be judged (surface, saturation, "
               "idle thrusters): not a dive to calibrate on")
    elif after.nis_ratio > max(1.5, 1.5 * before.nis_ratio):
        # the calibrated file must explain its own dive at least as well as the input file did
        why = (f"the calibrated file explains its own dive worse than the input file (NIS/dof {before.nis_ratio:.2f} "
               f"-> {after.nis_ratio:.2f})")
    if why:
        return Calibration(status="unreliable", reason=f"{why}; no vehicle file written",
            parameters=estimates, rms_nominal=out.rms_nominal, rms_fitted=out.rms_fitted, judgements=judgements,
            warnings=warnings, **base)
    if all(e.status != "estimated" for e in estimates.values()):
        warnings.append("no correction is identifiable from this span: the calibrated file equals the input")
    return Calibration(status="ok", reason="", parameters=estimates, rms_nominal=out.rms_nominal,
                       rms_fitted=out.rms_fitted, judgements=judgements, warnings=warnings,
                       vehicle=calibrated, **base)


def halves(frame, span_s: tuple[float, float] | None = None) -> tuple[tuple[float, float], tuple[float, float]]:
    """(first half, second half) of ``span_s`` (default the frame's time span) [s]: the
    cross-validation split."""
    t = frame.data["t_s"].to_numpy(dtype=float)
    lo, hi = span_s if span_s is not None else (float(t[0]), float(t[-1]))
    mid = 0.5 * (lo + hi)
    return (float(lo), float(mid)), (float(mid), float(hi))


def calibration_header(cal: Calibration, log_path: str) -> list[str]:
    """Comment lines for the calibrated vehicle file: what was fitted, from what, how sure."""
    out = [f"Calibrated by `mares-analyze diagnose --fit-vehicle` from log {log_path}",
           f"(fitted on t = {cal.span_s[0]:.1f} … {cal.span_s[1]:.1f} s, {cal.fitted_s:.0f} s in {cal.n_windows} "
           f"windows; DOFs {', '.join(cal.dofs)})", "Corrections (estimate, 95 % interval):"]
    for e in cal.parameters.values():
        if e.status == "estimated":
            ci = f" ({e.ci95[0]:.4g} … {e.ci95[1]:.4g})" if e.ci95 else ""
            out.append(f"  {e.label}: {e.value:.4g}{ci} {e.unit}".rstrip())
        elif e.status == "bound":
            out.append(f"  {e.label}: {e.value:.4g} {e.unit} (at its bound)")
    kept = [e.name for e in cal.parameters.values() if e.status == "fixed"]
    if kept:
        out.append("Kept at the input file's value (not identifiable from this log): " + ", ".join(kept))
    for j in cal.judgements:
        out.append(f"FDI {j.span_s[0]:.0f}–{j.span_s[1]:.0f} s with the {j.vehicle} vehicle: {j.verdict}, "
                   f"NIS/dof {j.nis_ratio:.2f}")
    return out
