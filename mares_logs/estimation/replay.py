"""Offline replay of a frame through the augmented EKF (one compiled loop over the log).

How the frame is read (columns of :mod:`mares_logs.frame.columns`):

* measurements, used only at their own sample times (never resampled or filled):
  ``depth_m`` (sensor reading, modelled as z − x_s sin θ), ``pitch_rad``,
  ``pitch_rate_rad_s`` and, when present and ``use_heave``, ``heave_mps``;
* inputs, held between their samples (zero-order hold): ``thrust_stern_n``,
  ``thrust_bow_n`` (commanded forces) and the surge speed, ``surge_mps`` if the log has it,
  else ``surge_ref_mps``, else 0 with a warning in the trace.

The filter starts at the first row where both commands, a depth and a pitch sample have
been seen; its initial kinematic state comes from the latest samples at that row. Each
later row is one step: predict from the previous row's time with the previous row's held
inputs, then update with the measurements of this row.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .. import config as _config
from ..errors import AnalysisError, MissingChannelError
from ..vehicle import VehicleParams, VerticalModel
from . import _kernels_n as KN
from .config import AnalysisConfig, EkfConfig
from .ekf import MEASUREMENTS, AugmentedEKF
from .trace import Trace

REQUIRED = ("depth_m", "pitch_rad", "pitch_rate_rad_s", "thrust_stern_n", "thrust_bow_n")


def _source_name(frame) -> str:
    return frame.meta.source_path or "frame"


def check_channels(frame) -> None:
    """MissingChannelError naming the file and every missing required column."""
    missing = [c for c in REQUIRED if not frame.has(c)]
    if missing:
        raise MissingChannelError(
            f"{_source_name(frame)}: fault detection needs column(s) {missing} which the log does not "
            f"provide (present: {sorted(frame.columns_present())})")


def _held(df: pd.DataFrame, col: str) -> np.ndarray:
    return df[col].ffill().to_numpy(dtype=float)


def _last_at(values: np.ndarray, k: int) -> float:
    """Latest non-NaN sample at or before row k."""
    v = values[: k + 1]
    idx = np.flatnonzero(~np.isnan(v))
    return float(v[idx[-1]]) if idx.size else float("nan")


def replay(frame, vehicle: VehicleParams, cfg: EkfConfig | AnalysisConfig | None = None, *,
           progress=None, model: VerticalModel | None = None) -> Trace:
    """Run the filter over the frame; see the module docstring for how it is read."""
    if isinstance(cfg, AnalysisConfig):
        cfg = cfg.ekf
    cfg = cfg or EkfConfig()
    check_channels(frame)
    ekf = AugmentedEKF(vehicle, cfg, model=model)
    df = frame.data
    t_all = df["t_s"].to_numpy(dtype=float)
    warnings: list[str] = []

    cmd_s, cmd_b = _held(df, "thrust_stern_n"), _held(df, "thrust_bow_n")
    if frame.has("surge_mps"):
        u, surge_source = _held(df, "surge_mps"), "surge_mps"
    elif frame.has("surge_ref_mps"):
        u, surge_source = _held(df, "surge_ref_mps"), "surge_ref_mps"
        warnings.append("no surge_mps in the log: the surge reference surge_ref_mps is used as surge speed")
    else:
        u, surge_source = np.zeros(t_all.size), "zero"
        warnings.append("no surge speed in the log (surge_mps, surge_ref_mps): assumed 0 m/s (hovering)")
    Y = np.full((t_all.size, len(MEASUREMENTS)), np.nan)
    for i, name in enumerate(MEASUREMENTS):
        if name in df and (name != "heave_mps" or cfg.use_heave):
            Y[:, i] = df[name].to_numpy(dtype=float)

    seen = [np.flatnonzero(~np.isnan(a)) for a in (cmd_s, cmd_b, Y[:, 0], Y[:, 1])]
    k0 = int(max(s[0] for s in seen))
    u0 = np.flatnonzero(~np.isnan(u))
    if u0.size and u0[0] > k0:
        k0 = int(u0[0])
    u = np.where(np.isnan(u), 0.0, u)
    if k0 >= t_all.size - 1:
        raise AnalysisError(f"{_source_name(frame)}: no stretch where commands and measurements "
                            "are all present")
    if k0 > 0:
        warnings.append(f"filter starts at t = {t_all[k0]:.3f} s (row {k0}): first row with both thruster "
                        "commands, a depth and a pitch sample; earlier rows are not used")

    theta0 = _last_at(Y[:, 1], k0)
    q0 = _last_at(Y[:, 2], k0)
    w0 = _last_at(Y[:, 3], k0)
    z0 = _last_at(Y[:, 0], k0) + ekf.x_s * np.sin(theta0)
    ekf.reset(z=z0, theta=theta0, w=0.0 if np.isnan(w0) else w0, q=0.0 if np.isnan(q0) else q0,
              f_vert=(cmd_s[k0], cmd_b[k0]), t=t_all[k0])

    t = np.ascontiguousarray(t_all[k0:])
    n, N, m = ekf.n, t.size, len(MEASUREMENTS)
    X, PD = np.empty((N, n)), np.empty((N, n))
    PG = np.empty((N, 2, 2))
    INN, SV = np.empty((N, m)), np.empty((N, m))
    NIS, DOF = np.empty(N), np.empty(N, dtype=np.int64)
    if progress:
        progress(0, N)
    Yk = np.ascontiguousarray(Y[k0:])
    CMD = np.zeros((N, ekf.n_thr))
    CMD[:, ekf.i_stern], CMD[:, ekf.i_bow] = cmd_s[k0:], cmd_b[k0:]
    INP = np.zeros((N, 12))
    INP[:, 6] = u[k0:]
    KN.run_kernel(t, CMD, INP, Yk, ekf.R, ekf.qc, ekf.x, ekf.P, ekf.tau, ekf.max_step,
                  ekf.c, ekf.lag, X, PD, PG, INN, SV, NIS, DOF)
    if progress:
        progress(N, N)
    if not np.all(np.isfinite(X[-1])):
        bad = int(np.argmax(~np.all(np.isfinite(X), axis=1)))
        raise AnalysisError(f"{_source_name(frame)}: the EKF diverged at t = {t[bad]:.3f} s "
                            "(non-finite state); check the vehicle file and the thrust units")
    effective = {"ekf": _config.to_dict(cfg), "vehicle_source": vehicle.source,
                 "vehicle": _config.to_dict(vehicle), "depth_lever_arm_m": ekf.x_s,
                 "thruster_lag_s": float(ekf.tau[ekf.i_stern]), "R_diag": ekf.R.tolist(), "Q_spectral": ekf.qc.tolist()}
    counts = {"rows_in_frame": int(t_all.size), "rows_skipped_before_start": int(k0), "steps": int(N)}
    for i, name in enumerate(MEASUREMENTS):
        counts[f"updates_{name}"] = int(np.count_nonzero(~np.isnan(Yk[1:, i])))
    return Trace(
        t=t, state_names=ekf.names, x=X, p_diag=PD, p_gamma=PG, meas_names=MEASUREMENTS,
        innovation=INN, innovation_var=SV, nis=NIS, nis_dof=DOF,
        f_stern_cmd_n=cmd_s[k0:].copy(), f_bow_cmd_n=cmd_b[k0:].copy(), surge_mps=u[k0:].copy(),
        config=effective, config_hash=_config.config_hash(effective), source=_source_name(frame),
        surge_source=surge_source, warnings=warnings, counts=counts,
    )
