"""Effective thruster gains from the EKF's γ on a healthy dive (docs/calibration.md §4).

After the physical fit (:mod:`.fit`), the N-thruster EKF replays the healthy span with the
corrected vehicle. On a healthy dive every γ_i should be 0; what is left is the thrusters'
effective gain error plus whatever the physical fit could not identify (rotational damping
that this dive did not excite, say), seen through that thruster. The gain is corrected

    g_i ← g_i · (1 − γ̃_i)                     (the EKF's f_eff,i = g_i (1 − γ_i) f_i, ekf_n)

with γ̃_i the median of γ_i over the decidable steps where thruster i is commanded, and the
replay repeated until every |γ̃_i| < ``tolerance`` (a few passes: the γ of thrusters that
act on the same DOF interact). 95 % interval of γ̃_i: batch means over ``batch_s`` batches
(γ is strongly autocorrelated). A thruster commanded for less than ``min_active_s`` keeps its
gain. The corrected gains hold for dives like the calibration one: the cross-validation
(judging another span or dive) measures how far.
"""

from __future__ import annotations

import numpy as np

from ...estimation import AnalysisConfig
from ...vehicle import VehicleParams
from .config import GainConfig
from .fit import Z95, CalEstimate
from .params import thrust_group


def _median_gamma(trace, det, j: int, batch_s: float) -> tuple[float, float, float]:
    """(median γ_j, its standard error by batch means, active seconds)."""
    m = det.decidable & det.active[:, j]
    if not m.any():
        return 0.0, float("nan"), 0.0
    t, g = trace.t[m], trace.gamma[m, j]
    step = np.diff(trace.t, append=trace.t[-1])  # a multi-rate trace's steps are uneven
    active_s = float(step[m].sum())
    k = np.floor((t - t[0]) / batch_s).astype(int)
    means = np.array([np.median(g[k == b]) for b in np.unique(k)])
    se = float(np.std(means, ddof=1) / np.sqrt(means.size)) if means.size > 2 else float("nan")
    return float(np.median(g)), se, active_s


def fit_gains(frame, vp: VehicleParams, acfg: AnalysisConfig, s: GainConfig | None = None
              ) -> tuple[VehicleParams, dict[str, CalEstimate], list[str]]:
    """Corrected gains (module doc): the vehicle, one estimate per thruster, notes."""
    from ...estimation.fdi_n import run_fdi_n

    s = s or GainConfig()
    nominal = {t.name: t.gain for t in vp.thrusters}
    gains = dict(nominal)
    notes: list[str] = []
    last: dict[str, tuple[float, float, float]] = {}
    cur = vp
    for _pass in range(s.max_passes):
        res = run_fdi_n(frame, cur, acfg)
        tr, det = res.trace, res.detection
        last = {n: _median_gamma(tr, det, j, s.batch_s) for j, n in enumerate(tr.thrusters)}
        change = {n: g for n, (g, _se, act) in last.items() if act >= s.min_active_s}
        if s.per == "group":  # one factor per thruster group: the median of its members' γ
            for grp in (0, 1):
                members = [n for n in thrust_group(vp, grp) if n in change]
                if members:
                    gm = float(np.median([change[n] for n in members]))
                    change.update({n: gm for n in members})
        if all(abs(g) < s.tolerance for g in change.values()):
            break
        for n, g in change.items():
            gains[n] = float(np.clip(gains[n] * (1.0 - g), s.lower, s.upper))
        cur = vp.with_thruster_gains(gains)
    else:
        notes.append(f"thruster gains did not settle: some thruster's median γ stayed above {s.tolerance:g} after "
                     f"{s.max_passes} passes")
    est: dict[str, CalEstimate] = {}
    for t in vp.thrusters:
        n = t.name
        g, se, act = last.get(n, (0.0, float("nan"), 0.0))
        key = f"gain_{n}"
        if act < s.min_active_s:
            est[key] = CalEstimate(key, f"thruster {n} effective gain", "", nominal[n], nominal[n], None, None,
                                   "fixed", f"commanded and decidable for {act:.0f} s (< {s.min_active_s:g} s): "
                                   "kept at the file's value")
            continue
        if gains[n] <= s.lower * (1 + 1e-9) or gains[n] >= s.upper * (1 - 1e-9):
            est[key] = CalEstimate(key, f"thruster {n} effective gain", "", nominal[n], gains[n], None, None, "bound",
                                   f"at its bound ({s.lower:g} … {s.upper:g}): the log's thrust and motion disagree "
                                   "more than a gain can explain")
            continue
        # the residual γ̃ (≈ 0 at convergence) and its batch-means spread, carried to the gain
        se_g = gains[n] * se if np.isfinite(se) else None
        ci = (gains[n] - Z95 * se_g, gains[n] + Z95 * se_g) if se_g is not None else None
        est[key] = CalEstimate(key, f"thruster {n} effective gain", "", nominal[n], gains[n], se_g, ci,
                               "estimated")
    return cur, est, notes
