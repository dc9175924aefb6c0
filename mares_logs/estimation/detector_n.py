"""Fault measure, decision and identification for N thrusters (issue 13, item 2), from a
:class:`~mares_logs.estimation.ekf_n.TraceN`. Derivation: docs/method.md, "N thrusters".

Fault measure of thruster i against the others (single-fault hypothesis H_i): with the set
O_i of the other thrusters decidable at that step (commanded, so their γ is observable),

    d_i = γ_i − (1/|O_i|) Σ_{j∈O_i} γ_j,      σ_i² = P_ii + (1/|O_i|²) Σ_{j∈O_i} P_jj,
    δ_i = |d_i| / σ_i.

The mean of the others is the common-mode part a model error gives every thruster alike
(more damping than modelled), so the difference cancels it as the paper's γ_s − γ_b does,
and σ_i² sums the variances as the paper's λ_1 + λ_2 (= trace of P_γ) does: for N = 2,
δ_s = δ_b = |γ_s − γ_b| / √(λ_1 + λ_2), eq. 12 with f_λ = √. δ = max_i δ_i over decidable
thrusters; the decision integrates (δ − δ_thr)⁺ with forgetting, as the paper's variant.

Identification: the single-fault hypothesis γ = g e_i (g ≥ 0) closest to the estimate in
the metric of P_γ, d²_i = min_g (γ̂ − g e_i)ᵀ P_γ⁻¹ (γ̂ − g e_i) (the MARES rule for N = 2).
The ambiguity set is every hypothesis whose d² is within the 95 % χ²(1) quantile (3.84) of
the best one: the filter's covariance cannot tell them apart (e.g. two motors with the same
column of B on the modelled DOFs, driven by the same command), and the report says so
instead of tossing a coin.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from .config import DetectorConfig
from .detector import integrate_excess
from .ekf_n import TraceN

#: χ²(1) 95 % quantile: hypotheses closer than this to the best cannot be separated
AMBIGUITY_CHI2 = 3.841


def fault_measures(gamma: np.ndarray, p_gamma: np.ndarray, active: np.ndarray) -> np.ndarray:
    """δ_i per step and thruster (T, M); NaN where thruster i or all others are not decidable."""
    g = np.asarray(gamma, float)
    var = np.einsum("...ii->...i", np.asarray(p_gamma, float))
    act = np.asarray(active, bool)
    n_act = act.sum(axis=1, keepdims=True)
    n_o = n_act - act  # others decidable, per thruster
    sum_g = np.where(act, g, 0.0).sum(axis=1, keepdims=True) - np.where(act, g, 0.0)
    sum_v = np.where(act, var, 0.0).sum(axis=1, keepdims=True) - np.where(act, var, 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        d = g - sum_g / n_o
        s2 = var + sum_v / n_o ** 2
        out = np.abs(d) / np.sqrt(s2)
    out[~act | (n_o < 1)] = np.nan
    return out


def hypothesis_distances(gamma: np.ndarray, p_gamma: np.ndarray) -> np.ndarray:
    """d²_i = min_{g≥0} (γ̂ − g e_i)ᵀ P⁻¹ (γ̂ − g e_i) for one estimate (M,), (M, M) -> (M,)."""
    Pi = np.linalg.inv(np.asarray(p_gamma, float))
    gamma = np.asarray(gamma, float)
    out = np.empty(gamma.size)
    for i in range(gamma.size):
        gi = max(float(Pi[i] @ gamma) / Pi[i, i], 0.0)
        r = gamma.copy()
        r[i] -= gi
        out[i] = float(r @ Pi @ r)
    return out


@dataclass(frozen=True)
class FaultEventN:
    onset_s: float
    detected_s: float
    end_s: float
    thruster: str  # the closest single-fault hypothesis
    ambiguity: tuple[str, ...]  # hypotheses the covariance cannot separate from it (incl. itself)
    ambiguity_reason: str
    identified_s: float
    gamma: float  # of the identified thruster, there
    gamma_ci95: tuple[float, float]
    peak_delta: float
    peak_s: float
    evidence_s: float


@dataclass
class DetectionN:
    events: list[FaultEventN]
    delta: np.ndarray  # (T,) max_i δ_i over decidable thrusters
    delta_i: np.ndarray  # (T, M)
    statistic: np.ndarray  # (T,) decision statistic
    decidable: np.ndarray  # (T,) at least two thrusters commanded and the depth recent
    active: np.ndarray  # (T, M) thruster commanded (|f| ≥ idle_force_n)
    thrusters: tuple[str, ...]
    undecidable_reasons: list[str] = field(default_factory=list)
    # δ excursions whose thruster's γ never cleared [detector] min_confirmed_gamma: not faults
    unconfirmed: list[FaultEventN] = field(default_factory=list)

    def undecidable_fraction(self) -> float:
        return float(1.0 - self.decidable.mean()) if self.decidable.size else 1.0

    def to_dict(self) -> dict:
        return {"events": [asdict(e) for e in self.events], "thrusters": list(self.thrusters),
                "unconfirmed_events": [asdict(e) for e in self.unconfirmed],
                "undecidable_fraction": self.undecidable_fraction(),
                "undecidable_reasons": self.undecidable_reasons,
                "peak_delta": float(np.nanmax(self.delta)) if np.isfinite(self.delta).any() else None}


def _gap_mask(t: np.ndarray, valid: np.ndarray, gap_s: float) -> np.ndarray:
    """True where the last valid sample is older than gap_s."""
    last = np.where(valid, t, np.nan)
    last[0] = t[0]  # the filter starts on a depth sample
    last = np.fmax.accumulate(np.nan_to_num(last, nan=-np.inf))
    return (t - last) > gap_s


def detect_n(trace: TraceN, cfg: DetectorConfig | None = None) -> DetectionN:
    """Decide, identify and time faults over a whole N-thruster trace (module docstring)."""
    cfg = cfg or DetectorConfig()
    t = trace.t
    cmd = np.column_stack([trace.command(n) for n in trace.thrusters])
    active = np.abs(cmd) >= cfg.idle_force_n
    reasons = []
    bad = t < t[0] + cfg.warmup_s
    depth_i = trace.meas_names.index("depth_m")
    gap = _gap_mask(t, np.isfinite(trace.innovation[:, depth_i]), cfg.gap_s)
    if gap.any():
        reasons.append(f"no depth_m for more than {cfg.gap_s:g} s")
    if "theta_rad" in trace.state_names:
        th = trace.x[:, trace.state_names.index("theta_rad")]
        steep = np.abs(th) > cfg.max_pitch_rad
        if steep.any():
            reasons.append(f"|θ| > {cfg.max_pitch_rad:g} rad (outside the model's validity)")
        bad |= steep
    # at the surface the hull is partly out of the water (unmodelled buoyancy, ventilating
    # thrusters), and the filter re-settles for surface_settle_s after it (as the paper stage)
    height = float(trace.config.get("vehicle", {}).get("rigid_body", {}).get("height_m", 0.0))
    surf_z = max(cfg.surface_depth_m, 0.5 * height)
    at_surface = trace.x[:, trace.state_names.index("z_m")] < surf_z
    runs = np.flatnonzero(np.diff(at_surface.astype(int)) == -1) + 1  # steps that leave the surface
    for b in runs:
        at_surface[b:] |= t[b:] < t[b] + cfg.surface_settle_s
    if at_surface.any():
        reasons.append(f"at the surface (z < {surf_z:.2f} m, half the hull height, and {cfg.surface_settle_s:g} s "
                       "after it)")
    # a thruster at its force limit: the loop has lost authority and the lagged, saturated force
    # is not the model's (the paper stage's saturation rule, per thruster here)
    sat = np.zeros(t.size, bool)
    if cfg.saturation != "off":
        lims = {t_["name"]: (t_["max_forward_n"], t_["max_reverse_n"])
                for t_ in trace.config.get("vehicle", {}).get("thrusters", ()) if isinstance(t_, dict)}
        for j, name in enumerate(trace.all_thrusters):
            if name in lims:
                fwd, rev = lims[name]
                f = trace.f_cmd_n[:, j]
                sat |= (f >= cfg.saturation_fraction * fwd) | (f <= -cfg.saturation_fraction * rev)
        if sat.any():
            reasons.append(f"a thruster saturated (|f_cmd| ≥ {cfg.saturation_fraction:g} × its limit)")
    bad |= gap | at_surface | sat
    few = active.sum(axis=1) < 2
    if (few & ~bad).any():
        reasons.append("fewer than two thrusters commanded: no γ to compare")
    decidable = ~bad & ~few
    act = active & decidable[:, None]
    delta_i = fault_measures(trace.gamma, trace.p_gamma, act)
    delta = np.where(decidable, np.nanmax(np.where(np.isnan(delta_i), -np.inf, delta_i), axis=1), 0.0)
    delta = np.where(np.isfinite(delta), delta, 0.0)
    if cfg.mode == "threshold":
        stat, thr = delta, cfg.delta_threshold
    else:
        stat, thr = integrate_excess(t, delta, cfg.delta_threshold, cfg.forgetting_time_s), cfg.integral_threshold_s
    events: list[FaultEventN] = []
    unconfirmed: list[FaultEventN] = []
    k, T = 0, t.size
    while k < T:
        if not (decidable[k] and stat[k] > thr):
            k += 1
            continue
        det_k = k
        onset_k = det_k
        while onset_k > 0 and delta[onset_k - 1] >= cfg.onset_fraction * cfg.delta_threshold:
            onset_k -= 1
        end_k = det_k
        quiet_since = None
        while end_k < T - 1:
            end_k += 1
            if stat[end_k] > (thr if cfg.mode == "threshold" else 0.0):
                quiet_since = None
            elif quiet_since is None:
                quiet_since = t[end_k]
            elif t[end_k] - quiet_since >= cfg.rearm_s:
                break
        span = np.arange(det_k, end_k + 1)
        ev_mask = decidable[span] & (delta[span] > cfg.delta_threshold)
        evid = span[ev_mask]
        confirm_k = _confirmation(trace, act, evid, cfg.min_confirmed_gamma)
        ik = int(evid[-1]) if evid.size else det_k
        pk = int(span[np.argmax(delta[span])])
        d2, best = _closest_hypothesis(trace, act, ik)
        amb = tuple(trace.thrusters[j] for j in np.flatnonzero(d2 - d2[best] < AMBIGUITY_CHI2))
        why = ""
        if len(amb) > 1:
            why = (f"{' or '.join(amb)}: their single-fault hypotheses are within the 95 % χ² distance "
                   f"({AMBIGUITY_CHI2}) of each other at t = {t[ik]:.1f} s; the excitation did not separate them")
        g = float(trace.gamma[ik, best])
        s = math.sqrt(max(float(trace.p_gamma[ik, best, best]), 0.0))
        if g - 1.96 * s <= cfg.min_confirmed_gamma:
            confirm_k = None  # the event's own identification no longer excludes a small loss
        dt = np.diff(t, prepend=t[0])
        (events if confirm_k is not None else unconfirmed).append(FaultEventN(
            onset_s=float(t[onset_k]), detected_s=float(t[confirm_k if confirm_k is not None else det_k]),
            end_s=float(t[end_k]),
            thruster=trace.thrusters[best], ambiguity=amb, ambiguity_reason=why, identified_s=float(t[ik]),
            gamma=g, gamma_ci95=(g - 1.96 * s, g + 1.96 * s), peak_delta=float(delta[pk]), peak_s=float(t[pk]),
            evidence_s=float(dt[evid].sum()) if evid.size else 0.0))
        k = end_k + 1
    return DetectionN(events, delta, delta_i, stat, decidable, active, trace.thrusters, reasons, unconfirmed)


def _closest_hypothesis(trace: TraceN, act: np.ndarray, k: int) -> tuple[np.ndarray, int]:
    """(d² of every single-fault hypothesis at step k, the closest one), among the commanded
    thrusters when at least two are."""
    d2 = hypothesis_distances(trace.gamma[k], trace.p_gamma[k])
    d2 = np.where(act[k], d2, np.inf) if act[k].sum() >= 2 else d2
    return d2, int(np.argmin(d2))


def _confirmation(trace: TraceN, act: np.ndarray, evid: np.ndarray, min_gamma: float) -> int | None:
    """First evidence step at which the closest single-fault hypothesis's γ is above
    ``min_gamma`` with 95 % confidence (γ − 1.96 σ > min_gamma), else None: a δ excursion is a
    fault only once the filter is sure a thruster lost at least that fraction (and, checked by
    the caller, still is at the event's identification step: a transient that decays is not)."""
    for k in evid:
        _d2, b = _closest_hypothesis(trace, act, int(k))
        if trace.gamma[k, b] - 1.96 * math.sqrt(max(float(trace.p_gamma[k, b, b]), 0.0)) > min_gamma:
            return int(k)
    return None
