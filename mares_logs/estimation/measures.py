"""Fault measure δ (paper eq. 12) and filter-consistency statistics (NIS).

δ = |γ_s − γ_b| / f_λ(λ_1 + λ_2), λ_i the eigenvalues of the 2×2 γ block P_γ of the
covariance (their sum is its trace). CHOICE (docs/method.md): f_λ(x) = √x, so δ reads roughly
as "standard deviations apart". The difference cancels model errors that bias both γ
alike; dividing by the uncertainty avoids deciding during transients and while a thruster
is idle (its γ variance grows, δ falls).

NIS: for each update, ε = νᵀ S⁻¹ ν with ν the joint innovation and S its covariance; for a
consistent filter ε ~ χ²(m), m the number of measurements used. Over N independent updates the
sum is χ²(Σm). Successive innovations of a real filter are not independent (slow model errors,
waves, a filter that over- or under-corrects), so the bounds of :func:`nis_summary` use an
effective number of degrees of freedom Σm/τ, τ the integrated autocorrelation time of the NIS
series estimated by batch means (docs/method.md §"Filter consistency"): with batches b of
``batch_s`` seconds, e_k = ε_k − r m_k (r = Σε/Σm),

    τ = Σ_b (Σ_{k∈b} e_k)² / Σ_k e_k²,   clipped to ≥ 1,

the variance of the sum against what independent updates would give (Flegal & Jones 2010,
batch means for a ratio estimator). Bounds: χ²_{(1∓p)/2}(Σm/τ) / (Σm/τ).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def chi2_ppf(q, dof):
    """χ²(dof) quantile at probability ``q`` (scalar or array).

    The same formula scipy.stats.chi2.ppf evaluates (2·P⁻¹(dof/2, q), P the regularized lower
    incomplete gamma function), so the numbers are identical, without importing scipy.stats
    (about a second of start-up); scipy.special is imported only when a quantile is needed."""
    from scipy.special import gammaincinv

    return 2.0 * gammaincinv(np.asarray(dof, dtype=float) / 2.0, np.asarray(q, dtype=float))


def f_lambda(x):
    """f_λ(x) = √x (docs/method.md CHOICE): any increasing function is allowed by eq. 12."""
    return np.sqrt(x)


def fault_measure(gamma_s, gamma_b, p_gamma) -> np.ndarray:
    """δ of eq. 12 for scalars or series; ``p_gamma`` is (2, 2) or (N, 2, 2)."""
    pg = np.asarray(p_gamma, dtype=float)
    trace = pg[..., 0, 0] + pg[..., 1, 1]  # λ_1 + λ_2
    return np.abs(np.asarray(gamma_s) - np.asarray(gamma_b)) / f_lambda(trace)


def difference_sigma(p_gamma) -> np.ndarray:
    """Standard deviation of γ_s − γ_b: √(P_ss + P_bb − 2 P_sb)."""
    pg = np.asarray(p_gamma, dtype=float)
    return np.sqrt(np.maximum(pg[..., 0, 0] + pg[..., 1, 1] - 2 * pg[..., 0, 1], 0.0))


@dataclass(frozen=True)
class NisSummary:
    """Mean NIS per degree of freedom and its two-sided χ² bounds for a consistent filter."""

    updates: int
    dof_total: int
    nis_total: float
    ratio: float  # Σ NIS / Σ dof: 1 for a consistent filter
    lower: float  # bounds on the ratio at the given probability
    upper: float
    probability: float
    per_measurement: dict[str, float]  # mean ν²/S per measurement slot (each ~1)
    autocorrelation_time: float = 1.0  # τ of the NIS series (batch means); 1: as if independent

    @property
    def consistent(self) -> bool:
        return self.lower <= self.ratio <= self.upper

    @property
    def state(self) -> str:
        """"consistent", "conservative" (innovations smaller than the filter expects: its noise
        is set larger than the data's; no false alarms from it) or "overconfident" (larger: model
        error or noise set too low), "no updates"."""
        if not np.isfinite(self.ratio):
            return "no updates"
        return "consistent" if self.consistent else "conservative" if self.ratio < self.lower else "overconfident"

    def describe(self) -> str:
        """The words the fdi summary prints after the bounds."""
        return {"consistent": "consistent",
                "conservative": "conservative (innovations smaller than the filter expects; "
                                "its noise settings are larger than the data's)",
                "overconfident": "NOT consistent (innovations larger than the filter expects: "
                                 "model error or noise set too low)",
                "no updates": "no updates"}[self.state]

    def to_dict(self) -> dict:
        return {"updates": self.updates, "dof_total": self.dof_total, "nis_total": self.nis_total,
                "ratio": self.ratio, "lower": self.lower, "upper": self.upper,
                "probability": self.probability, "consistent": self.consistent,
                "autocorrelation_time": self.autocorrelation_time, "state": self.state,
                "per_measurement": self.per_measurement}


def autocorrelation_time(t, nis, dof, batch_s: float, min_batches: int = 10) -> float:
    """τ of the NIS series by batch means (module doc): batches of ``batch_s`` seconds, shortened
    so the log has at least ``min_batches`` of them; 1 when there are too few updates."""
    t, nis, dof = np.asarray(t, float), np.asarray(nis, float), np.asarray(dof, float)
    if t.size < 2 * min_batches or not batch_s > 0:
        return 1.0
    span = float(t[-1] - t[0])
    b = min(batch_s, span / min_batches) if span > 0 else batch_s
    if not b > 0:
        return 1.0
    e = nis - (nis.sum() / dof.sum()) * dof
    den = float(np.sum(e * e))
    if not den > 0:
        return 1.0
    k = np.floor((t - t[0]) / b).astype(np.int64)
    sums = np.bincount(k, weights=e)
    return max(1.0, float(np.sum(sums * sums)) / den)


def nis_summary(nis, dof, innovation=None, innovation_var=None, meas_names=(), *,
                probability: float = 0.99, mask=None, t=None, batch_s: float = 0.0) -> NisSummary:
    """Σ NIS / Σ dof over the updates (rows with dof > 0, and ``mask`` if given), with the
    χ² bounds of a consistent filter: ratio ∈ [χ²_{(1−p)/2}(ν), χ²_{(1+p)/2}(ν)] / ν, ν = Σ dof / τ
    (τ by batch means of ``batch_s`` s when ``t`` is given; τ = 1 otherwise: independent updates)."""
    nis, dof = np.asarray(nis, float), np.asarray(dof, int)
    sel = dof > 0
    if mask is not None:
        sel &= np.asarray(mask, bool)
    d = int(dof[sel].sum())
    s = float(nis[sel].sum())
    if d == 0:
        return NisSummary(0, 0, 0.0, float("nan"), float("nan"), float("nan"), probability, {})
    tau = autocorrelation_time(np.asarray(t, float)[sel], nis[sel], dof[sel], batch_s) if t is not None else 1.0
    a = (1 - probability) / 2
    lo, hi = chi2_ppf([a, 1 - a], d / tau) / (d / tau)
    per = {}
    if innovation is not None and innovation_var is not None:
        inn, sv = np.asarray(innovation, float)[sel], np.asarray(innovation_var, float)[sel]
        for i, name in enumerate(meas_names):
            ok = ~np.isnan(inn[:, i])
            if ok.any():
                per[name] = float(np.mean(inn[ok, i] ** 2 / sv[ok, i]))
    return NisSummary(int(sel.sum()), d, s, s / d, float(lo), float(hi), probability, per, tau)


def trace_nis_summary(trace, *, probability: float = 0.99, mask=None, batch_s: float = 0.0) -> NisSummary:
    """:func:`nis_summary` of a trace (either stage's); ``batch_s`` > 0: autocorrelation-aware bounds."""
    return nis_summary(trace.nis, trace.nis_dof, trace.innovation, trace.innovation_var,
                       trace.meas_names, probability=probability, mask=mask, t=trace.t, batch_s=batch_s)
