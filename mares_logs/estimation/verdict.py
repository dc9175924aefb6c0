"""The verdict of the fault-detection stage: one typed object, built once (issue 15).

Both FDI stages build it at the end of their run (:func:`~mares_logs.estimation.fdi.run_fdi`
for the paper's stern/bow pair, :func:`~mares_logs.estimation.fdi_n.run_fdi_n` for any thruster
layout) and every output renders it, never re-deriving it: ``fdi`` text (its first line is
:attr:`Verdict.text`), ``fdi --json`` (``status`` = :attr:`Verdict.kind`, ``verdict`` = the text,
``verdict_detail`` = :meth:`Verdict.to_dict`), the HTML report (headline), the fleet index and
the rerun recording (``/fdi/verdict``).

Kinds, in the order they take precedence:

* ``model_mismatch``: the vehicle model does not describe the log (reasons in ``reasons``);
  the detector's events are kept as ``untrusted_events``, never as faults;
* ``fault``: at least one event (``events``);
* ``undecidable``: less than ``[detector] min_decidable_fraction`` of the log could be judged
  (nothing at all, or too little to claim "no fault"); ``reasons`` says why;
* ``no_fault``: δ stayed below its threshold where the log could be judged;
* ``not_analysed``: the stage could not run (missing channels, failed analysis); built by the
  pipeline with :func:`not_analysed`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

KINDS = ("fault", "model_mismatch", "no_fault", "undecidable", "not_analysed")


def _num(x: float) -> float | None:
    return float(x) if x is not None and math.isfinite(x) else None


@dataclass(frozen=True)
class VerdictEvent:
    """One fault event as every output shows it (stage-independent)."""

    thruster: str  # the identified thruster (vehicle-file name: stern, bow, m1, ...)
    candidates: tuple[str, ...]  # thrusters the data cannot tell apart (the identified one first)
    onset_s: float
    detected_s: float
    identified_s: float  # time of the estimate the thruster and its γ were read from
    peak_s: float
    end_s: float
    peak_delta: float
    gamma: float  # γ of the identified thruster at identified_s
    gamma_ci95: tuple[float, float]
    gamma_others: dict[str, float] = field(default_factory=dict)  # other thrusters' γ there (where known)
    confidence: float = float("nan")  # paper stage: Φ(|γ_s − γ_b| / σ_Δγ); NaN where the stage has none
    note: str = ""  # where it was identified from, ambiguity

    @property
    def ambiguous(self) -> bool:
        return len(self.candidates) > 1

    def to_dict(self) -> dict:
        return {"thruster": self.thruster, "candidates": list(self.candidates), "onset_s": self.onset_s,
                "detected_s": self.detected_s, "identified_s": self.identified_s, "peak_s": self.peak_s,
                "end_s": _num(self.end_s), "peak_delta": self.peak_delta, "gamma": self.gamma,
                "gamma_ci95": list(self.gamma_ci95), "gamma_others": dict(self.gamma_others),
                "confidence": _num(self.confidence), "note": self.note}


@dataclass(frozen=True)
class Stretch:
    """A stretch of the log where no decision was allowed, and why."""

    start_s: float
    end_s: float
    reason: str

    def to_dict(self) -> dict:
        return {"start_s": self.start_s, "end_s": self.end_s, "reason": self.reason}


@dataclass(frozen=True)
class ModelFit:
    """Does the vehicle model fit this log at all (mean NIS/dof against its bounds and limit)."""

    nis_ratio: float  # mean NIS/dof over ``scope`` (1 for a consistent filter)
    lower: float  # bounds of that ratio for a consistent filter, autocorrelation included
    upper: float
    probability: float  # of the bounds
    limit: float  # [detector] max_nis_ratio: above it, model mismatch
    scope: str  # "before the first event", "over the log", "over the decidable log"
    updates: int
    autocorrelation_time: float  # τ of the NIS series (1 = independent innovations)
    mismatch: bool  # the verdict is model_mismatch

    @property
    def consistent(self) -> bool:
        return bool(self.lower <= self.nis_ratio <= self.upper)

    def to_dict(self) -> dict:
        return {"ratio": _num(self.nis_ratio), "lower": _num(self.lower), "upper": _num(self.upper),
                "probability": self.probability, "limit": self.limit, "scope": self.scope,
                "updates": self.updates, "autocorrelation_time": _num(self.autocorrelation_time),
                "consistent": self.consistent, "mismatch": self.mismatch}


NO_FIT = ModelFit(float("nan"), float("nan"), float("nan"), float("nan"), float("nan"), "not analysed", 0,
                  float("nan"), False)


@dataclass(frozen=True)
class Verdict:
    kind: str  # one of KINDS
    text: str  # the one verdict line every output shows
    stage: str  # "pair" (paper stern/bow stage), "any_layout" (one γ per thruster), "" (not analysed)
    events: tuple[VerdictEvent, ...] = ()
    untrusted_events: tuple[VerdictEvent, ...] = ()  # the detector's events under a model mismatch
    undecidable: tuple[Stretch, ...] = ()
    decidable_fraction: float = float("nan")
    min_decidable_fraction: float = float("nan")
    model_fit: ModelFit = NO_FIT
    reasons: tuple[str, ...] = ()  # why a mismatch / why undecidable / why not analysed
    delta_threshold: float = float("nan")
    peak_delta: float = float("nan")  # over the decidable part
    peak_delta_t_s: float = float("nan")
    thrusters: tuple[str, ...] = ()  # monitored thrusters
    vehicle: str = ""
    gamma_median: dict[str, float] = field(default_factory=dict)  # γ per thruster, median over the decidable time

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"verdict kind must be one of {list(KINDS)}, is {self.kind!r}")

    @property
    def model_mismatch(self) -> bool:
        return self.kind == "model_mismatch"

    @property
    def faulty_thrusters(self) -> list[str]:
        return sorted({e.thruster for e in self.events})

    def to_dict(self) -> dict:
        return {"kind": self.kind, "text": self.text, "stage": self.stage,
                "events": [e.to_dict() for e in self.events],
                "untrusted_events": [e.to_dict() for e in self.untrusted_events],
                "undecidable": [u.to_dict() for u in self.undecidable],
                "decidable_fraction": _num(self.decidable_fraction),
                "min_decidable_fraction": _num(self.min_decidable_fraction),
                "model_fit": self.model_fit.to_dict(), "reasons": list(self.reasons),
                "delta_threshold": _num(self.delta_threshold), "peak_delta": _num(self.peak_delta),
                "peak_delta_t_s": _num(self.peak_delta_t_s), "faulty_thrusters": self.faulty_thrusters,
                "thrusters": list(self.thrusters), "vehicle": self.vehicle,
                "gamma_median": {k: _num(v) for k, v in self.gamma_median.items()}}


def not_analysed(reason: str) -> Verdict:
    """The verdict when the stage could not run (the pipeline builds it)."""
    return Verdict("not_analysed", f"Fault analysis not run: {reason}", "", reasons=(reason,))


def peak_decidable(t: np.ndarray, delta: np.ndarray, decidable: np.ndarray) -> tuple[float, float]:
    """(peak δ, its time) over the decidable steps (all finite steps when none is decidable)."""
    ok = np.isfinite(delta)
    if decidable.shape == ok.shape and (ok & decidable).any():
        ok &= decidable
    if not ok.any():
        return float("nan"), float("nan")
    i = int(np.argmax(np.where(ok, delta, -np.inf)))
    return float(delta[i]), float(t[i])


def gamma_medians(names, gamma: np.ndarray, decidable: np.ndarray) -> dict[str, float]:
    """Median γ per thruster over the decidable steps (all steps when none is decidable)."""
    g = gamma[decidable] if decidable.any() else gamma
    if g.shape[0] == 0:
        return {}
    return {n: float(v) for n, v in zip(names, np.median(g, axis=0))}


def mask_stretches(t: np.ndarray, undecidable: np.ndarray, reason: str) -> tuple[Stretch, ...]:
    """Contiguous runs of ``undecidable`` steps as stretches with one reason."""
    bad = np.asarray(undecidable, bool)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], bad.astype(int), [0]])))
    return tuple(Stretch(float(t[a]), float(t[min(b, t.size - 1)]), reason) for a, b in zip(edges[::2], edges[1::2]))


def no_fault_text(decidable_fraction: float, min_fraction: float, reasons: str, has_undecidable: bool) -> tuple[
        str, str]:
    """(kind, text) of a log with no event and no mismatch: no fault, or undecidable when too
    little of it could be judged (the same rule for both stages)."""
    frac = decidable_fraction
    if frac <= 1e-3:
        return "undecidable", f"UNDECIDABLE: no stretch of the log could be judged ({reasons})"
    if frac < min_fraction:
        return "undecidable", (f"UNDECIDABLE: only {100 * frac:.0f}% of the log could be judged, less than the "
                               f"{100 * min_fraction:.0f}% needed to claim no fault ({reasons}); δ stayed below "
                               "its threshold there")
    if has_undecidable:
        return "no_fault", (f"no fault detected where decidable ({100 * frac:.0f}% of the log; "
                            "see undecidable stretches)")
    return "no_fault", "no fault detected"
