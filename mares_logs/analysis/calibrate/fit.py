"""Fit the corrections of :mod:`.params` to a recorded trajectory (docs/calibration.md §3).

Equation error in integral form, per window [t_a, t_b] and calibrated DOF j:

    r_j = [M(θ) (ν(t_b) − ν(t_a))]_j − ∫_{t_a}^{t_b} τ_j(η, ν, f; θ) dt          (M ν̇ = τ, Fossen 7.190)

τ from the 6-DOF model's compiled kernel (the same equations the EKF and the simulator run),
the integral by the trapezoid rule on the grid. Integrating instead of differentiating keeps
the rates' noise out of second derivatives; the windows are short enough (a few seconds)
that a constant-bias error does not accumulate and long enough to average the noise.

Groups: DOFs linked by a shared correction (roll and pitch through the righting arm r_B z)
form a group, fitted on its own equations only (:func:`groups`), two sweeps over the groups.
Windows a DOF does not use (heave while tilted, :mod:`.data`) enter with weight 0.

Weights: each DOF's residuals are divided by their RMS (N·s and N·m·s are not comparable),
first at the vehicle file's values, then ``reweight_passes`` times at the estimate.
Solver: bounded least squares (scipy ``least_squares``, trust-region reflective) in
parameters normalised by their plausible size, Jacobian by central differences.

Covariance of the estimate: classical s² (JᵀJ)⁻¹ and a Newey–West sandwich
(JᵀJ)⁻¹ Ω (JᵀJ)⁻¹ over window scores with Bartlett weights up to ``hac_lag_windows``
(adjacent windows share an endpoint ν, and waves or unmodelled dynamics correlate them);
the larger variance of the two is reported.

Identifiability: a parameter whose standard error exceeds ``max_relative_se`` × its scale is
fixed at the file's value (worst first) and the fit repeated; its note names the parameter it
was most correlated with and the data fact when one explains it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from ...vehicle import SixDofModel, VehicleParams
from ...vehicle import _kernels6 as K6
from .config import CalibrateConfig
from .data import CalibData
from .params import DOF_LABEL, CalParam, apply

Z95 = 1.959963984540054


@dataclass(frozen=True)
class CalEstimate:
    name: str
    label: str
    unit: str
    nominal: float
    value: float
    se: float | None
    ci95: tuple[float, float] | None
    status: str  # "estimated" | "fixed" (at the file's value) | "bound" (held at a physical bound)
    note: str = ""

    @property
    def significant(self) -> bool:
        return self.ci95 is not None and not (self.ci95[0] <= self.nominal <= self.ci95[1])

    def to_dict(self) -> dict:
        return {"name": self.name, "label": self.label, "unit": self.unit, "nominal": self.nominal,
                "value": self.value, "se": self.se, "ci95": list(self.ci95) if self.ci95 else None,
                "status": self.status, "note": self.note, "significant": self.significant}


@dataclass
class FitOutcome:
    estimates: dict[str, CalEstimate]
    vehicle: VehicleParams
    rms_nominal: dict[str, float]  # per DOF, residual RMS with the file's values [N·s or N·m·s]
    rms_fitted: dict[str, float]
    warnings: list[str] = field(default_factory=list)
    n_windows: int = 0


class EquationError:
    """r(θ) of the module doc for one trajectory and one parameter list."""

    def __init__(self, data: CalibData, nominal: VehicleParams, params: list[CalParam]):
        self.data, self.nominal, self.params = data, nominal, params
        self.a, self.b = data.windows[:, 0], data.windows[:, 1]
        rows = np.unique(np.concatenate([np.arange(a, b + 1) for a, b in data.windows]))
        self.rows = rows  # grid rows any window touches
        self.eta = np.ascontiguousarray(data.eta[rows])
        self.nu = np.ascontiguousarray(data.nu[rows])
        self.f = np.ascontiguousarray(data.f[rows])
        self.pos = np.full(data.t.size, -1, dtype=np.int64)
        self.pos[rows] = np.arange(rows.size)
        self.dt = np.diff(data.t[rows])
        self.dnu = data.nu[self.b] - data.nu[self.a]
        self.dofs = np.array(data.dofs, dtype=np.int64)
        self.keep = data.kept().astype(float)  # 0 where a window is kept out of a DOF's equation

    def residuals(self, values) -> np.ndarray:
        """(W, D) residuals [N·s, N·m·s] at parameter values (same order as ``params``)."""
        vp = apply(self.nominal, self.params, values)
        six = SixDofModel.from_params(vp)
        tau = np.empty((self.rows.size, 6))
        K6.tau_series(self.eta, self.nu, self.f, K6.pack(six), tau)
        cum = np.concatenate([np.zeros((1, 6)), np.cumsum(0.5 * (tau[1:] + tau[:-1]) * self.dt[:, None], axis=0)])
        integral = cum[self.pos[self.b]] - cum[self.pos[self.a]]
        r = self.dnu @ six.M.T - integral
        return r[:, self.dofs] * self.keep

    def rms(self, r: np.ndarray) -> np.ndarray:
        """Per-DOF RMS of residuals over the windows each DOF uses."""
        n = np.maximum(self.keep.sum(axis=0), 1.0)
        return np.sqrt((r ** 2).sum(axis=0) / n)


def _hac(J: np.ndarray, r: np.ndarray, W: int, lag: int) -> np.ndarray:
    """Ω = Σ_l w_l Σ_w g_w g_{w+l}ᵀ (+ transpose), g_w the score of window w (J rows grouped)."""
    D = r.size // W
    g = (J * r[:, None]).reshape(W, D, -1).sum(axis=1)
    om = g.T @ g
    for ll in range(1, min(lag, W - 1) + 1):
        c = g[:-ll].T @ g[ll:]
        om += (1.0 - ll / (lag + 1.0)) * (c + c.T)
    return om


def _reason(p: CalParam, ex: dict[str, float]) -> str:
    j = p.dofs[0]
    sd = ex.get(f"std_nu_{j}")
    if sd is not None and p.kind in ("added", "linear", "quadratic") and sd < 0.01:
        unit = "m/s" if j < 3 else "rad/s"
        return f"{DOF_LABEL[j]} speed barely varied (std {sd:.3g} {unit})"
    return ""


def groups(params: list[CalParam], dofs: tuple[int, ...]) -> list[tuple[list[int], list[int]]]:
    """(residual columns, parameter indices) of each group of DOFs linked by a shared parameter
    (roll and pitch through r_B z): each group is fitted on its own equations only, so that a
    parameter is never identified from a coupling term of another DOF's noisier equation (the
    Munk moment of Z_ẇ in pitch, say)."""
    col = {j: i for i, j in enumerate(dofs)}
    comp = {j: j for j in dofs}

    def root(j):
        while comp[j] != j:
            j = comp[j]
        return j

    for p in params:
        r = [j for j in p.dofs if j in col]
        for j in r[1:]:
            comp[root(j)] = root(r[0])
    out: dict[int, tuple[list[int], list[int]]] = {}
    for j in dofs:
        out.setdefault(root(j), ([], []))[0].append(col[j])
    for k, p in enumerate(params):
        out[root(p.dofs[0])][1].append(k)
    return [g for g in out.values() if g[1]]


@dataclass
class _GroupResult:
    values: np.ndarray
    se: dict[int, float]
    notes: dict[int, str]
    pinned: dict[int, float]
    warnings: list[str]


def _fit_group(prob: EquationError, values: np.ndarray, members: list[int], cols: list[int], params, cfg,
               ex) -> _GroupResult:
    """Bounded least squares of one group with the identifiability rule (module doc)."""
    ide = cfg.identifiability
    nom = np.array([p.nominal for p in params])
    scale = np.array([p.scale for p in params])
    lo = np.array([p.lower for p in params])
    hi = np.array([p.upper for p in params])
    start = values.copy()
    ref = start.copy()  # a fixed parameter goes back to the file's value, a pinned one to its bound
    ref[members] = np.clip(nom[members], lo[members], hi[members])
    free = list(members)
    notes: dict[int, str] = {}
    pinned: dict[int, float] = {}
    cols = list(cols)
    sigma = prob.rms(prob.residuals(start))[cols]
    sigma[sigma <= 0] = 1.0
    W = prob.a.size
    while free:
        fi = np.array(free)

        def fun(x, fi=fi, sigma=sigma):
            v = ref.copy()
            v[fi] = ref[fi] + x * scale[fi]
            return (prob.residuals(v)[:, cols] / sigma).ravel()

        lb, ub = (lo[fi] - ref[fi]) / scale[fi], (hi[fi] - ref[fi]) / scale[fi]
        # start strictly inside the bounds: a file value on its bound (no damping written, 0)
        # would otherwise limit the trust-region steps to nothing
        x0 = np.clip((start[fi] - ref[fi]) / scale[fi], lb + 0.01, ub - 0.01)
        for _pass in range(ide.reweight_passes + 1):
            sol = least_squares(fun, x0, jac="3-point", bounds=(lb, ub), method="trf", x_scale=1.0,
                                diff_step=1e-4, max_nfev=200, kwargs={"sigma": sigma})
            x0 = sol.x
            v = ref.copy()
            v[fi] = ref[fi] + x0 * scale[fi]
            s_new = prob.rms(prob.residuals(v))[cols]
            if _pass < ide.reweight_passes:
                sigma = np.where(s_new > 0, s_new, sigma)
        J, r = sol.jac, sol.fun  # whitened, normalised units
        A = J.T @ J
        try:
            Ai = np.linalg.inv(A)
        except np.linalg.LinAlgError:
            Ai = np.linalg.pinv(A)
        cov_cl = Ai * float(r @ r) / max(1.0, float(prob.keep[:, cols].sum()) - fi.size)
        cov_hac = Ai @ _hac(J, r, W, ide.hac_lag_windows) @ Ai
        var = np.maximum(np.diag(cov_cl), np.diag(cov_hac))
        var = np.where(np.isfinite(var) & (var > 0), var, np.inf)  # a singular direction: undetermined
        d = np.sqrt(np.maximum(np.diag(cov_cl), 1e-300))
        corr = np.clip(cov_cl / np.outer(d, d), -1.0, 1.0)
        rel = np.sqrt(var)  # normalised units: standard error / scale
        worst = int(np.argmax(rel))
        if rel[worst] > ide.max_relative_se:
            k = free[worst]
            others = [(abs(corr[worst, i]), free[i]) for i in range(fi.size) if i != worst]
            why = _reason(params[k], ex)
            if others:
                c, kk = max(others)
                why = (why + "; " if why else "") + f"most correlated with {params[kk].name} (|corr| {c:.2f})"
            notes[k] = (f"not identifiable from this log (standard error {rel[worst]:.2g} × its plausible size "
                        f"{params[k].scale:.3g} {params[k].unit})" + (f": {why}" if why else "")
                        + "; kept at the file's value")
            free.remove(k)
            start = v
            start[k] = ref[k]
            continue
        hit = [k for i, k in enumerate(fi) if x0[i] <= lb[i] + 1e-6 or x0[i] >= ub[i] - 1e-6]
        if hit:  # the data pull past a physical bound: hold it there, fit the others
            start = v
            for k in hit:
                free.remove(k)
                bound = lo[k] if v[k] - lo[k] < hi[k] - v[k] else hi[k]
                pinned[k] = ref[k] = start[k] = float(bound)
                notes[k] = (f"at its physical bound {bound:g} {params[k].unit}: the data pull beyond it "
                            "(another error, e.g. an unmodelled one, is absorbed here)")
            continue
        warnings = [f"{params[fi[i]].name} and {params[fi[j]].name} are barely separable in this log "
                    f"(correlation {corr[i, j]:+.2f}): their combined effect is determined, not each"
                    for i in range(fi.size) for j in range(i + 1, fi.size)
                    if abs(corr[i, j]) > ide.correlation_warning]
        return _GroupResult(v, {int(k): float(np.sqrt(var[i]) * scale[k]) for i, k in enumerate(fi)},
                            notes, pinned, warnings)
    out = start.copy()
    return _GroupResult(out, {}, notes, pinned, [])


def fit_corrections(data: CalibData, nominal: VehicleParams, params: list[CalParam],
                    cfg: CalibrateConfig, sweeps: int = 2) -> FitOutcome:
    """Estimate ``params`` on ``data``: each DOF group on its own equations (:func:`groups`),
    ``sweeps`` passes over the groups (each holds the others at their latest values)."""
    prob = EquationError(data, nominal, params)
    nom = np.array([p.nominal for p in params])
    lo = np.array([p.lower for p in params])
    hi = np.array([p.upper for p in params])
    r0 = prob.residuals(nom)
    names = [DOF_LABEL[j] for j in data.dofs]
    rms_nom = dict(zip(names, prob.rms(r0).tolist()))
    ex = data.excitation()
    values = np.clip(nom, lo, hi)
    results: dict[int, _GroupResult] = {}
    grs = groups(params, data.dofs)
    for _sweep in range(sweeps):
        for gi, (cols, members) in enumerate(grs):
            res = _fit_group(prob, values, members, cols, params, cfg, ex)
            values = res.values
            results[gi] = res
    est: dict[str, CalEstimate] = {}
    se, notes, pinned, warnings = {}, {}, {}, []
    for res in results.values():
        se.update(res.se)
        notes.update(res.notes)
        pinned.update(res.pinned)
        warnings += res.warnings
    for k, p in enumerate(params):
        if k in se:
            s = se[k]
            est[p.name] = CalEstimate(p.name, p.label, p.unit, float(nom[k]), float(values[k]), s,
                                      (float(values[k] - Z95 * s), float(values[k] + Z95 * s)), "estimated")
        else:
            est[p.name] = CalEstimate(p.name, p.label, p.unit, float(nom[k]), pinned.get(k, float(nom[k])), None,
                                      None, "bound" if k in pinned else "fixed", notes.get(k, ""))
    final = [e.value for e in est.values()]
    r1 = prob.residuals(final)
    rms_fit = dict(zip(names, prob.rms(r1).tolist()))
    return FitOutcome(est, apply(nominal, params, final), rms_nom, rms_fit, warnings, int(r0.shape[0]))
