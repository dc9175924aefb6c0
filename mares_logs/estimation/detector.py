"""Fault decision and identification from an EKF :class:`~mares_logs.estimation.trace.Trace`.

Decision (docs/method.md, paper section III and V.A), on a fault measure δ compared with δ_thr:
by default δ_H, the single-fault likelihood ratio of :mod:`.glr` (``measure = "single_fault"``,
issue 14), or the paper's δ of eq. 12 (:mod:`.measures`, ``measure = "paper"``), which is
always computed beside it (:attr:`DetectionResult.paper_delta`):

* ``threshold`` mode: a fault is declared when δ > δ_thr;
* ``integrated`` mode (the paper's suggestion): I(t_k) = e^{−Δt/τ_f} I(t_{k−1}) +
  max(δ_k − δ_thr, 0) Δt, the integral of δ − δ_thr while positive with a forgetting
  factor e^{−Δt/τ_f} (τ_f = ``forgetting_time_s``); a fault is declared when I > I_thr
  (``integral_threshold_s``, in seconds·δ). A short δ spike above δ_thr no longer triggers.

No decision is taken before ``warmup_s`` or inside an undecidable stretch: a thruster idle
(|f_cmd| < ``idle_force_n``: its γ is unobservable, docs/method.md), measurements missing for
more than ``gap_s``, or the vehicle outside the model's validity: both thrusters
commanded at their force limit (``saturation = "both"``: the loop has no pitch authority
left; ``"any"`` or ``"off"`` selectable),
|θ| > ``max_pitch_rad``, or the estimated depth above
``surface_depth_m`` (hull partly out of the water, thrusters ventilating) and for
``surface_settle_s`` after it (the γ absorbed the surface's unmodelled loads), or
wave-affected (:func:`wave_affected_mask`: estimated depth above ``wave_depth_m`` and
wave-band energy in the depth innovation; the model has no wave loads). Measured on the
benchmark: the healthy simulated dives whose controller lost control at speed (pitching
past 1 rad with both thrusters saturated) were the remaining false alarms. Such stretches
are reported, not called healthy.

Identification (``identification``):

* ``hypothesis`` (default): for each thruster i the single-fault hypothesis γ = g·e_i with
  g ≥ 0 (a loss, 0 < g ≤ 1, or a reversal, g > 1), fitted to the estimate in the metric of
  P_γ: d_i² = min_{g≥0} (γ̂ − g e_i)ᵀ P_γ⁻¹ (γ̂ − g e_i). The smaller d_i wins. Why: right
  after a fault the pitch channel (50 Hz AHRS) is far more informative than heave (10 Hz
  depth), and in pitch "bow weaker" looks like "stern stronger" (γ_s < 0); the paper's
  larger-|γ| rule then picks the wrong thruster during the first second or so.
* ``abs``: the paper's rule, the larger |γ_i|.

Which estimate the rule reads (``identify_at``; this is an offline tool, the whole event is
available):

* ``last`` (default): the event's last decidable estimate with δ > δ_thr. The filter's
  estimate already accumulates all the evidence before it, so this is the posterior after the
  whole event; reading earlier estimates lets transients decide. Why: a thruster stuck while
  commanded ≈ 0 at the onset cannot be written as (1 − γ)·f_cmd, so for the first seconds the
  *other* thruster's γ absorbs it (built-in mission ``stern_stuck_dive``: a reversed bow for
  1 s, then clearly the stern for 68 s; the 2-s window said "bow"). Measured with
  ``benchmarks/fdi_accuracy.py --kind stuck --n 200 --seed0 2000`` (identified / detected):
  ``last`` 199/199, ``window`` 183/199, ``peak`` 197/199 (the largest δ can be that early
  transient); ``--kind reversed --n 100 --seed0 4000``: 99/99 for both ``last`` and
  ``window``; the standard held-out and tuning sets: no change (all identified). An
  exploration that summed the two hypotheses' log-likelihood ratio over the event's steps
  did as well on stuck faults but double-counts correlated estimates, and lost a reversed
  fault when restricted to the decidable steps; ``last`` also gives a dead thruster's γ
  closer to 1 than the estimate at the peak of δ does.
* ``peak``: the estimate at the largest δ of the event.
* ``window``: the largest δ within ``identify_window_s`` after the detection (what the
  closed-loop supervisor, :mod:`mares_logs.control.reconfigure`, must do: it cannot wait for
  the end of the event; 0 = at the detection itself). Measured: right at the detection a
  reversed bow commanded ~1 N looked like the stern for 0.3 s (benchmark seed 1045), hence
  2 s; a stuck thruster can mislead for longer.

The event also says how much of its evidence agrees: ``evidence_s`` (decidable seconds with
δ > δ_thr) and ``agreement`` (the share of that time whose estimate, read on its own, points to
the identified thruster), so a transient that pointed elsewhere is reported, not hidden.

An event: onset (backtracked to the last time before detection where δ was below
``onset_fraction``·δ_thr), detection time, thruster, peak δ and its time, the identification
time ``identified_s`` with γ_s and γ_b and their 95 % intervals (γ ± 1.96σ) *there* (so the
reported γ are those the thruster was identified from), a confidence
Φ(|γ_s − γ_b| / σ(γ_s − γ_b)) there, ``evidence_s`` and ``agreement``. The event ends when
the decision statistic stays below its threshold for ``rearm_s``;
only then can a new event start.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from .config import DetectorConfig
from .measures import difference_sigma, fault_measure
from .trace import Trace

THRUSTERS = ("stern", "bow")
Z95 = 1.959963984540054


@dataclass(frozen=True)
class FaultEvent:
    thruster: str  # "stern" or "bow"
    onset_s: float  # estimated onset (backtracked)
    detected_s: float  # time of the decision
    identified_s: float  # time of the estimate the thruster was identified from
    peak_delta: float
    peak_s: float
    end_s: float  # last time the decision statistic was above threshold (or end of log)
    gamma_stern: float  # at identified_s (the estimate the thruster was identified from)
    gamma_stern_ci95: tuple[float, float]
    gamma_bow: float
    gamma_bow_ci95: tuple[float, float]
    confidence: float  # Φ(|γ_s − γ_b| / σ_Δγ) at identified_s
    mode: str  # decision mode used
    identify_at: str = "last"  # which estimate identified_s is ("last", "peak", "window")
    evidence_s: float = float("nan")  # decidable time of the event with δ > δ_thr [s]
    agreement: float = float("nan")  # share of evidence_s whose estimate points to the same thruster
    peak_paper_delta: float = float("nan")  # the paper's δ (eq. 12) at its largest over the event

    @property
    def gamma(self) -> float:
        """γ of the identified thruster."""
        return self.gamma_stern if self.thruster == "stern" else self.gamma_bow

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class Undecidable:
    start_s: float
    end_s: float
    reason: str  # "stern idle", "bow idle", "no depth_m samples", ...

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass
class DetectionResult:
    events: list[FaultEvent]
    undecidable: list[Undecidable]
    t: np.ndarray
    delta: np.ndarray  # the measure the decision reads (δ_H by default, eq. 12 with measure = "paper")
    statistic: np.ndarray  # δ (threshold mode) or the integral I (integrated mode)
    decision_threshold: float  # δ_thr or I_thr
    decidable: np.ndarray  # bool mask: decisions allowed at that step (after warm-up, not undecidable)
    undecidable_mask: np.ndarray  # bool mask: inside an undecidable stretch
    config: DetectorConfig = field(default_factory=DetectorConfig)
    paper_delta: np.ndarray | None = None  # the paper's δ (eq. 12), shown beside the deciding measure

    @property
    def faulty(self) -> bool:
        return bool(self.events)

    def undecidable_fraction(self) -> float:
        if self.t.size < 2:
            return 0.0
        dt = np.diff(self.t)
        return float(np.sum(dt[self.undecidable_mask[1:]]) / max(self.t[-1] - self.t[0], 1e-12))

    def to_dict(self) -> dict:
        return {"events": [e.to_dict() for e in self.events],
                "undecidable": [u.to_dict() for u in self.undecidable],
                "undecidable_fraction": self.undecidable_fraction(),
                "delta_max": float(np.nanmax(self.delta)) if self.delta.size else None,
                "paper_delta_max": (float(np.nanmax(self.paper_delta)) if self.paper_delta is not None
                                    and self.paper_delta.size else None),
                "measure": self.config.measure,
                "mode": self.config.mode, "delta_threshold": self.config.delta_threshold,
                "decision_threshold": self.decision_threshold}


def integrate_excess(t, delta, delta_thr: float, forgetting_time_s: float) -> np.ndarray:
    """I_k = e^{−Δt/τ} I_{k−1} + max(δ_k − δ_thr, 0) Δt (I_0 = 0): the paper's integrated
    variant with a forgetting factor."""
    t = np.asarray(t, float)
    out = np.zeros(t.size)
    acc = 0.0
    for k in range(1, t.size):
        dt = t[k] - t[k - 1]
        acc = acc * math.exp(-dt / forgetting_time_s) + max(delta[k] - delta_thr, 0.0) * dt
        out[k] = acc
    return out


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """[start, end) index runs where mask is True."""
    if not mask.any():
        return []
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1)))


def _vertical_limit_n(vehicle: dict) -> float:
    """Smallest force limit [N] of the stern and bow thrusters in a recorded vehicle configuration."""
    lims = [min(t["max_forward_n"], t["max_reverse_n"]) for t in vehicle.get("thrusters", ())
            if isinstance(t, dict) and t.get("name") in ("stern", "bow")]
    return float(min(lims)) if lims else float("inf")


def _stretches(t: np.ndarray, mask: np.ndarray, min_s: float) -> list[tuple[int, int]]:
    out = []
    for a, b in _runs(mask):
        end = t[b] if b < t.size else t[-1]
        if end - t[a] >= min_s:
            out.append((a, b))
    return out


def wave_band_rms(trace: Trace, cfg: DetectorConfig) -> np.ndarray:
    """Wave-band RMS of the normalised depth innovation ν_z/√S_z at each trace step.

    ν_z/√S_z of a consistent filter is white with unit variance, so its share in the band
    [``wave_band_low_hz``, ``wave_band_high_hz``] has RMS √(bandwidth / (f_s/2)) (≈ 0.2 for a
    10 Hz depth sensor and the default 3–12 s band). Band-pass: 2nd-order Butterworth, causal,
    then a trailing moving RMS over the ``wave_window_s`` before each sample, mapped onto the
    trace steps by linear interpolation. Causal on purpose: waves are there before and after any
    instant, a fault's transient only after its onset, so a trailing window still sees a clean
    record when a fault starts (a zero-phase filter with a centred window hid 8 of 100 dead or
    reversed faults on the benchmark by smearing their transient back over the onset). NaN where
    there are too few depth samples."""
    from .bandpass import butter2_bandpass_sos, sosfilt  # scipy.signal's formulas, without its import

    out = np.full(trace.t.size, np.nan)
    i = trace.meas_names.index("depth_m")
    have = ~np.isnan(trace.innovation[:, i]) & (trace.innovation_var[:, i] > 0)
    if have.sum() < 32:
        return out
    t = trace.t[have]
    v = trace.innovation[have, i] / np.sqrt(trace.innovation_var[have, i])
    fs = 1.0 / float(np.median(np.diff(t)))
    hi = min(cfg.wave_band_high_hz, 0.45 * fs)
    if not hi > cfg.wave_band_low_hz:
        return out
    sos = butter2_bandpass_sos(cfg.wave_band_low_hz, hi, fs)
    b = sosfilt(sos, v)
    n = max(int(round(cfg.wave_window_s * fs)), 1)
    c = np.concatenate([[0.0], np.cumsum(b * b)])
    k = np.arange(1, b.size + 1)
    rms = np.sqrt((c[k] - c[np.maximum(k - n, 0)]) / np.minimum(k, n))  # samples (k-n, k]
    rms[: max(n // 4, 1)] = np.nan  # fewer than a quarter window of samples says nothing yet
    return np.interp(trace.t, t, rms, left=np.nan)


def wave_affected_mask(trace: Trace, cfg: DetectorConfig) -> np.ndarray:
    """Steps where surface waves, not the thrusters, explain the residuals: estimated depth
    above ``wave_depth_m`` and the depth innovation's wave-band RMS (:func:`wave_band_rms`)
    above ``wave_innovation_rms``.

    Why: the model has no wave loads. Near the surface they are several newtons at 4–8 s
    periods, far faster than the bias states' random walk (q_bias) can follow, and the depth
    controller answers them, so its commands correlate with the unmodelled force and the EKF
    writes part of it into γ in proportion to each command (measured on
    ``healthy_waves_shallow``: γ_b ≈ 0.4–0.5, γ_s ≈ 0.1–0.2, δ peaks 4–5 every wave-group
    beat). Raising q_bias enough to follow the waves everywhere would make losses
    undetectable (benchmark: q_bias ×20 found 3/13 losses instead of 12/13)."""
    if cfg.wave_depth_m <= 0:
        return np.zeros(trace.t.size, bool)
    rms = wave_band_rms(trace, cfg)
    t = trace.t
    mask = (trace.col("z_m") < cfg.wave_depth_m) & (np.nan_to_num(rms) > cfg.wave_innovation_rms)
    # held for wave_hold_s after the indicator drops: at a wave group's quiet beat the γ still
    # carry what the previous group wrote into them
    for _a, b in _runs(mask.copy()):
        if b < t.size:
            mask[b:] |= t[b:] < t[b] + cfg.wave_hold_s
    return mask


def undecidable_stretches(trace: Trace, cfg: DetectorConfig) -> tuple[list[Undecidable], np.ndarray]:
    """Idle-thruster and missing-signal stretches, and the mask of steps inside them."""
    t = trace.t
    bad = np.zeros(t.size, bool)
    found: list[Undecidable] = []
    for name, f in (("stern", trace.f_stern_cmd_n), ("bow", trace.f_bow_cmd_n)):
        for a, b in _stretches(t, np.abs(f) < cfg.idle_force_n, cfg.idle_min_s):
            bad[a:b] = True
            found.append(Undecidable(float(t[a]), float(t[min(b, t.size - 1)]),
                                     f"{name} thruster idle (|f_cmd| < {cfg.idle_force_n:g} N): "
                                     f"γ_{name[0]} unobservable"))
    # outside the model's validity
    lim = _vertical_limit_n(trace.config.get("vehicle", {}))
    at_lim = [np.abs(f) >= cfg.saturation_fraction * lim for f in (trace.f_stern_cmd_n, trace.f_bow_cmd_n)]
    sat = {"both": at_lim[0] & at_lim[1], "any": at_lim[0] | at_lim[1],
           "off": np.zeros(t.size, bool)}[cfg.saturation]
    who = "both thrusters" if cfg.saturation == "both" else "a thruster"
    at_surface = trace.col("z_m") < cfg.surface_depth_m
    for _a, b in _runs(at_surface.copy()):  # the filter re-settles after the surface (see surface_settle_s)
        if b < t.size:
            at_surface[b:] |= t[b:] < t[b] + cfg.surface_settle_s
    for mask, reason in ((sat, f"{who} saturated (|f_cmd| ≥ {cfg.saturation_fraction:g} × {lim:g} N)"),
                         (np.abs(trace.col("theta_rad")) > cfg.max_pitch_rad,
                          f"|θ| > {cfg.max_pitch_rad:g} rad (beyond the model's validity)"),
                         (at_surface, f"at the surface (z < {cfg.surface_depth_m:g} m, "
                                      f"and {cfg.surface_settle_s:g} s after it)"),
                         (wave_affected_mask(trace, cfg),
                          f"wave-affected (z < {cfg.wave_depth_m:g} m, depth-innovation wave-band RMS "
                          f"> {cfg.wave_innovation_rms:g})")):
        for a, b in _runs(mask):
            bad[a:b] = True
            found.append(Undecidable(float(t[a]), float(t[min(b, t.size - 1)]), reason))
    # missing signals: time since the last sample of each required measurement > gap_s
    for i, name in enumerate(trace.meas_names[:3]):
        have = ~np.isnan(trace.innovation[:, i])
        have[0] = True  # the initial condition used this measurement
        idx = np.flatnonzero(have)
        last = idx[np.maximum(np.searchsorted(idx, np.arange(t.size), side="right") - 1, 0)]
        since = t - t[last]
        miss = since > cfg.gap_s
        for a, b in _runs(miss):
            a0 = last[a]  # the stretch starts at the last sample before the gap
            bad[a0:b] = True
            found.append(Undecidable(float(t[a0]), float(t[min(b, t.size - 1)]), f"no {name} samples"))
    found.sort(key=lambda u: u.start_s)
    return found, bad


def hypothesis_distances(gamma: np.ndarray, p_gamma: np.ndarray) -> np.ndarray:
    """d_i² = min_{g≥0} (γ̂ − g e_i)ᵀ P_γ⁻¹ (γ̂ − g e_i) for i = stern, bow (single-fault hypotheses).

    ``gamma`` [..., 2], ``p_gamma`` [..., 2, 2] -> [..., 2]. The minimiser is
    g* = max(e_iᵀ P_γ⁻¹ γ̂ / (P_γ⁻¹)_ii, 0)."""
    gamma = np.asarray(gamma, float)
    Pi = np.linalg.inv(np.asarray(p_gamma, float))
    out = np.empty(gamma.shape)
    for i in range(2):
        e = np.zeros(2)
        e[i] = 1.0
        g = np.maximum(np.einsum("...j,...j->...", Pi[..., i, :], gamma) / Pi[..., i, i], 0.0)
        r = gamma - g[..., None] * e
        out[..., i] = np.einsum("...i,...ij,...j->...", r, Pi, r)
    return out


def _choices(gamma: np.ndarray, p_gamma: np.ndarray, method: str) -> np.ndarray:
    """Index into THRUSTERS of the faulty thruster for each estimate ([..., 2], [..., 2, 2])."""
    gamma = np.asarray(gamma, float)
    if method == "abs":
        return (np.abs(gamma[..., 1]) > np.abs(gamma[..., 0])).astype(int)
    d2 = hypothesis_distances(gamma, p_gamma)
    return (d2[..., 1] < d2[..., 0]).astype(int)


def identify(gamma: np.ndarray, p_gamma: np.ndarray, method: str = "hypothesis") -> str:
    """Faulty thruster from one γ estimate [γ_s, γ_b] and its 2×2 covariance."""
    return THRUSTERS[int(_choices(gamma, p_gamma, method))]


def decision_measure(trace: Trace, cfg: DetectorConfig) -> tuple[np.ndarray, np.ndarray]:
    """(the measure the decision reads, the paper's δ of eq. 12) at every step.

    The hook of :mod:`.glr` (issue 14): ``measure = "single_fault"`` decides on δ_H, the
    single-fault likelihood ratio with a common-mode prior; ``"paper"`` on eq. 12 itself."""
    paper = fault_measure(trace.gamma[:, 0], trace.gamma[:, 1], trace.p_gamma)
    if cfg.measure == "paper":
        return paper, paper
    from .glr import single_fault_measure

    return single_fault_measure(trace.gamma, trace.p_gamma, cfg.common_mode_sigma), paper


def detect(trace: Trace, cfg: DetectorConfig | None = None, *, mode: str | None = None) -> DetectionResult:
    """Decide, identify and time faults over a whole trace (see the module docstring)."""
    cfg = cfg or DetectorConfig()
    mode = mode or cfg.mode
    t = trace.t
    delta, paper_delta = decision_measure(trace, cfg)
    undecidable, bad = undecidable_stretches(trace, cfg)
    decidable = ~bad & (t >= t[0] + cfg.warmup_s)
    if mode == "threshold":
        stat, thr = delta, cfg.delta_threshold
    else:
        stat = integrate_excess(t, np.where(decidable, delta, 0.0), cfg.delta_threshold,
                                cfg.forgetting_time_s)
        thr = cfg.integral_threshold_s
    above = (stat > thr) & decidable
    events: list[FaultEvent] = []
    k, N = 0, t.size
    earliest = 0
    while k < N:
        if not above[k]:
            k += 1
            continue
        det = k
        # the event lasts until the statistic stays below threshold for rearm_s
        end = det
        j = det
        while j < N:
            if stat[j] > thr:
                end = j
            elif t[j] - t[end] >= cfg.rearm_s:
                break
            j += 1
        seg = slice(det, end + 1)
        pk = det + int(np.nanargmax(delta[seg]))
        # onset: last time before detection with δ below onset_fraction·δ_thr
        lo = np.flatnonzero(delta[earliest:det + 1] <= cfg.onset_fraction * cfg.delta_threshold)
        onset = t[earliest + lo[-1]] if lo.size else t[earliest]
        # the estimates that carry the event's evidence: decidable, δ above δ_thr (never empty:
        # the detection step is one of them)
        evid = det + np.flatnonzero(decidable[seg] & (delta[seg] > cfg.delta_threshold))
        if evid.size == 0:
            evid = np.array([det])
        if cfg.identify_at == "last":  # the filter's estimate after all of the event's evidence
            k_id = int(evid[-1])
        elif cfg.identify_at == "peak":
            k_id = pk
        else:  # "window": the largest δ within identify_window_s after the decision
            win = np.flatnonzero((t >= t[det]) & (t <= t[det] + cfg.identify_window_s))  # contains det
            k_id = int(win[np.nanargmax(delta[win])])
        thruster = identify(trace.gamma[k_id], trace.p_gamma[k_id], cfg.identification)
        # how much of that evidence points the same way (each estimate read on its own)
        dt_ev = np.diff(t, prepend=t[0])[evid]
        same = (_choices(trace.gamma[evid], trace.p_gamma[evid], cfg.identification)
                == THRUSTERS.index(thruster))
        evidence_s = float(np.sum(dt_ev))
        agreement = float(np.sum(dt_ev[same]) / evidence_s) if evidence_s > 0 else float(same[0])
        g, pg = trace.gamma[k_id], trace.p_gamma[k_id]
        sd = np.sqrt(np.diag(pg))
        conf = 0.5 * (1 + math.erf(abs(g[0] - g[1]) / max(float(difference_sigma(pg)), 1e-12) / math.sqrt(2)))
        events.append(FaultEvent(
            thruster=thruster,
            onset_s=float(onset), detected_s=float(t[det]), identified_s=float(t[k_id]),
            peak_delta=float(delta[pk]), peak_s=float(t[pk]),
            end_s=float(t[end]), gamma_stern=float(g[0]),
            gamma_stern_ci95=(float(g[0] - Z95 * sd[0]), float(g[0] + Z95 * sd[0])),
            gamma_bow=float(g[1]), gamma_bow_ci95=(float(g[1] - Z95 * sd[1]), float(g[1] + Z95 * sd[1])),
            confidence=float(conf), mode=mode, identify_at=cfg.identify_at,
            evidence_s=evidence_s, agreement=agreement,
            peak_paper_delta=float(np.nanmax(paper_delta[seg])),
        ))
        earliest = j if j < N else N - 1
        k = j
    return DetectionResult(events=events, undecidable=undecidable, t=t, delta=delta, statistic=stat,
                           decision_threshold=thr, decidable=decidable, undecidable_mask=bad, config=cfg,
                           paper_delta=paper_delta)
