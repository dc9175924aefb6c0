"""The one place that knows the field names of the earlier stages' results.

The report draws from small, plain views (:class:`GammaView`, :class:`DetectionView`, ...)
so the renderer does not depend on how each stage lays out its arrays. This module only
*reads* the typed results: it selects columns, takes square roots of variances for display
bands, and never runs or re-runs analysis. The verdict is not here: it is the estimation
stage's :class:`~mares_logs.estimation.verdict.Verdict`, rendered as it is.

Read: the paper stage's :class:`~mares_logs.estimation.trace.Trace` (``t``, ``state_names``/``x``
with ``gamma_stern``/``gamma_bow``, ``p_gamma`` (N, 2, 2), ``meas_names``/``innovation``/
``innovation_var``, ``nis``/``nis_dof``) and
:class:`~mares_logs.estimation.detector.DetectionResult` (``t``, ``delta``, ``statistic``/
``decision_threshold``, ``events``, ``undecidable``, ``decidable``, ``config``); the N-thruster
stage's :class:`~mares_logs.estimation.ekf_n.TraceN` (``gamma`` (N, M), ``p_gamma``, ``thrusters``)
and :class:`~mares_logs.estimation.detector_n.DetectionN`; the replay stage's
:class:`~mares_logs.analysis.replay.ReplayResult`; the diagnosis stage's
:class:`~mares_logs.analysis.diagnose.Diagnosis`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from ..analysis.diagnose import Diagnosis
    from ..analysis.replay import ReplayResult, ReplayRun
    from ..estimation.detector import DetectionResult
    from ..estimation.ekf_n import TraceN
    from ..estimation.fdi_n import FdiResultN
    from ..estimation.trace import Trace
    from ..frame import Frame

Z95 = 1.959963984540054  # two-sided 95 % normal quantile, for display bands


@dataclass
class GammaView:
    t: np.ndarray
    gamma: dict[str, np.ndarray]  # thruster -> γ series
    sd: dict[str, np.ndarray]  # thruster -> posterior standard deviation of γ


@dataclass
class InnovationView:
    t: np.ndarray
    normalized: dict[str, np.ndarray]  # measurement -> ν / √S (dimensionless), NaN where absent
    nis: np.ndarray
    nis_dof: np.ndarray


@dataclass
class DetectionView:
    t: np.ndarray
    delta: np.ndarray
    threshold: float
    detections: list[tuple[float, str]] = field(default_factory=list)  # (detected_s, thruster) of the events
    undecidable: list[tuple[float, float, str]] = field(default_factory=list)  # (t0, t1, why), merged
    integral: np.ndarray | None = None  # integrated-mode statistic, when the detector has one
    integral_threshold: float | None = None
    mode: str = ""
    undecidable_fraction: float = float("nan")  # share of the log's time with no decision allowed
    decidable: np.ndarray | None = None  # bool per step: the detector was allowed to decide


THRUSTERS = ("stern", "bow")


def merge_stretches(stretches: list[tuple[float, float, str]]) -> list[tuple[float, float, str]]:
    """Overlapping or touching stretches as one (their reasons joined), so shaded bands do not
    stack into darker grey where two rules overlap."""
    out: list[tuple[float, float, list[str]]] = []
    for a, b, why in sorted(stretches):
        if out and a <= out[-1][1]:
            lo, hi, whys = out[-1]
            if why not in whys:
                whys.append(why)
            out[-1] = (lo, max(hi, b), whys)
        else:
            out.append((a, b, [why]))
    return [(a, b, "; ".join(w)) for a, b, w in out]


def gamma_view(trace: Trace) -> GammaView:
    t = np.asarray(trace.t, dtype=float)
    names = list(trace.state_names)
    x = np.asarray(trace.x, dtype=float)
    pg = np.asarray(trace.p_gamma, dtype=float)
    gamma, sd = {}, {}
    for j, th in enumerate(THRUSTERS):
        gamma[th] = x[:, names.index(f"gamma_{th}")]
        sd[th] = np.sqrt(np.clip(pg[:, j, j], 0.0, None))
    return GammaView(t=t, gamma=gamma, sd=sd)


def gamma_view_n(trace: TraceN) -> GammaView:
    """γ per monitored thruster of the N-thruster stage, with its posterior σ."""
    t = np.asarray(trace.t, dtype=float)
    pg = np.asarray(trace.p_gamma, dtype=float)
    gamma = {n: np.asarray(trace.gamma[:, j], dtype=float) for j, n in enumerate(trace.thrusters)}
    sd = {n: np.sqrt(np.clip(pg[:, j, j], 0.0, None)) for j, n in enumerate(trace.thrusters)}
    return GammaView(t=t, gamma=gamma, sd=sd)


def innovation_view(trace: Trace | TraceN) -> InnovationView:
    t = np.asarray(trace.t, dtype=float)
    inn = np.asarray(trace.innovation, dtype=float)
    var = np.asarray(trace.innovation_var, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        norm = inn / np.sqrt(var)
    normalized = {}
    for i, name in enumerate(trace.meas_names):
        if np.isfinite(norm[:, i]).any():
            normalized[name] = norm[:, i]
    return InnovationView(t=t, normalized=normalized, nis=np.asarray(trace.nis, dtype=float),
                          nis_dof=np.asarray(trace.nis_dof, dtype=float))


def detection_view(det: DetectionResult) -> DetectionView:
    """From the paper stage's ``DetectionResult``."""
    cfg = det.config
    integrated = cfg.mode == "integrated"
    return DetectionView(
        t=np.asarray(det.t, dtype=float),
        delta=np.asarray(det.delta, dtype=float),
        threshold=float(cfg.delta_threshold),
        detections=[(float(e.detected_s), e.thruster) for e in det.events],
        undecidable=merge_stretches([(float(u.start_s), float(u.end_s), u.reason) for u in det.undecidable]),
        integral=np.asarray(det.statistic, dtype=float) if integrated else None,
        integral_threshold=float(det.decision_threshold) if integrated else None,
        mode=cfg.mode,
        undecidable_fraction=float(det.undecidable_fraction()),
        decidable=np.asarray(det.decidable, dtype=bool),
    )


def detection_view_n(res: FdiResultN) -> DetectionView:
    """From the N-thruster stage's result: δ = max_i δ_i, its decision statistic, the verdict's stretches."""
    det, cfg = res.detection, res.config.detector
    integrated = cfg.mode == "integrated"
    return DetectionView(
        t=np.asarray(res.trace.t, dtype=float), delta=np.asarray(det.delta, dtype=float),
        threshold=float(cfg.delta_threshold),
        detections=[(float(e.detected_s), e.thruster) for e in det.events],
        undecidable=merge_stretches([(u.start_s, u.end_s, u.reason) for u in res.verdict.undecidable]),
        integral=np.asarray(det.statistic, dtype=float) if integrated else None,
        integral_threshold=float(cfg.integral_threshold_s) if integrated else None,
        mode=cfg.mode, undecidable_fraction=float(det.undecidable_fraction()),
        decidable=np.asarray(det.decidable, dtype=bool))


# -- later stages: simulated vs recorded (issue 6), model-error diagnosis (issue 8) --------

@dataclass
class RunView:
    label: str
    simulated: Frame  # on the recorded time axis
    metrics: list[dict[str, object]]  # one row per signal, whole log
    schedule: list[tuple[float, str]] = field(default_factory=list)


@dataclass
class ComparisonView:
    runs: list[RunView]
    notes: list[str] = field(default_factory=list)
    text: str = ""  # the stage's own plain-text summary
    fit: list[str] = field(default_factory=list)  # the replay's model-fit lines (thrust residuals)


def _run_view(run: ReplayRun) -> RunView:
    return RunView(label=run.label, simulated=run.simulated,
                   metrics=[m.to_dict() for m in run.comparison.whole.values()],
                   schedule=[(float(t), str(m)) for t, m in run.schedule])


def comparison_view(comp: ReplayResult) -> ComparisonView:
    """From the replay stage's ``ReplayResult`` (``run`` and optional ``what_if``)."""
    runs = [_run_view(r) for r in (comp.run, comp.what_if) if r is not None]
    return ComparisonView(runs=runs, notes=list(comp.inputs.notes), text=comp.summary(),
                          fit=comp.fit_lines())


@dataclass
class DiagnosisView:
    status: str
    findings: list[str]
    parameters: list[dict[str, object]]  # label, value, ci95, nominal, unit, significant, status
    lines: list[str]  # the stage's own summary lines
    warnings: list[str]


def diagnosis_view(diag: Diagnosis) -> DiagnosisView:
    """From the diagnosis stage's ``Diagnosis``."""
    return DiagnosisView(status=diag.status, findings=list(diag.findings),
                         parameters=[p.to_dict() for p in diag.parameters.values()],
                         lines=list(diag.summary_lines()), warnings=list(diag.warnings))
