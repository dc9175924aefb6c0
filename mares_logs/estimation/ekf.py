"""Augmented-state EKF with loss-of-effectiveness factors (docs/method.md; paper section III).

State (eq. 5, plus the optional bias states of docs/method.md §2.5, the remedy for model errors):

    s = [z, θ, w, q, γ_s, γ_b (, b_Z, b_M)]
        z [m, + down], θ [rad, + nose up], w [m/s, + down], q [rad/s],
        γ_i fractional loss: effective force (1 − γ_i) f_i,cmd (0 healthy, 1 dead, > 1 reversed),
        b_Z additive heave-force bias [N], b_M additive pitch-moment bias [N·m].

Prediction (eqs. 6–8), with the surge speed u an input (u̇ = 0):

    ż = −u sin θ + w cos θ,  θ̇ = q                                     (eq. 13)
    [ẇ, q̇] = M_wq⁻¹ ( r(θ, w, q, u) + P_v diag(1 − γ) f + [b_Z, b_M] )  (heave/pitch rows of eq. 3)
    γ̇ = w_γ,  ḃ = w_b                                                  (random walks)

with r the heave/pitch rows of −C(ν)ν − D(ν)ν − g(θ) and P_v the vertical-thruster block of
the allocation P. This filter IS the N-thruster filter of :mod:`.ekf_n` on the paper's case:
the vehicle's 6-DOF model (the one of the :class:`~mares_logs.vehicle.VerticalModel` given)
reduced to heave + pitch, roll taken as 0, one γ for each of the stern and bow thrusters, the
same compiled kernels (:mod:`._kernels_n`); tests/test_estimation_ekf_n.py holds states the
former hand-written heave/pitch filter computed and checks they do not move. The
state is propagated with RK4; F_k = I + A dt + A² dt²/2 with A = ∂ṡ/∂s at the prior;
P ← F P Fᵀ + Q dt with Q the diagonal spectral densities of the config.

Inputs: the recorded commands f_stern, f_bow [N] and the surge speed are held between their
samples (zero-order hold) and, when ``thruster_lag`` is on, passed through the vehicle's
first-order thruster lag (exact exponential response within a step).

Update (eqs. 9–11): measurements y = [depth reading, θ, q (, w)] with h(s) = [z − x_s sin θ,
θ, q (, w)], x_s the depth sensor lever arm. Multi-rate: the filter predicts to each sample
time and updates only with the measurements present there (partial H); nothing is resampled.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace

import numpy as np

from ..vehicle import VehicleParams, VerticalModel
from . import _kernels_n as KN
from .config import EkfConfig
from .ekf_n import GeneralEKF

BASE_STATES = ("z_m", "theta_rad", "w_mps", "q_rad_s", "gamma_stern", "gamma_bow")
BIAS_STATES = ("bias_heave_n", "bias_pitch_nm")
MEASUREMENTS = ("depth_m", "pitch_rad", "pitch_rate_rad_s", "heave_mps")
"""Measurement slots, in the order of the kernels; the names are the frame columns."""
I_GAMMA_S, I_GAMMA_B = 4, 5


def state_names(cfg: EkfConfig) -> tuple[str, ...]:
    return BASE_STATES + (BIAS_STATES if cfg.use_bias_states else ())


def lever_arm_m(cfg: EkfConfig, vp: VehicleParams) -> float:
    """Depth sensor position forward of the CB [m]: the config's, else the vehicle file's."""
    return float(cfg.depth_lever_arm_m if cfg.depth_lever_arm_m is not None else vp.sensors.depth_x_m)


@dataclass(frozen=True)
class UpdateResult:
    """What one update did: joint innovations y − h(s⁻) and diag(S) per slot (NaN = absent),
    NIS = νᵀ S⁻¹ ν and its degrees of freedom (number of measurements used)."""

    innovation: np.ndarray
    innovation_var: np.ndarray
    nis: float
    dof: int


class AugmentedEKF:
    """Causal, incremental form of the filter (usable inside a closed-loop simulator).

    >>> ekf = AugmentedEKF(vehicle_params, cfg)              # doctest: +SKIP
    >>> ekf.reset(z=0.5, theta=0.0)                          # doctest: +SKIP
    >>> ekf.predict(0.02, [f_stern, f_bow], u=0.8)           # doctest: +SKIP
    >>> ekf.update(t, {"pitch_rad": th, "pitch_rate_rad_s": q})  # doctest: +SKIP
    >>> ekf.gamma, ekf.P_gamma                               # doctest: +SKIP

    ``model`` overrides the :class:`VerticalModel` derived from the vehicle (e.g. a
    deliberately wrong model in tests). ``cfg=None`` uses the :class:`EkfConfig` defaults.
    """

    def __init__(self, vehicle: VehicleParams, cfg: EkfConfig | None = None, *,
                 model: VerticalModel | None = None):
        self.cfg = cfg or EkfConfig()
        self.vehicle = vehicle
        self.model = model or VerticalModel.from_params(vehicle)
        self.names = state_names(self.cfg)
        self.n = len(self.names)
        self.x_s = lever_arm_m(self.cfg, vehicle)
        # the paper's filter is the N-thruster filter (ekf_n) on heave + pitch with roll taken
        # as 0; the four measurement slots always exist (NaN = absent)
        gcfg = replace(self.cfg, measured_angle_inputs=False, depth_lever_arm_m=self.x_s, use_heave=True)
        self.general = g = GeneralEKF(vehicle, gcfg, six=self.model.six, dofs=("heave", "pitch"))
        if g.thrusters != ("stern", "bow"):
            raise ValueError(f"{vehicle.name}: the paper's filter needs exactly the stern and bow thrusters "
                             f"acting on heave/pitch, has {list(g.thrusters)}")
        slots = g.slots(MEASUREMENTS)
        assert tuple(sl[0] for sl in slots) == MEASUREMENTS
        self.c = g.pack(slots)
        self.qc = g.process_noise()
        self.R = np.array([sl[3] for sl in slots]) ** 2
        self.P0 = g.initial_covariance()
        self.tau = g.tau
        self.i_stern, self.i_bow = vehicle.thruster_names.index("stern"), vehicle.thruster_names.index("bow")
        self.n_thr = len(vehicle.thrusters)
        self.use_heave = self.cfg.use_heave
        self.max_step = float(self.cfg.max_step_s)
        self.t = 0.0
        self._inn = np.empty(len(MEASUREMENTS))  # reused output buffers of update()
        self._sv = np.empty(len(MEASUREMENTS))
        self._cmd = np.zeros(self.n_thr)
        self._inp = np.zeros(12)
        self._work = np.empty(KN.WORK + self.n_thr)
        self.reset()

    def thruster_vector(self, f_vert) -> np.ndarray:
        """[f_stern, f_bow] as forces in the vehicle's thruster order (others 0)."""
        out = np.zeros(self.n_thr)
        out[self.i_stern], out[self.i_bow] = float(f_vert[0]), float(f_vert[1])
        return out

    def reset(self, z: float = 0.0, theta: float = 0.0, w: float = 0.0, q: float = 0.0,
              f_vert: tuple[float, float] = (0.0, 0.0), t: float = 0.0) -> None:
        """Start again from the given kinematic state, γ = 0, b = 0, the config's initial P,
        and thruster lag states at ``f_vert`` [N]."""
        self.x = np.zeros(self.n)
        self.x[:4] = (z, theta, w, q)
        self.P = self.P0.copy()
        self.lag = self.thruster_vector(f_vert)
        self.t = float(t)

    # -- the two steps ------------------------------------------------------------------
    def predict(self, dt: float, f_vert_cmd, u: float) -> None:
        """Predict dt seconds ahead with commands f_vert_cmd = [f_stern, f_bow] [N] and surge
        speed u [m/s] held over the interval (sub-stepped to ``max_step_s``)."""
        if not dt >= 0:
            raise ValueError(f"dt must be >= 0, got {dt}")
        cmd = self._cmd
        cmd[self.i_stern], cmd[self.i_bow] = float(f_vert_cmd[0]), float(f_vert_cmd[1])
        self._inp[6] = float(u)
        KN.predict_span(self.x, self.P, cmd, self.lag, self.tau, self._inp, float(dt), self.max_step, self.c,
                        self.qc, self._work)
        self.t += float(dt)

    def update(self, t: float, y_partial) -> UpdateResult:
        """Update with the measurements present at time t [s]: a mapping from measurement
        names (:data:`MEASUREMENTS`) to values, or a length-4 array with NaN for absent."""
        y = self._measurement_vector(y_partial)
        inn, sv = self._inn, self._sv
        nis, dof = KN.update_step(self.x, self.P, y, self.R, self._inp, self.c, inn, sv)
        self.t = float(t)
        return UpdateResult(inn.copy(), sv.copy(), nis, dof)

    def _measurement_vector(self, y_partial) -> np.ndarray:
        if isinstance(y_partial, np.ndarray) and y_partial.shape == (4,) and y_partial.dtype == np.float64:
            if self.use_heave:
                return y_partial  # fast path: the kernels only read it
            y_partial = y_partial.copy()
            y_partial[3] = np.nan
            return y_partial
        y = np.full(len(MEASUREMENTS), np.nan)
        if isinstance(y_partial, Mapping):
            unknown = set(y_partial) - set(MEASUREMENTS)
            if unknown:
                raise KeyError(f"unknown measurement(s) {sorted(unknown)}; known: {list(MEASUREMENTS)}")
            for i, name in enumerate(MEASUREMENTS):
                v = y_partial.get(name)
                if v is not None:
                    y[i] = float(v)
        else:
            arr = np.asarray(y_partial, dtype=float).ravel()
            y[: arr.size] = arr
        if not self.use_heave:
            y[3] = np.nan
        return y

    # -- read-outs ------------------------------------------------------------------------
    @property
    def state(self) -> dict[str, float]:
        return {k: float(v) for k, v in zip(self.names, self.x)}

    @property
    def gamma(self) -> np.ndarray:
        """[γ_s, γ_b]."""
        return self.x[[I_GAMMA_S, I_GAMMA_B]].copy()

    @property
    def P_gamma(self) -> np.ndarray:
        """The 2×2 γ block of P."""
        return self.P[4:6, 4:6].copy()

    @property
    def delta(self) -> float:
        """Fault measure δ of eq. 12 at the current step (f_λ = √)."""
        from .measures import fault_measure

        return float(fault_measure(self.x[4], self.x[5], self.P[4:6, 4:6]))


def run_ekf(frame, vehicle: VehicleParams, cfg=None, progress=None, *, model: VerticalModel | None = None):
    """Offline replay of a whole :class:`~mares_logs.frame.Frame` -> :class:`Trace`.

    ``cfg``: an :class:`EkfConfig` or a whole :class:`AnalysisConfig` (its ``ekf`` table);
    None = defaults. ``progress``: optional callable ``progress(done, total)`` (the replay is
    one compiled loop, so it is called at the start and the end only). See
    :func:`mares_logs.estimation.replay.replay` for how the frame is read.
    """
    from .replay import replay

    return replay(frame, vehicle, cfg, progress=progress, model=model)


def is_spd(P: np.ndarray) -> bool:
    """True if P is symmetric and positive definite (Cholesky succeeds)."""
    if not np.allclose(P, P.T, rtol=0, atol=1e-12 * max(1.0, float(np.abs(P).max()))):
        return False
    try:
        np.linalg.cholesky(P)
    except np.linalg.LinAlgError:
        return False
    return True

