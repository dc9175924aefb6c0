"""The recorded trajectory a calibration fits (docs/calibration.md §1).

On a uniform grid (``[data] step_s``) over the span asked for:

- η: depth of the origin z = d − e_zᵀ R(Θ) r_s (d the reading at the sensor position r_s),
  roll φ, pitch θ, yaw ψ (unwrapped); Savitzky–Golay smoothed (quadratic, ``smooth_s``).
- ν: p, q, r from the smoothed Euler-angle rates, (p, q, r) = T(Θ)⁻¹ Θ̇ (Fossen 2.41);
  w from ż = −sθ u + cθ sφ v + cθ cφ w; u, v (never measured on an ROV) from the EKF replay
  with the vehicle file, which propagates them from thrust and damping, else the logged surge
  speed, else 0.
- f: the logged thruster forces, held between samples, through each thruster's first-order
  lag (exact for a held input) and the same smoothing filter as η, so both sides of
  M Δν = ∫τ dt see one filter (it commutes with the linear terms).

A grid point is used when every signal has a sample within ``gap_s`` and the origin is deeper
than ``min_depth_m``; the used runs are cut into windows of ``window_s``. Windows rolled more
than ``heave_max_roll_rad`` are kept out of the heave equation (w depends on the unmeasured
sway speed v there).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.signal import lfilter, lfilter_zi, savgol_filter

from ...errors import AnalysisError, MissingChannelError
from ...vehicle import VehicleParams
from .config import DataConfig

_ANGLES = (("roll_rad", 3), ("pitch_rad", 4), ("yaw_rad", 5))


@dataclass
class CalibData:
    t: np.ndarray  # (K,) grid [s]
    eta: np.ndarray  # (K, 6) [x, y, z, φ, θ, ψ] (x, y unused: 0)
    nu: np.ndarray  # (K, 6) [u, v, w, p, q, r]
    f: np.ndarray  # (K, N) lagged thruster forces [N], vehicle thruster order
    used: np.ndarray  # (K,) bool
    windows: np.ndarray  # (W, 2) grid indices [a, b] of each window
    dofs: tuple[int, ...]  # ν rows calibrated: modelled and measured (heave, roll, pitch, yaw)
    source: str
    span_s: tuple[float, float]
    notes: list[str] = field(default_factory=list)
    keep: np.ndarray | None = None  # (W, D) bool: window used in that DOF's equation (None: all)

    def kept(self) -> np.ndarray:
        return np.ones((self.windows.shape[0], len(self.dofs)), bool) if self.keep is None else self.keep

    @property
    def fitted_s(self) -> float:
        return float(np.sum(self.t[self.windows[:, 1]] - self.t[self.windows[:, 0]])) if self.windows.size else 0.0

    def excitation(self) -> dict[str, float]:
        """Standard deviations over the used windows: of each calibrated velocity and of the
        thrusters' generalised force on it (facts that explain identifiability)."""
        if not self.windows.size:
            return {}
        idx = np.unique(np.concatenate([np.arange(a, b + 1) for a, b in self.windows]))
        return {f"std_nu_{j}": float(np.std(self.nu[idx, j])) for j in self.dofs} | {
            "std_depth_m": float(np.std(self.eta[idx, 2]))}


def _samples(df, col):
    v = df[col].to_numpy(dtype=float)
    ok = np.isfinite(v)
    return df["t_s"].to_numpy(dtype=float)[ok], v[ok]


def _near(ts: np.ndarray, tg: np.ndarray, gap: float) -> np.ndarray:
    """True where the nearest sample time is within ``gap``."""
    i = np.clip(np.searchsorted(ts, tg), 1, ts.size - 1)
    d = np.minimum(np.abs(tg - ts[i - 1]), np.abs(ts[i] - tg))
    return d <= gap




def build_calib_data(frame, vp: VehicleParams, cfg: DataConfig, *, span_s: tuple[float, float] | None = None,
                     trace=None) -> CalibData:
    """The calibration's trajectory from a frame (module doc); ``trace`` an N-thruster EKF
    replay (:class:`~mares_logs.estimation.ekf_n.TraceN`) for the unmeasured u, v."""
    src = frame.meta.source_path or "frame"
    df = frame.data
    cols = [f"thrust_{n}_n" for n in vp.thruster_names]
    missing = [c for c in cols + ["depth_m"] if not frame.has(c)]
    if missing:
        raise MissingChannelError(f"{src}: calibrating {vp.name} needs column(s) {missing}, which the log lacks")
    modelled = set(vp.dof_indices)
    angles = [(c, i) for c, i in _ANGLES if frame.has(c)]
    dofs = tuple(sorted(({2} & modelled) | {i for _c, i in angles if i in modelled}))
    signals = {c: _samples(df, c) for c in ["depth_m", *[c for c, _ in angles], *cols]}
    t_lo = max(s[0][0] for s in signals.values())
    t_hi = min(s[0][-1] for s in signals.values())
    if span_s is not None:
        t_lo, t_hi = max(t_lo, span_s[0]), min(t_hi, span_s[1])
    if not t_hi - t_lo > cfg.window_s:
        raise AnalysisError(f"{src}: no stretch of {cfg.window_s:g} s where depth, attitude and every thruster "
                            "command are all logged (within the span asked for)")
    tg = np.arange(t_lo, t_hi + 1e-9, cfg.step_s)
    K = tg.size
    n_sg = max(5, int(round(cfg.smooth_s / cfg.step_s)) | 1)
    if n_sg >= K:
        raise AnalysisError(f"{src}: the span is shorter than the smoothing window ({cfg.smooth_s:g} s)")

    def smooth(x, deriv=0):
        return savgol_filter(x, n_sg, 2, deriv=deriv, delta=cfg.step_s, mode="interp")

    used = np.ones(K, bool)
    for ts, _v in signals.values():
        used &= _near(ts, tg, cfg.gap_s)
    eta, nu = np.zeros((K, 6)), np.zeros((K, 6))
    rates = np.zeros((K, 3))
    for c, i in angles:
        ts, v = signals[c]
        if c == "yaw_rad":
            v = np.unwrap(v)
        x = np.interp(tg, ts, v)
        eta[:, i] = smooth(x)
        rates[:, i - 3] = smooth(x, 1)
    sph, cph = np.sin(eta[:, 3]), np.cos(eta[:, 3])
    sth, cth = np.sin(eta[:, 4]), np.cos(eta[:, 4])
    dphi, dth, dpsi = rates.T
    nu[:, 3] = dphi - sth * dpsi  # (p, q, r) = T(Θ)⁻¹ Θ̇
    nu[:, 4] = cph * dth + sph * cth * dpsi
    nu[:, 5] = -sph * dth + cph * cth * dpsi
    notes: list[str] = []
    uv_from = "0 (not logged, not modelled)"
    if trace is not None and {"u_mps", "v_mps"} & set(trace.state_names):
        for name, i in (("u_mps", 0), ("v_mps", 1)):
            if name in trace.state_names:
                nu[:, i] = np.interp(tg, trace.t, trace.x[:, trace.state_names.index(name)])
        uv_from = "the EKF replay with the vehicle file (propagated from thrust and damping)"
    elif frame.has("surge_mps"):
        ts, v = _samples(df, "surge_mps")
        nu[:, 0] = np.interp(tg, ts, v)
        uv_from = "the logged surge speed (sway 0)"
    notes.append(f"surge/sway velocities from {uv_from}")
    xs, ys, zs = vp.sensors.depth_position_m
    ts, d = signals["depth_m"]
    dg = smooth(np.interp(tg, ts, d))
    z = dg + xs * sth - ys * cth * sph - zs * cth * cph  # origin depth (ekf_n.replay_n's x0)
    eta[:, 2] = z
    zdot = smooth(z, 1)
    nu[:, 2] = (zdot + sth * nu[:, 0] - cth * sph * nu[:, 1]) / np.maximum(cth * cph, 0.2)
    used &= z > cfg.min_depth_m
    half = n_sg // 2  # the filter's edges are extrapolations
    used[:half] = used[-half:] = False
    f = np.zeros((K, len(cols)))
    for j, (c, t) in enumerate(zip(cols, vp.thrusters)):
        ts, v = signals[c]
        held = np.interp(tg, ts, v)  # the logged value is the command at its time stamp
        tau = t.time_constant_s
        if tau > 0:
            e = np.exp(-cfg.step_s / tau)
            b, a = [0.0, 1.0 - e], [1.0, -e]
            held, _ = lfilter(b, a, held, zi=lfilter_zi(b, a) * held[0])
        f[:, j] = smooth(held)
    windows = _windows(used, max(2, int(round(cfg.window_s / cfg.step_s))))
    keep = np.ones((windows.shape[0], len(dofs)), bool)
    if 2 in dofs and windows.size:
        # heave's w carries sθ u and cθ sφ v, and u, v are only the EKF's propagation (never
        # measured): while rolled, v's error is w's (measured: a 0.15-rad roll step with the
        # sway estimate 0.06 m/s off biased the heave added mass by +60 %); those windows are
        # kept out of the heave equation
        # (roll only: the sway estimate is the poor one; u, from thrust and the surge damping, is
        # close, and a BlueROV2, whose pitch is not actuated, flies pitched)
        tilt = np.abs(eta[:, 3])
        wt = np.array([tilt[a:b + 1].max() for a, b in windows])
        keep[:, dofs.index(2)] = wt <= cfg.heave_max_roll_rad
        dropped = int((wt > cfg.heave_max_roll_rad).sum())
        if dropped:
            notes.append(f"{dropped} of {windows.shape[0]} windows rolled more than {cfg.heave_max_roll_rad:g} rad: "
                         "not used for heave")
    return CalibData(tg, eta, nu, f, used, windows, dofs, src, (float(tg[0]), float(tg[-1])), notes, keep)


def _windows(used: np.ndarray, n: int) -> np.ndarray:
    """Consecutive windows of n steps inside each run of used grid points (shared endpoints)."""
    out = []
    k, K = 0, used.size
    while k < K:
        if not used[k]:
            k += 1
            continue
        e = k
        while e + 1 < K and used[e + 1]:
            e += 1
        for a in range(k, e - n + 1, n):
            out.append((a, a + n))
        k = e + 1
    return np.array(out, dtype=np.int64).reshape(-1, 2)
