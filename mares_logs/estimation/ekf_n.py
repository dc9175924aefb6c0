"""EKF with one loss-of-effectiveness factor γ per thruster, for any thruster layout
(issue 13, item 1; docs/method.md and docs/model.md). The paper's filter (ekf.py, two
vertical thrusters, heave + pitch) is the special case N = 2; a test checks that both give
the same states on the MARES samples.

State (the vehicle file's modelled DOFs S, docs/model.md):

    s = [pose coordinates of S (z, φ, θ, ψ as modelled) ; ν_S ; γ_1..γ_M ; b_S]

γ_j is the fractional loss of monitored thruster j: its effective force is (1 − γ_j) f_j
(0 healthy, 1 dead, > 1 pushing the wrong way); the monitored thrusters are those with an
effect on a modelled DOF (the others cannot be seen: checks.unmonitored_thrusters). b_S is
an additive force/moment bias per modelled DOF (random walk; the bias states of the paper
filter generalised). Prediction with the reduced 6-DOF model, non-modelled velocities and
angles as held inputs (surge speed when logged, measured angles of non-modelled DOFs, else 0):

    ẋ_r = f_r(x_r, B diag(1 − γ) f + b, inputs),   γ̇ = w_γ,   ḃ = w_b

Measurements (slots present when the state has them and the frame has the column): depth at
the sensor position (z + e_zᵀ R(Θ) r_s: z − x_s sin θ for MARES), roll, pitch, yaw (innovation
wrapped), roll, pitch and yaw rates, heave speed (DVL). Multi-rate: each update uses what that row has.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .. import config as _config
from ..errors import AnalysisError, MissingChannelError
from ..vehicle import ReducedModel, SixDofModel, VehicleParams
from ..vehicle import _kernels6 as K6
from ..vehicle.checks import MIN_EFFECT
from ..vehicle.params import DOF_NAMES
from . import _kernels_n as KN
from .config import AnalysisConfig, EkfConfig

#: measurement slots in canonical order: (frame column, state name it observes, kind)
#: kind 0 = depth at the sensor, 1 = direct, 2 = direct angle (wrapped innovation)
SLOTS = (("depth_m", "z_m", 0), ("pitch_rad", "theta_rad", 2), ("pitch_rate_rad_s", "q_rad_s", 1),
         ("heave_mps", "w_mps", 1), ("roll_rad", "phi_rad", 2), ("yaw_rad", "psi_rad", 2),
         ("roll_rate_rad_s", "p_rad_s", 1), ("yaw_rate_rad_s", "r_rad_s", 1))
_ANGLE_INPUT = {"roll_rad": 3, "pitch_rad": 4, "yaw_rad": 5}  # η index a measured angle feeds


def monitored_thrusters(vp: VehicleParams, six: SixDofModel, S=None) -> tuple[int, ...]:
    S = list(vp.dof_indices) if S is None else list(S)
    return tuple(i for i in range(len(vp.thrusters)) if np.any(np.abs(six.B[S, i]) >= MIN_EFFECT))


@dataclass
class TraceN:
    """What the N-thruster EKF replay computed, one row per filter step."""

    t: np.ndarray
    state_names: tuple[str, ...]
    x: np.ndarray  # (T, n)
    p_diag: np.ndarray  # (T, n)
    p_gamma: np.ndarray  # (T, M, M) γ block of P
    thrusters: tuple[str, ...]  # monitored thrusters, order of γ
    meas_names: tuple[str, ...]
    innovation: np.ndarray  # (T, m)
    innovation_var: np.ndarray
    nis: np.ndarray
    nis_dof: np.ndarray
    f_cmd_n: np.ndarray  # (T, N_all) held commands, vehicle thruster order
    all_thrusters: tuple[str, ...]
    config: dict[str, Any] = field(default_factory=dict)
    config_hash: str = ""
    source: str = ""
    warnings: list[str] = field(default_factory=list)

    @property
    def gamma(self) -> np.ndarray:
        """(T, M) γ per monitored thruster."""
        i0 = self.state_names.index("gamma_" + self.thrusters[0])
        return self.x[:, i0:i0 + len(self.thrusters)]

    def command(self, name: str) -> np.ndarray:
        return self.f_cmd_n[:, self.all_thrusters.index(name)]

    def to_frame(self):
        """Flat table: t_s, states, var_<state>, P_gamma_<i>_<j> (i < j), innov_<meas>,
        innov_var_<meas>, nis, nis_dof, f_<thruster>_cmd_n."""
        import pandas as pd

        cols: dict[str, np.ndarray] = {"t_s": self.t}
        for i, n in enumerate(self.state_names):
            cols[n] = self.x[:, i]
        for i, n in enumerate(self.state_names):
            cols[f"var_{n}"] = self.p_diag[:, i]
        for a in range(len(self.thrusters)):
            for b in range(a + 1, len(self.thrusters)):
                cols[f"P_gamma_{self.thrusters[a]}_{self.thrusters[b]}"] = self.p_gamma[:, a, b]
        for i, n in enumerate(self.meas_names):
            cols[f"innov_{n}"] = self.innovation[:, i]
            cols[f"innov_var_{n}"] = self.innovation_var[:, i]
        cols["nis"] = self.nis
        cols["nis_dof"] = self.nis_dof.astype("int16")
        for i, n in enumerate(self.all_thrusters):
            cols[f"f_{n}_cmd_n"] = self.f_cmd_n[:, i]
        return pd.DataFrame(cols)

    def save(self, path, *, protect=()) -> Path:
        """Write the trace as Parquet (names, configuration and warnings in the metadata);
        atomic, never onto the log it was computed from (or a ``protect`` path)."""
        import json

        import pyarrow as pa

        from ..outputs import atomic_path
        from ..parquet_meta import write_table

        path = Path(path)
        table = pa.Table.from_pandas(self.to_frame(), preserve_index=False)
        info = {"kind": "n-thruster", "state_names": list(self.state_names), "thrusters": list(self.thrusters),
                "all_thrusters": list(self.all_thrusters), "meas_names": list(self.meas_names),
                "config": self.config, "config_hash": self.config_hash, "source": self.source,
                "warnings": self.warnings}
        meta = {**(table.schema.metadata or {}), b"mares_logs.trace": json.dumps(info, default=str).encode()}
        with atomic_path(path, protect=[self.source, *protect], what="trace") as tmp:
            write_table(table.replace_schema_metadata(meta), tmp)
        return path


class GeneralEKF:
    """The filter's constant parts for one vehicle file and configuration."""

    def __init__(self, vehicle: VehicleParams, cfg: EkfConfig | None = None, *, six: SixDofModel | None = None,
                 dofs=None):
        """``six``: the 6-DOF model to use (default: from the vehicle file; tests pass a wrong one);
        ``dofs``: modelled DOFs (default: the vehicle file's)."""
        self.cfg = cfg = cfg or EkfConfig()
        self.vehicle = vehicle
        self.six = six or SixDofModel.from_params(vehicle)
        self.red = ReducedModel.from_model(self.six, dofs)
        self.gidx = monitored_thrusters(vehicle, self.six, self.red.dofs)
        if not self.gidx:
            raise AnalysisError(f"{vehicle.source or vehicle.name}: no thruster acts on the modelled DOFs "
                                f"{list(vehicle.dofs)}")
        self.thrusters = tuple(vehicle.thruster_names[i] for i in self.gidx)
        k = self.red.dofs.size
        self.nb = k if cfg.use_bias_states else 0
        self.nr = self.red.n
        self.names = (self.red.state_names + tuple("gamma_" + n for n in self.thrusters)
                      + tuple("bias_" + DOF_NAMES[int(i)] for i in self.red.dofs)[: self.nb])
        self.n = len(self.names)
        self.P6, self.R6 = K6.pack(self.six), K6.pack_reduced(self.red)
        self.tau = np.array([t.time_constant_s if cfg.thruster_lag else 0.0 for t in vehicle.thrusters])
        s = vehicle.sensors
        self.sensor = np.array(s.depth_position_m, dtype=float)
        if cfg.depth_lever_arm_m is not None:
            self.sensor[0] = cfg.depth_lever_arm_m

    # -- noise -------------------------------------------------------------------------------
    def _per_state(self, pose_val, lin_vel, ang_vel, gamma, bias_force, bias_moment, z_val=None):
        out = []
        for name in self.names:
            if name == "z_m":
                out.append(z_val if z_val is not None else pose_val)
            elif name in ("phi_rad", "theta_rad", "psi_rad"):
                out.append(pose_val)
            elif name in ("u_mps", "v_mps", "w_mps"):
                out.append(lin_vel)
            elif name.endswith("_rad_s"):
                out.append(ang_vel)
            elif name.startswith("gamma_"):
                out.append(gamma)
            else:
                dof = DOF_NAMES.index(name[len("bias_"):])
                out.append(bias_force if dof < 3 else bias_moment)
        return np.array(out, dtype=float)

    def process_noise(self) -> np.ndarray:
        c = self.cfg
        return self._per_state(c.q_theta_rad2_s, c.q_w_m2_s3, c.q_q_rad2_s3, c.q_gamma_1_s, c.q_bias_heave_n2_s,
                               c.q_bias_pitch_n2m2_s, z_val=c.q_z_m2_s)

    def initial_covariance(self) -> np.ndarray:
        c = self.cfg
        sd = self._per_state(c.p0_theta_rad, c.p0_w_mps, c.p0_q_rad_s, c.p0_gamma, c.p0_bias_heave_n,
                             c.p0_bias_pitch_nm, z_val=c.p0_z_m)
        return np.diag(sd ** 2)

    def slots(self, available) -> list[tuple[str, int, int, float]]:
        """Active measurement slots: (column, kind, state index, σ)."""
        c, s = self.cfg, self.vehicle.sensors
        sig = {"depth_m": c.depth_sigma_m or s.depth_sigma_m, "pitch_rad": c.pitch_sigma_rad or s.pitch_sigma_rad,
               "pitch_rate_rad_s": c.pitch_rate_sigma_rad_s or s.pitch_rate_sigma_rad_s,
               "heave_mps": c.heave_sigma_mps, "roll_rad": s.roll_sigma_rad or s.pitch_sigma_rad,
               "yaw_rad": s.yaw_sigma_rad or s.pitch_sigma_rad,
               # body rates from the same gyro as the pitch rate
               "roll_rate_rad_s": c.pitch_rate_sigma_rad_s or s.pitch_rate_sigma_rad_s,
               "yaw_rate_rad_s": c.pitch_rate_sigma_rad_s or s.pitch_rate_sigma_rad_s}
        out = []
        for col, state, kind in SLOTS:
            if col in ("roll_rate_rad_s", "yaw_rate_rad_s") and not c.roll_yaw_rates:
                continue  # EkfConfig.roll_yaw_rates: why off by default
            if state in self.names and col in available and (col != "heave_mps" or c.use_heave):
                out.append((col, kind, self.names.index(state), float(sig[col])))
        return out

    def pack(self, slots) -> tuple:
        ang = np.array([self.names.index(a) if a in self.names else -1 for a in ("phi_rad", "theta_rad")],
                       dtype=np.int64)
        return (self.P6, self.R6, np.array(self.gidx, dtype=np.int64),
                np.ascontiguousarray(K6.input_matrix(self.P6, self.R6)),
                np.array([self.nr, len(self.gidx), self.nb, len(self.vehicle.thrusters)], dtype=np.int64),
                self.sensor, np.array([s[1] for s in slots], dtype=np.int64),
                np.array([s[2] for s in slots], dtype=np.int64), ang)


def _held(df, col: str) -> np.ndarray:
    return df[col].ffill().to_numpy(dtype=float)


def _last(v: np.ndarray, k: int) -> float:
    idx = np.flatnonzero(~np.isnan(v[: k + 1]))
    return float(v[idx[-1]]) if idx.size else float("nan")


def replay_n(frame, vehicle: VehicleParams, cfg: EkfConfig | AnalysisConfig | None = None) -> TraceN:
    """Run the N-thruster filter over a frame: thruster commands ``thrust_<name>_n`` of every
    thruster in the vehicle file (held between samples), measurements at their own times."""
    if isinstance(cfg, AnalysisConfig):
        cfg = cfg.ekf
    ekf = GeneralEKF(vehicle, cfg)
    src = frame.meta.source_path or "frame"
    df = frame.data
    cols = [f"thrust_{n}_n" for n in vehicle.thruster_names]
    missing = [c for c in cols + ["depth_m"] if not frame.has(c)]
    if missing:
        raise MissingChannelError(f"{src}: the {vehicle.name} model needs column(s) {missing} which the log "
                                  f"does not provide")
    t_all = df["t_s"].to_numpy(dtype=float)
    CMD = np.column_stack([_held(df, c) for c in cols])
    warnings: list[str] = []
    INP = np.zeros((t_all.size, 12))
    surge = None
    for col in ("surge_mps", "surge_ref_mps"):
        if frame.has(col) and 0 not in ekf.red.dofs:
            surge = _held(df, col)
            if col != "surge_mps":
                warnings.append(f"no surge_mps in the log: {col} is used as surge speed")
            break
    if surge is None and 0 not in ekf.red.dofs:
        warnings.append("no surge speed in the log (surge_mps, surge_ref_mps): assumed 0 m/s")
    for col, i in (_ANGLE_INPUT.items() if ekf.cfg.measured_angle_inputs else ()):  # see EkfConfig
        if frame.has(col) and i not in ekf.red.pose:
            INP[:, i] = np.nan_to_num(_held(df, col))
    slots = ekf.slots([c for c in df.columns if df[c].notna().any()])
    Y = np.column_stack([df[s[0]].to_numpy(dtype=float) for s in slots])
    # start where every monitored thruster's command, the depth and the modelled angles have been seen
    need = [CMD[:, j] for j in ekf.gidx] + [Y[:, i] for i, sl in enumerate(slots) if sl[1] != 1]
    seen = [np.flatnonzero(~np.isnan(v)) for v in need]
    if any(s.size == 0 for s in seen):
        raise AnalysisError(f"{src}: a thruster command, the depth or a modelled angle is never logged")
    k0 = int(max(s[0] for s in seen))
    if surge is not None:
        u0 = np.flatnonzero(~np.isnan(surge))
        if u0.size and u0[0] > k0:
            k0 = int(u0[0])
        INP[:, 6] = np.nan_to_num(surge)
    CMD = np.nan_to_num(CMD)  # a thruster never commanded before k0 (unmonitored) pushes 0 N
    if k0 >= t_all.size - 1:
        raise AnalysisError(f"{src}: no stretch where all commands and the depth are present")
    x0 = np.zeros(ekf.n)
    for col, _kind, idx, _sig in slots:
        v = _last(df[col].to_numpy(dtype=float), k0)
        if np.isfinite(v) and col != "depth_m":
            x0[idx] = v
    z_read = _last(Y[:, 0], k0)
    th = x0[ekf.names.index("theta_rad")] if "theta_rad" in ekf.names else INP[k0, 4]
    ph = x0[ekf.names.index("phi_rad")] if "phi_rad" in ekf.names else INP[k0, 3]
    xs, ys, zs = ekf.sensor
    x0[ekf.names.index("z_m")] = z_read + xs * np.sin(th) - ys * np.cos(th) * np.sin(ph) - zs * np.cos(th) * np.cos(ph)
    c = ekf.pack(slots)
    R = np.array([s[3] for s in slots]) ** 2
    qc = ekf.process_noise()
    t = np.ascontiguousarray(t_all[k0:])
    T, n, m, M = t.size, ekf.n, len(slots), len(ekf.gidx)
    X, PD, PG = np.empty((T, n)), np.empty((T, n)), np.empty((T, M, M))
    INN, SV, NIS, DOF = np.empty((T, m)), np.empty((T, m)), np.empty(T), np.empty(T, dtype=np.int64)
    CMDk, INPk = np.ascontiguousarray(CMD[k0:]), np.ascontiguousarray(INP[k0:])
    KN.run_kernel(t, CMDk, INPk, np.ascontiguousarray(Y[k0:]), R, qc, x0, ekf.initial_covariance(), ekf.tau,
                  float(ekf.cfg.max_step_s), c, CMDk[0].copy(), X, PD, PG, INN, SV, NIS, DOF)
    finite = np.all(np.isfinite(X), axis=1) & np.all(np.isfinite(PD), axis=1)
    if not finite.all():
        bad = int(np.argmax(~finite))
        if t[bad] - t[0] < 10.0:
            raise AnalysisError(f"{src}: the EKF diverged at t = {t[bad]:.3f} s (non-finite state)")
        # a vehicle that tumbles (a reversed thruster, say) leaves the model's domain: judge what came
        # before, and say where the analysis stopped
        warnings.append(f"the EKF diverged at t = {t[bad]:.2f} s (non-finite state; the vehicle left the "
                        f"model's domain): the {t[-1] - t[bad]:.0f} s after it are not analysed")
        t, X, PD, PG, INN, SV, NIS, DOF, CMDk = (a[:bad] for a in (t, X, PD, PG, INN, SV, NIS, DOF, CMDk))
    effective = {"ekf": _config.to_dict(ekf.cfg), "vehicle": _config.to_dict(vehicle), "R_diag": R.tolist(),
                 "Q_spectral": qc.tolist(), "slots": [s[0] for s in slots]}
    return TraceN(t=t, state_names=ekf.names, x=X, p_diag=PD, p_gamma=PG, thrusters=ekf.thrusters,
                  meas_names=tuple(s[0] for s in slots), innovation=INN, innovation_var=SV, nis=NIS, nis_dof=DOF,
                  f_cmd_n=CMDk.copy(), all_thrusters=vehicle.thruster_names, config=effective,
                  config_hash=_config.config_hash(effective), source=src, warnings=warnings)
