"""δ_H, the single-fault likelihood-ratio measure (mares_logs/estimation/glr.py, issue 14)."""

import numpy as np
import pytest

from mares_logs.estimation.detector import hypothesis_distances
from mares_logs.estimation.glr import single_fault_deltas, single_fault_measure
from mares_logs.estimation.measures import fault_measure


def test_limits_are_the_difference_and_the_conditional_z_score():
    g = np.array([0.3, 0.9])
    P = np.array([[0.04, -0.01], [-0.01, 0.02]])
    # σ_c → ∞: the difference normalised with its own variance (eq. 12 keeps only the trace)
    d = single_fault_deltas(g, P, 1e4)
    diff = (g[1] - g[0]) / np.sqrt(P[0, 0] + P[1, 1] - 2 * P[0, 1])
    assert d[1] == pytest.approx(diff, rel=1e-5) and d[0] == pytest.approx(-diff, rel=1e-5)
    # σ_c → 0: the z-score of γ_b given γ_s = 0
    d = single_fault_deltas(g, P, 1e-6)
    cond = (g[1] - P[0, 1] / P[0, 0] * g[0]) / np.sqrt(P[1, 1] - P[0, 1] ** 2 / P[0, 0])
    assert d[1] == pytest.approx(cond, rel=1e-6)


def test_is_the_likelihood_ratio_of_the_single_fault_hypotheses():
    """2 ln Λ_i = min over c of the H_0 misfit − min over (g, c) of the H_i misfit, by brute force."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        g = rng.normal(0, 0.5, 2)
        A = rng.normal(0, 0.2, (2, 2))
        P = A @ A.T + 0.01 * np.eye(2)
        sc = 0.2
        S = P + sc ** 2 * np.ones((2, 2))
        Si = np.linalg.inv(S)
        d = single_fault_deltas(g, P, sc)
        for i in range(2):
            e = np.eye(2)[i]
            gg = np.linspace(-5, 5, 20001)
            r = g[None, :] - gg[:, None] * e[None, :]
            best = np.min(np.einsum("ki,ij,kj->k", r, Si, r))
            assert d[i] ** 2 == pytest.approx(g @ Si @ g - best, rel=1e-3, abs=1e-6)


def test_the_issue_14_case_paper_delta_under_threshold_single_fault_above():
    """Issue 14's trace: the bow dead, γ_b = 1.05 ± 0.05, the lightly loaded stern's γ_s drifted to
    0.45 with a wide variance (correlated with the heave bias): δ (eq. 12) stays under 3."""
    g = np.array([0.45, 1.05])
    P = np.diag([0.25 ** 2, 0.05 ** 2])
    assert fault_measure(g[0], g[1], P) < 3.0
    assert single_fault_measure(g, P, 0.2) > 3.0
    d2 = hypothesis_distances(g, P)
    assert d2[1] < d2[0]  # and the identification rule names the bow


def test_a_common_offset_is_not_a_fault_but_one_thruster_is():
    P = np.diag([0.05 ** 2, 0.05 ** 2])
    assert single_fault_measure(np.array([0.2, 0.2]), P, 0.2) < 1.0  # both γ alike: model error
    assert single_fault_measure(np.array([0.3, 0.0]), P, 0.2) > 3.0  # one thruster: loss
    assert single_fault_measure(np.array([-0.2, -0.2]), P, 0.2) < 1.0  # common, either sign
