"""Fault measure δ (paper eq. 12) and filter-consistency statistics (NIS).

δ = |γ_s − γ_b| / f_λ(λ_1 + λ_2), λ_i the eigenvalues of the 2×2 γ block P_γ of the
covariance (their sum is its trace). CHOICE (docs/method.md): f_λ(x) = √x, so δ reads roughly
as "standard deviations apart". The difference cancels model errors that bias both γ
alike; dividing by the uncertainty avoids deciding during transients and while a thruster
is idle (its γ variance grows, δ falls).

NIS: for each update, ε = νᵀ S⁻¹ ν with ν the joint innovation and S its covariance; for a
consistent filter ε ~ χ²(m), m the number of measurements used. Over N updates the sum is
χ²(Σm), which gives the two-sided bounds of :func:`nis_summary`.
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

    @property
    def consistent(self) -> bool:
        return self.lower <= self.ratio <= self.upper

    def to_dict(self) -> dict:
        return {"updates": self.updates, "dof_total": self.dof_total, "nis_total": self.nis_total,
                "ratio": self.ratio, "lower": self.lower, "upper": self.upper,
                "probability": self.probability, "consistent": self.consistent,
                "per_measurement": self.per_measurement}


def nis_summary(nis, dof, innovation=None, innovation_var=None, meas_names=(), *,
                probability: float = 0.99, mask=None) -> NisSummary:
    """Σ NIS / Σ dof over the updates (rows with dof > 0, and ``mask`` if given), with the
    χ²(Σ dof) bounds: ratio ∈ [χ²_{(1−p)/2}, χ²_{(1+p)/2}] / Σ dof for a consistent filter."""
    nis, dof = np.asarray(nis, float), np.asarray(dof, int)
    sel = dof > 0
    if mask is not None:
        sel &= np.asarray(mask, bool)
    d = int(dof[sel].sum())
    s = float(nis[sel].sum())
    if d == 0:
        return NisSummary(0, 0, 0.0, float("nan"), float("nan"), float("nan"), probability, {})
    a = (1 - probability) / 2
    lo, hi = chi2_ppf([a, 1 - a], d) / d
    per = {}
    if innovation is not None and innovation_var is not None:
        inn, sv = np.asarray(innovation, float)[sel], np.asarray(innovation_var, float)[sel]
        for i, name in enumerate(meas_names):
            ok = ~np.isnan(inn[:, i])
            if ok.any():
                per[name] = float(np.mean(inn[ok, i] ** 2 / sv[ok, i]))
    return NisSummary(int(sel.sum()), d, s, s / d, float(lo), float(hi), probability, per)


def trace_nis_summary(trace, *, probability: float = 0.99, mask=None) -> NisSummary:
    return nis_summary(trace.nis, trace.nis_dof, trace.innovation, trace.innovation_var,
                       trace.meas_names, probability=probability, mask=mask)
