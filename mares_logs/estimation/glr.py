"""Single-fault likelihood-ratio measure δ_H: the default decision measure (issue 14).

The paper's δ (eq. 12) compares the two γ: δ = |γ_s − γ_b| / √(λ₁ + λ₂). The difference cancels
a model error that biases both γ alike, which is what it was designed for (paper section III;
without bias states a buoyancy or damping error lands in both γ). With the bias states the
heave/pitch model error is mostly carried by b_Z, b_M, and the difference costs power: when
one thruster dies while the other is lightly loaded, the other's γ is weakly observable and
correlated with the biases; it wanders (γ_s ≈ 0.4–0.5 with a wide variance in issue 14's
trace) and δ stays under the threshold although γ_b reads 1.05 ± 0.05.

Derivation (docs/method.md §2.4a). The filter gives γ̂ = [γ̂_s, γ̂_b] with covariance P_γ (the
γ block of P: the biases and the kinematic states are marginalised, so the γ–bias correlation
is in it). Hypotheses, with c a common-mode model error that the bias states did not absorb:

    H_0:  γ = c·1                 (no fault)
    H_i:  γ = g·e_i + c·1, g > 0  (thruster i lost the fraction g; g > 1 reversed)

c is not estimated but given a prior c ~ N(0, σ_c²) (``common_mode_sigma``). Then γ̂ ~ N(0, Σ)
under H_0 and N(g e_i, Σ) under H_i with Σ = P_γ + σ_c² 1 1ᵀ, and the generalised likelihood
ratio, maximised over g, is

    2 ln Λ_i = (e_iᵀ Σ⁻¹ γ̂)² / (e_iᵀ Σ⁻¹ e_i),   ĝ_i = e_iᵀ Σ⁻¹ γ̂ / (e_iᵀ Σ⁻¹ e_i),

so δ_i = ĝ_i / sd(ĝ_i) = e_iᵀ Σ⁻¹ γ̂ / √(e_iᵀ Σ⁻¹ e_i) (a signed "standard deviations of loss";
only a loss, δ_i > 0, counts) and the measure is δ_H = max(δ_s, δ_b, 0). Limits:

* σ_c → ∞ (any common-mode error allowed): δ_i → (γ_i − γ_j) / √(P_ss + P_bb − 2 P_sb), the
  paper's difference (eq. 12 uses the trace λ₁ + λ₂ = P_ss + P_bb and drops the cross term);
* σ_c → 0 (the biases absorb every common error): δ_i → the z-score of γ_i given γ_j = 0,
  (γ_i − P_ij/P_jj γ_j) / √(P_ii − P_ij²/P_jj).

σ_c sets the trade-off: how large a common γ offset a healthy vehicle may show (default 0.3,
measured in docs/method.md §2.4a and the README's FDI section).

The decision on δ_H is the detector's (threshold or integrated, the same δ_thr, I_thr and τ_f);
undecidable rules, identification and the model-mismatch verdict do not change. The paper's δ is
computed beside it (``DetectionResult.paper_delta``) and ``measure = "paper"`` decides on it.
"""

from __future__ import annotations

import numpy as np


def single_fault_deltas(gamma: np.ndarray, p_gamma: np.ndarray, common_sigma: float) -> np.ndarray:
    """δ_i = e_iᵀ Σ⁻¹ γ̂ / √(e_iᵀ Σ⁻¹ e_i), Σ = P_γ + σ_c² 1 1ᵀ, for i = stern, bow.

    ``gamma`` [..., 2], ``p_gamma`` [..., 2, 2] -> [..., 2] (signed: > 0 is a loss). Written out
    for the 2×2 case: Σ⁻¹ ∝ [[Σ_bb, −Σ_sb], [−Σ_sb, Σ_ss]], the determinant cancels."""
    g = np.asarray(gamma, float)
    P = np.asarray(p_gamma, float)
    c2 = float(common_sigma) ** 2
    s_ss, s_bb, s_sb = P[..., 0, 0] + c2, P[..., 1, 1] + c2, P[..., 0, 1] + c2
    det = s_ss * s_bb - s_sb * s_sb
    num_s, num_b = s_bb * g[..., 0] - s_sb * g[..., 1], s_ss * g[..., 1] - s_sb * g[..., 0]
    with np.errstate(invalid="ignore", divide="ignore"):
        ds = num_s / np.sqrt(s_bb * det)
        db = num_b / np.sqrt(s_ss * det)
    return np.stack([ds, db], axis=-1)


def single_fault_measure(gamma: np.ndarray, p_gamma: np.ndarray, common_sigma: float) -> np.ndarray:
    """δ_H = max(δ_s, δ_b, 0) at each step (see the module doc)."""
    d = single_fault_deltas(gamma, p_gamma, common_sigma)
    return np.maximum(np.nanmax(np.nan_to_num(d, nan=0.0), axis=-1), 0.0)
