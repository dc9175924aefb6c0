"""Configuration of the one-thruster controllers (``mares_logs/data/controller_degraded.toml``)
and the bounds the paper states, checked when the configuration loads (paper section IV.A,
docs/method.md "Control").

Bounds (μ = b/atanh(ε), u = the mode's required surge speed, |ż_d| ≤ ż_max):

* eq. 18/20: the arcsin argument −(1/u)(ż_d − K_z tanh(·)) lies in [−1, 1] for every
  tanh value iff K_z + |ż_d| ≤ u. The paper writes K_z ≤ u + ż_d; we take it at the worst
  sign of ż_d: K_z ≤ u − ż_max.
* practical stability (eq. 19): K_z > w_max/ε, so that V̇₁ < 0 outside the boundary layer
  |e_z| > b (there K_z |tanh| > K_z ε > w_max).
* conditional integrator: |σ| ≤ μ/k_σ must exceed μ·atanh(w_max/K_z) (paper, after eq. 20),
  i.e. w_max < tanh(1/k_σ)·K_z (docs/method.md's form).

The sigmoid φ of eq. 17 is tanh (the paper's choice, ς = 2) or, as an option, the saturated
linear function of Singh & Khalil's original conditional integrator, sat(x) = clip(x, −1, 1).
With tanh and k_σ = 1 the equilibrium keeps a residual e_z* = s* − μ tanh(s*/μ) (a few cm,
docs/method.md); with sat it is exactly 0 inside the layer. The bounds above are written with φ
in place of tanh (for sat: K_z > w_max/φ(b/μ), w_max < φ(1/k_σ)·K_z).
* eq. 26 divides by S_q M⁻¹ P_vi: its magnitude must exceed ``effectiveness_min``
  (needs the vehicle; :func:`check_effectiveness`).

Every violation is a :class:`~mares_logs.errors.ConfigError` naming the file, the bound and
the numbers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from .. import config
from ..errors import ConfigError
from ..vehicle.dynamics import BOW, STERN, VerticalModel

DEFAULT_DEGRADED_FILE = "controller_degraded.toml"

#: The degraded modes and the thruster each one keeps (an index into f = [port, stbd, stern, bow]).
#: Data, read once when a controller is built: the hot path never looks at a name.
THRUSTER_OF_MODE = {"bow_only": BOW, "stern_only": STERN}
#: The mode to switch to when a thruster is found faulty (faulty stern -> bow only, ...).
MODE_FOR_FAULTY = {"stern": "bow_only", "bow": "stern_only"}


def _sat(x: float) -> float:
    return -1.0 if x < -1.0 else (1.0 if x > 1.0 else x)


def _dsat(x: float) -> float:
    return 1.0 if -1.0 < x < 1.0 else 0.0


def _dtanh(x: float) -> float:
    t = math.tanh(x)
    return 1.0 - t * t


#: φ of eq. 17 and its derivative φ′, by name (resolved by the config, never per thruster).
SIGMOIDS = {"tanh": (math.tanh, _dtanh), "sat": (_sat, _dsat)}
#: limits of the arcsin argument of eq. 20 (control/degraded.py: clip_argument)
CLIPS = ("smooth", "hard")


@dataclass(frozen=True)
class DegradedGains:
    """Gains of eqs. 20, 23, 26 and the guards (units in the names; see the TOML file)."""

    epsilon: float = 0.9
    sigmoid: str = "tanh"
    boundary_m: float = 1.0
    k_z_m_s: float = 0.4
    k_sigma_per_s: float = 1.0
    integrator: bool = True
    w_max_mps: float = 0.2
    depth_rate_max_m_s: float = 0.1
    k_theta_per_s: float = 1.2
    k_q_per_s: float = 2.0
    theta_max_rad: float = 0.35
    u_min_mps: float = 0.3
    theta_ddot_filter_s: float = 0.5
    use_heave_estimate: bool = True
    effectiveness_min: float = 1e-3
    k_u_per_s: float = 0.5
    depth_filter_alpha: float = 0.3
    depth_filter_beta: float = 0.03
    use_measured_w: bool = True
    correct_depth_lever_arm: bool = False
    clip: str = "smooth"  # "smooth" (C¹, bumpless release) or "hard" (the former clip)
    clip_knee: float = 0.8  # smooth clip: identity up to this fraction of sin θ_max
    anti_windup: bool = True  # hold σ while the argument is limited and σ̇ pushes further in
    reference_governor: bool = True  # z_d shaped to |ż| ≤ depth_rate_max_m_s, |z̈| ≤ depth_acc_max_m_s2
    depth_acc_max_m_s2: float = 0.05

    def __post_init__(self):
        if not 0 < self.epsilon < 1:
            raise ValueError(f"epsilon must be in (0, 1), is {self.epsilon}")
        if self.sigmoid not in SIGMOIDS:
            raise ValueError(f"sigmoid must be one of {sorted(SIGMOIDS)}, is {self.sigmoid!r}")
        for n in ("boundary_m", "k_z_m_s", "k_sigma_per_s", "k_theta_per_s", "k_q_per_s", "u_min_mps",
                  "theta_ddot_filter_s", "effectiveness_min", "k_u_per_s", "depth_acc_max_m_s2"):
            if not getattr(self, n) > 0:
                raise ValueError(f"{n} must be > 0, is {getattr(self, n)}")
        for n in ("w_max_mps", "depth_rate_max_m_s"):
            if not getattr(self, n) >= 0:
                raise ValueError(f"{n} must be >= 0, is {getattr(self, n)}")
        if self.clip not in CLIPS:
            raise ValueError(f"clip must be one of {list(CLIPS)}, is {self.clip!r}")
        if not 0 < self.clip_knee < 1:
            raise ValueError(f"clip_knee must be in (0, 1), is {self.clip_knee}")
        if not 0 < self.theta_max_rad < math.pi / 2:
            raise ValueError(f"theta_max_rad must be in (0, π/2), is {self.theta_max_rad}")

    @property
    def mu_m(self) -> float:
        """μ = b/atanh(ε) [m] (the paper's μ = 1/atanh(ε) with its hidden unit b = 1 m)."""
        return self.boundary_m / math.atanh(self.epsilon)


@dataclass(frozen=True)
class ModeSettings:
    required_surge_mps: float = 0.8  # the mission's surge reference is raised to this in the mode
    heave_filter_s: float = 0.0  # low-pass time constant of ŵ in θ̇_d [s] (0 = none)

    def __post_init__(self):
        if not self.heave_filter_s >= 0:
            raise ValueError(f"heave_filter_s must be >= 0, is {self.heave_filter_s}")
        if not self.required_surge_mps > 0:
            raise ValueError(f"required_surge_mps must be > 0 (depth is controlled through pitch), "
                             f"is {self.required_surge_mps}")


@dataclass(frozen=True)
class SupervisorSettings:
    """When the in-loop supervisor (control/reconfigure.py) acts on a decision (``[supervisor]``)."""

    confirm_s: float = 2.0  # trailing window of evidence a switch needs [s]
    wave_confirm_s: float = 2.0  # ... when a step of it was wave-affected [s]
    min_evidence_fraction: float = 0.5  # share of the window decidable with δ > δ_thr
    min_agreement: float = 0.8  # share of that evidence pointing at the same thruster
    min_switch_gamma: float = 0.5  # the identified thruster's γ 95 % lower bound must reach this
    shown_faulty_gamma: float = 0.7  # a switched-off thruster counts as shown faulty at this bound (no waves)
    lost_depth_error_m: float = 1.0  # one-thruster mode: a second fault also needs |depth − z_d| above this
    lost_depth_s: float = 3.0  # ... for this long [s]

    def __post_init__(self):
        if not self.lost_depth_error_m > 0:
            raise ValueError(f"lost_depth_error_m must be > 0, is {self.lost_depth_error_m}")
        for n in ("confirm_s", "wave_confirm_s", "lost_depth_s"):
            if not getattr(self, n) >= 0:
                raise ValueError(f"{n} must be >= 0, is {getattr(self, n)}")
        for n in ("min_evidence_fraction", "min_agreement"):
            if not 0 <= getattr(self, n) <= 1:
                raise ValueError(f"{n} must be in [0, 1], is {getattr(self, n)}")
        if self.wave_confirm_s < self.confirm_s:
            raise ValueError(f"wave_confirm_s = {self.wave_confirm_s:g} must be >= confirm_s = {self.confirm_s:g}")


@dataclass(frozen=True)
class DegradedConfig:
    gains: DegradedGains = field(default_factory=DegradedGains)
    supervisor: SupervisorSettings = field(default_factory=SupervisorSettings)
    bow_only: ModeSettings = field(default_factory=ModeSettings)
    stern_only: ModeSettings = field(default_factory=ModeSettings)
    source: str = ""

    def mode(self, name: str) -> ModeSettings:
        return {"bow_only": self.bow_only, "stern_only": self.stern_only}[name]


def bound_violations(g: DegradedGains, u_mps: float) -> list[str]:
    """The paper's bounds violated by gains ``g`` at surge speed ``u_mps`` (empty = all hold)."""
    out = []
    phi = SIGMOIDS[g.sigmoid][0]
    eps = phi(g.boundary_m / g.mu_m)  # = ε for tanh
    lo = g.w_max_mps / eps
    hi = u_mps - g.depth_rate_max_m_s
    if not g.k_z_m_s > lo:
        out.append(f"K_z = {g.k_z_m_s:g} m/s must exceed w_max/ε = {g.w_max_mps:g}/{eps:g} "
                   f"= {lo:.4g} m/s (practical stability, eq. 19)")
    if not g.k_z_m_s <= hi:
        out.append(f"K_z = {g.k_z_m_s:g} m/s must be <= u − |ż_d|max = {u_mps:g} − "
                   f"{g.depth_rate_max_m_s:g} = {hi:.4g} m/s (arcsin argument in [−1, 1], eq. 18)")
    if g.integrator:
        cap = phi(1.0 / g.k_sigma_per_s) * g.k_z_m_s
        if not g.w_max_mps < cap:
            out.append(f"w_max = {g.w_max_mps:g} m/s must be < tanh(1/k_σ)·K_z = tanh(1/{g.k_sigma_per_s:g})"
                       f"·{g.k_z_m_s:g} = {cap:.4g} m/s (the conditional integrator |σ| ≤ μ/k_σ "
                       f"cannot absorb w_max otherwise)")
    return out


def check_effectiveness(model: VerticalModel, thruster: int, g: DegradedGains, where: str = "") -> float:
    """S_q M⁻¹ P_vi of thruster index ``thruster`` [rad/s² per N]; ConfigError if near zero."""
    b = float((model.M_inv @ model.P)[2, thruster])
    if not abs(b) > g.effectiveness_min:
        raise ConfigError(f"{where or 'vehicle'}: S_q M⁻¹ P_vi = {b:.3g} rad/s²/N for thruster column "
                          f"{thruster} is below effectiveness_min = {g.effectiveness_min:g}: that "
                          f"thruster cannot steer pitch (eq. 26 would divide by ~0)")
    return b


def check_config(cfg: DegradedConfig, model: VerticalModel | None = None) -> None:
    """Raise ConfigError (one line, naming the file) if a bound of the paper is violated."""
    where = cfg.source or "degraded controller config"
    for mode in THRUSTER_OF_MODE:
        bad = bound_violations(cfg.gains, cfg.mode(mode).required_surge_mps)
        if bad:
            raise ConfigError(f"{where}: [{mode}] at u = {cfg.mode(mode).required_surge_mps:g} m/s: "
                              + "; ".join(bad))
        if model is not None:
            check_effectiveness(model, THRUSTER_OF_MODE[mode], cfg.gains, where)


def load_degraded_config(path: str | Path | None = None, model: VerticalModel | None = None,
                         overrides: dict | None = None) -> DegradedConfig:
    """Read and check the degraded-mode configuration (default: the shipped file).

    ``overrides`` replaces keys of ``[gains]`` (e.g. ``{"k_sigma_per_s": 1.5}``); the result is
    checked like the file. ``model`` also checks |S_q M⁻¹ P_vi| for both thrusters.
    """
    def edit(data: dict) -> dict:
        if overrides:
            data["gains"] = {**data.get("gains", {}), **overrides}
        return data

    cfg = config.load(DegradedConfig, path, default_file=DEFAULT_DEGRADED_FILE, record_source=True, edit=edit)
    check_config(cfg, model)
    return cfg
