"""Model error or thruster fault? Two hypotheses fitted to the same data.

(a) model error: constant corrections θ_c over the whole log (the estimate of
    :func:`~mares_logs.analysis.identify.estimate_corrections`);
(b) thruster fault: (a) plus a change in one thruster's gain, g_i → g_i (1 − γ_f s(t)) from an
    onset t_f (the γ of docs/method.md): s a step, or a linear ramp over ``ramps_s`` (a gradual loss;
    one more parameter in the BIC penalty).

(b) contains (a), so it always fits at least as well; the question is whether the extra
parameters earn their place. Candidate onsets (every ``onset_step_s``, each thruster) are
screened with the score (Lagrange-multiplier) statistic of γ_f at (a)'s solution, with the
window states and θ_c projected out; the best candidate is then refitted in full. Evidence
(BIC, Schwarz 1978, written as a Wald statistic so residual autocorrelation is accounted for):

    ΔBIC_fault = γ̂_f² / var_robust(γ̂_f) − 2 ln n_eff          (2 extra parameters: γ_f, t_f)
    ΔBIC_model = (θ̂ − θ_0)ᵀ Cov_robust⁻¹ (θ̂ − θ_0) − p ln n_eff   (θ_0 = vehicle file)

n_eff = n / κ with κ the mean ratio of robust (HAC) to classical variance: correlated
residuals count as fewer independent samples. ΔBIC > ``strong_evidence`` (10: "very strong",
Kass & Raftery 1995) means the hypothesis explains the log better than the simpler one.

The EKF's γ are read as further evidence (docs/method.md): a model error biases both γ alike
(common mode (γ_s + γ_b)/2, a slow drift), a thruster fault separates them (γ_s − γ_b).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from ..vehicle import VehicleParams
from .config import DiagnoseConfig
from .fit_data import FitData
from .nls import FitResult, StepModel, WindowProblem, fit

THRUSTERS = ("stern", "bow")


@dataclass
class Attribution:
    verdict: str  # "thruster_fault" | "model_error" | "no_significant_error" | "undetermined"
    statement: str
    delta_bic_fault: float | None
    delta_bic_model: float | None
    fault_thruster: str | None = None
    fault_onset_s: float | None = None
    fault_ramp_s: float | None = None  # 0: a step; > 0: a gradual loss over this long
    fault_gamma: float | None = None
    fault_gamma_ci95: tuple[float, float] | None = None
    n_eff: float | None = None
    ekf_evidence: dict = field(default_factory=dict)
    evidence: list[str] = field(default_factory=list)

    def to_dict(self) -> dict:
        return asdict(self)


def _kappa(res: FitResult) -> float:
    """Median ratio robust/classical variance (≥ 1): the residual-autocorrelation inflation."""
    cl = np.diag(res.cov_classical)
    rb = np.diag(res.cov)
    ok = cl > 0
    return float(max(np.median(rb[ok] / cl[ok]), 1.0)) if ok.any() else 1.0


def model_evidence(res: FitResult, nominal: dict[str, float]) -> tuple[float, float]:
    """(ΔBIC_model, n_eff) of the fitted corrections against the vehicle file (Wald form)."""
    n = sum(res.n.values())
    n_eff = n / _kappa(res)
    p = len(res.names)
    if p == 0:
        return 0.0, n_eff
    d = res.theta - np.array([nominal[k] for k in res.names])
    try:
        w = float(d @ np.linalg.solve(res.cov, d))
    except np.linalg.LinAlgError:
        w = float(d @ np.linalg.pinv(res.cov) @ d)
    return w - p * np.log(n_eff), n_eff


def _score_scan(
    data: FitData, vehicle, values: dict[str, float], sigma: dict[str, float], cfg: DiagnoseConfig
):
    """Score statistic of a gain step for every candidate (thruster, onset), at the healthy
    corrections ``values`` with only the window states refitted on ``data``.
    Returns [(score, thruster, t_on, k_on, γ_guess, ramp_s)] best first, and the window states."""
    prob = WindowProblem(data, vehicle, [], fixed=values)
    prob.sigma = dict(sigma)
    base = fit(prob, np.zeros(0), np.zeros(0), max_iterations=cfg.fit.max_iterations, reweight_passes=0)
    x0 = base.x0
    r0 = prob.residuals(np.zeros(0), x0)
    if r0 is None:
        return [], x0
    _, Jn = prob.jacobian(np.zeros(0), x0, r0, np.zeros(0))
    o = prob.order
    D = np.add.reduceat(Jn[o][:, :, None] * Jn[o][:, None, :], prob.w_starts, axis=0)
    Dinv = np.linalg.pinv(D)
    t0w, t1w = data.window_times()
    side = cfg.attribution.min_side_s
    cands = (
        np.arange(t0w.min() + side, t1w.max() - side + 1e-9, cfg.attribution.onset_step_s)
        if t0w.size
        else np.empty(0)
    )
    out = []
    h = 1e-3
    for th, ramp_s in ((th, r) for th in THRUSTERS for r in cfg.attribution.ramps_s):
        sp = WindowProblem(data, vehicle, [], fixed=values,
                           step=StepModel(th, 0, int(round(ramp_s / data.dt))))
        sp.sigma = prob.sigma
        for t_on in cands:
            k_on = int(np.searchsorted(data.t_grid, t_on))
            sp.step.k_on = k_on
            r = sp.residuals(np.array([h]), x0)
            if r is None:
                continue
            v = (r - r0) / h  # ∂r/∂γ_f
            if not np.any(v):
                continue
            # project v on the orthogonal complement of the window-state columns
            gv = np.add.reduceat(Jn[o] * v[o][:, None], prob.w_starts, axis=0)
            dx = np.zeros((data.n_windows, 4))
            dx[prob.w_ids] = np.einsum("wij,wj->wi", Dinv, gv)
            vt = v - np.einsum("ni,ni->n", Jn, dx[prob.rows_window])
            den = float(vt @ vt)
            if den <= 0:
                continue
            num = float(vt @ r0)
            out.append((num * num / den, th, float(t_on), k_on, -num / den, float(ramp_s)))
    out.sort(key=lambda x: -x[0])
    return out, x0


def attribute(
    data: FitData,
    vehicle: VehicleParams,
    healthy: FitResult,
    nominal: dict[str, float],
    cfg: DiagnoseConfig,
    ekf_evidence: dict | None = None,
) -> Attribution:
    """Compare (a) constant corrections with (b) corrections + a thruster-gain step on ``data``
    (all usable windows), starting from the healthy-part fit ``healthy``."""
    free = list(healthy.names)
    dbm, n_eff_h = model_evidence(healthy, nominal)
    evidence = []
    fc, cc = cfg.fit, cfg.covariance
    scales = np.array([cfg.scale.of(n) for n in free])
    th0 = healthy.theta[: len(free)]
    probA = WindowProblem(data, vehicle, free)
    probA.sigma = dict(healthy.sigma)
    resA = fit(
        probA,
        th0,
        scales,
        max_iterations=fc.max_iterations,
        reweight_passes=0,
        cov_bin_s=cc.bin_s,
        cov_bandwidth_s=cc.bandwidth_s,
    )
    scan, x0 = (
        _score_scan(data, vehicle, healthy.values, healthy.sigma, cfg) if data.n_windows >= 2 else ([], None)
    )
    dbf = None
    th = t_on = g = ci = None
    ramp_s = 0.0
    n_eff = n_eff_h
    if scan:
        # the score is a local (linearised) ranking: refit the best candidate of each
        # (thruster, shape) among the leading ones and keep the one with the best ΔBIC
        seen, tops = set(), []
        for c in scan:
            if (c[1], c[5]) not in seen:
                seen.add((c[1], c[5]))
                tops.append(c)
        best = None
        for _, th_c, t_c, k_c, g0, r_c in tops[: cfg.attribution.refit_candidates]:
            sp = WindowProblem(data, vehicle, free, step=StepModel(th_c, k_c, int(round(r_c / data.dt))))
            sp.sigma = dict(healthy.sigma)
            resF = fit(
                sp,
                np.append(th0, np.clip(g0, -0.4, 2.9)),
                np.append(scales, 0.3),
                x0=x0,
                max_iterations=fc.max_iterations,
                reweight_passes=0,
                cov_bin_s=cc.bin_s,
                cov_bandwidth_s=cc.bandwidth_s,
            )
            kap = _kappa(resF)
            ne = sum(resF.n.values()) / kap
            # extra parameters: γ and the onset (and the ramp length of a gradual loss)
            d_c = (resA.cost - resF.cost) / kap - (2 + (r_c > 0)) * np.log(max(ne, 2.0))
            if best is None or d_c > best[0]:
                best = (d_c, th_c, t_c, r_c, resF, ne)
        dbf, th, t_on, ramp_s, resF, n_eff = best
        g = float(resF.theta[-1])
        sd = float(np.sqrt(max(resF.cov[-1, -1], 1e-300)))
        ci = (g - 1.96 * sd, g + 1.96 * sd)
        shape_txt = f"ramp over {ramp_s:.0f} s" if ramp_s > 0 else "step"
        evidence.append(
            f"thruster-fault hypothesis: best {shape_txt} on the {th} thruster from t = {t_on:.1f} s, "
            f"γ = {g:.2f} (95 % {ci[0]:.2f} … {ci[1]:.2f}), ΔBIC = {dbf:.1f} against constant "
            "corrections"
        )
    evidence.append(
        f"model-error hypothesis: corrections against the vehicle file ΔBIC = {dbm:.1f} "
        f"(healthy part, n_eff = {n_eff_h:.0f} of {sum(healthy.n.values())} samples)"
    )
    strong = cfg.attribution.strong_evidence
    small = g is not None and abs(g) < cfg.attribution.min_gamma
    if small and dbf is not None and dbf > strong:
        evidence.append(
            f"the best thruster step (γ = {g:.2f}) is statistically clear but smaller than "
            f"{cfg.attribution.min_gamma:g}: treated as model error, not a fault"
        )
    if dbf is not None and dbf > strong and not small:
        verdict = "thruster_fault"
        statement = (
            f"a thruster fault explains the log better: the {th} thruster's effectiveness changes by "
            f"γ = {g:.2f} from t ≈ {t_on:.0f} s"
            + (f" (a gradual loss over about {ramp_s:.0f} s)" if ramp_s > 0 else "")
            + f" (ΔBIC {dbf:.0f} over constant model corrections)"
        )
        if dbm > strong:
            statement += "; the model is also wrong before it (see the corrections)"
    elif dbm > strong:
        verdict = "model_error"
        statement = (
            "model error explains the log: constant corrections of the vehicle model fit it "
            f"(ΔBIC {dbm:.0f} against the vehicle file) and a thruster fault adds nothing "
            f"(ΔBIC {dbf if dbf is not None else float('nan'):.1f})"
        )
    elif dbf is not None and dbf > 2 and not small:
        verdict = "undetermined"
        statement = (
            f"weak evidence of a {th} thruster change at t ≈ {t_on:.0f} s (ΔBIC {dbf:.1f}); "
            "neither hypothesis is clearly better"
        )
    else:
        verdict = "no_significant_error"
        statement = "the vehicle file explains the log within its noise: no significant model error or fault"
    ev = ekf_evidence or {}
    if ev.get("statement"):
        evidence.append(ev["statement"])
    fault = verdict == "thruster_fault"
    return Attribution(
        verdict,
        statement,
        None if dbf is None else float(dbf),
        float(dbm),
        th if fault else None,
        t_on if fault else None,
        ramp_s if fault else None,
        g if fault else None,
        ci if fault else None,
        float(n_eff),
        ev,
        evidence,
    )


def ekf_gamma_evidence(trace, t_end: float | None = None) -> dict:
    """Common-mode and differential γ of an EKF run (paper state) over the steps before t_end
    where both thrusters are commanded: a model error moves both γ alike, a fault splits them."""
    from ..estimation.measures import difference_sigma

    t = trace.t
    sel = (np.abs(trace.f_stern_cmd_n) > 0.3) & (np.abs(trace.f_bow_cmd_n) > 0.3) & (t >= t[0] + 5.0)
    if t_end is not None:
        sel &= t < t_end
    if sel.sum() < 10:
        return {"statement": "", "steps": int(sel.sum())}
    g = trace.gamma[sel]
    common = (g[:, 0] + g[:, 1]) / 2
    diff = g[:, 0] - g[:, 1]
    sd = difference_sigma(trace.p_gamma[sel])
    z = np.abs(diff) / np.maximum(sd, 1e-9)
    out = {
        "steps": int(sel.sum()),
        "common_mode_mean": float(np.mean(common)),
        "common_mode_p95_abs": float(np.percentile(np.abs(common), 95)),
        "differential_mean": float(np.mean(diff)),
        "differential_p95_abs": float(np.percentile(np.abs(diff), 95)),
        "differential_z_p95": float(np.percentile(z, 95)),
    }
    kind = (
        "a bias common to both γ (model error)"
        if out["common_mode_p95_abs"] > out["differential_p95_abs"]
        else "γ_s and γ_b apart (thruster-like)"
    )
    out["statement"] = (
        f"EKF (paper state, no bias states): common-mode γ mean {out['common_mode_mean']:+.3f}, "
        f"differential γ_s − γ_b mean {out['differential_mean']:+.3f} "
        f"(95 % of |Δγ| ≤ {out['differential_p95_abs']:.3f}): {kind}"
    )
    return out
