"""Missions as TOML files -> frozen dataclasses (strict: unknown keys are errors).

A mission says what the simulated vehicle is asked to do (depth/pitch/surge references
over time), what goes wrong (fault schedule), how the real world differs from the model
(plant model errors, sensors, waves) and the random seed. Same file + same seed =>
byte-identical logs (no wall clock anywhere: the log's start time is ``start_time_unix_s``).

Layout (every key optional except ``name``, ``duration_s`` and ``[reference]``)::

    name = "healthy_dive"
    description = "..."
    duration_s = 120.0
    seed = 1
    start_time_unix_s = 1767225600.0     # 2026-01-01T00:00:00Z
    control_dt_s = 0.02                  # control step = fixed RK4 step
    vehicle = ""                         # vehicle file; "" = shipped default; relative to the mission
    initial_depth_m = 0.5                # omit: floating at the surface (equilibrium draught)

    [reference]                          # linear between breakpoints, held after the last,
    blend_s = 4.0                        # ... corners rounded over 4 s (continuous rate)
    t_s       = [0.0, 10.0, 40.0, 120.0]
    depth_m   = [0.5, 0.5, 3.0, 3.0]
    surge_mps = [0.0, 0.0, 0.0, 0.0]     # optional (zeros)
    pitch_rad = [0.0, 0.0, 0.0, 0.0]     # optional (zeros)

    [[faults]]                           # see mares_logs/sim/faults.py for the kinds
    thruster = "bow"; kind = "reversed"; onset_s = 60.0; gamma = 2.0

    [plant]                              # the PLANT differs from the vehicle file (controller uses the file)
    buoyancy_delta_n = 5.0               # B_plant = B_model + 5 N
    damping_scale = 1.0                  # heave/pitch damping coefficients × this

    [sensors]                            # omitted values come from the vehicle file
    depth_offset_m = 0.0

    [waves]                              # see mares_logs/sim/disturbances.py
    period_s = [6.0]; heave_amplitude_n = [4.0]; pitch_amplitude_nm = [0.5]

    [safety]                             # failsafes: thrusters off when |θ| > limit (AHRS reading),
    max_abs_pitch_rad = 0.7854           # the depth reading > max_depth_m, or |reading − z_d| >
    max_depth_m = 10.0                   # max_depth_error_m for max_depth_error_s (Safety)
    max_depth_error_m = 2.0
    max_depth_error_s = 10.0

    [controller]                         # overrides of data/controller_normal.toml
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from .. import config
from ..errors import ConfigError
from .faults import Fault

#: 2026-01-01T00:00:00Z: the default absolute start time of a simulated log.
DEFAULT_START_TIME_UNIX_S = 1767225600.0
BUILTIN_DIR = "missions"


@dataclass(frozen=True)
class ReferenceProfile:
    """Breakpoints of the references; linear between them, held after the last, corners
    rounded over ``blend_s`` (see :func:`mares_logs.sim.closed_loop.reference_grid`)."""

    t_s: tuple[float, ...]
    depth_m: tuple[float, ...]
    surge_mps: tuple[float, ...] = ()
    pitch_rad: tuple[float, ...] = ()
    blend_s: float = 4.0  # corners rounded over this width (parabolic blends); 0 = sharp corners

    def __post_init__(self):
        n = len(self.t_s)
        if self.blend_s < 0:
            raise ValueError("reference.blend_s must be >= 0")
        if n < 1:
            raise ValueError("reference.t_s needs at least one breakpoint")
        if any(b <= a for a, b in zip(self.t_s, self.t_s[1:])):
            raise ValueError("reference.t_s must be strictly increasing")
        for name in ("depth_m", "surge_mps", "pitch_rad"):
            v = getattr(self, name)
            if v and len(v) != n:
                raise ValueError(f"reference.{name} has {len(v)} values for {n} breakpoints")

    def arrays(self) -> dict[str, np.ndarray]:
        n = len(self.t_s)
        return {
            "t_s": np.asarray(self.t_s, dtype=float),
            "depth_m": np.asarray(self.depth_m, dtype=float),
            "surge_mps": np.asarray(self.surge_mps or (0.0,) * n, dtype=float),
            "pitch_rad": np.asarray(self.pitch_rad or (0.0,) * n, dtype=float),
        }


@dataclass(frozen=True)
class PlantErrors:
    """How the simulated vehicle (plant) differs from the vehicle file the controller uses."""

    buoyancy_delta_n: float = 0.0  # B_plant − B_model [N], + more buoyant
    damping_scale: float = 1.0  # all heave/pitch damping coefficients × this
    added_mass_scale: float = 1.0  # heave/pitch added mass × this
    # (added for issue 14: a plant that differs from the vehicle file the way a real vehicle does;
    # left out of the recorded mission table at their defaults, so existing logs do not change)
    cg_x_delta_m: float = field(default=0.0, metadata={config.OMIT_DEFAULT: True})  # CG forward of the
    # file's [m]: a pitch trim moment W·Δx_G that the two vertical thrusters share unequally
    thruster_lag_scale: float = field(default=1.0, metadata={config.OMIT_DEFAULT: True})  # every
    # thruster's time constant × this
    stern_gain: float = field(default=1.0, metadata={config.OMIT_DEFAULT: True})  # delivered force ×
    bow_gain: float = field(default=1.0, metadata={config.OMIT_DEFAULT: True})  # this (thrust curve)
    thrust_reverse_ratio: float = field(default=1.0, metadata={config.OMIT_DEFAULT: True})  # vertical
    # thrusters: force in reverse (f < 0) × this (propellers are less efficient backwards)
    thrust_deadband_n: float = field(default=0.0, metadata={config.OMIT_DEFAULT: True})  # vertical
    # thrusters: |command| up to this gives no force; above it the force is the command

    def __post_init__(self):
        if self.damping_scale <= 0 or self.added_mass_scale <= 0:
            raise ValueError("plant: damping_scale and added_mass_scale must be > 0")
        for k in ("thruster_lag_scale", "stern_gain", "bow_gain", "thrust_reverse_ratio"):
            if not getattr(self, k) > 0:
                raise ValueError(f"plant: {k} must be > 0")
        if not self.thrust_deadband_n >= 0:
            raise ValueError("plant: thrust_deadband_n must be >= 0")

    @property
    def curve(self) -> bool:
        """The vertical thrusters' force is a nonlinear map of the command (deadband, reverse ratio)."""
        return self.thrust_reverse_ratio != 1 or self.thrust_deadband_n != 0

    @property
    def any(self) -> bool:
        return (self.buoyancy_delta_n != 0 or self.damping_scale != 1 or self.added_mass_scale != 1
                or self.cg_x_delta_m != 0 or self.thruster_lag_scale != 1 or self.stern_gain != 1
                or self.bow_gain != 1 or self.curve)


@dataclass(frozen=True)
class SensorSettings:
    """Sensor rates, noise and errors. ``None`` = take the vehicle file's value."""

    depth_rate_hz: float | None = None
    depth_sigma_m: float | None = None
    depth_offset_m: float = 0.0  # constant bias of the depth reading [m]
    depth_x_m: float | None = None  # true lever arm of the sensor [m] forward of the CB
    ahrs_rate_hz: float | None = None
    pitch_sigma_rad: float | None = None
    pitch_rate_sigma_rad_s: float | None = None
    pitch_offset_rad: float = 0.0  # AHRS pitch bias [rad]
    roll_sigma_rad: float = 0.0035
    heading_rad: float = 0.0  # constant heading the vehicle holds (vertical-plane model)
    yaw_sigma_rad: float = 0.0087
    surge_rate_hz: float = 10.0  # rate of the surge-speed estimate in the log
    surge_sigma_mps: float = 0.01
    reference_rate_hz: float = 10.0  # rate at which references are logged
    mode_rate_hz: float = 1.0  # heartbeat-like mode reports (also on every change)


@dataclass(frozen=True)
class Waves:
    """Depth-attenuated wave loads, a sum of sinusoids (mares_logs/sim/disturbances.py)."""

    period_s: tuple[float, ...] = ()
    heave_amplitude_n: tuple[float, ...] = ()  # heave-force amplitude at z = 0 [N]
    pitch_amplitude_nm: tuple[float, ...] = ()  # pitch-moment amplitude at z = 0 [N·m]
    phase_rad: tuple[float, ...] = ()  # empty: drawn from the mission's seed

    def __post_init__(self):
        n = len(self.period_s)
        for name in ("heave_amplitude_n", "pitch_amplitude_nm"):
            if len(getattr(self, name)) != n:
                raise ValueError(f"waves.{name} needs {n} values (one per period)")
        if self.phase_rad and len(self.phase_rad) != n:
            raise ValueError(f"waves.phase_rad needs {n} values or none")
        if any(p <= 0 for p in self.period_s):
            raise ValueError("waves.period_s must be > 0")


@dataclass(frozen=True)
class Safety:
    """Mission-level failsafes: abort (all thrusters off, mode "other"; a positively buoyant
    vehicle then floats up) when, on what the vehicle measures,

    * the AHRS pitch |θ| exceeds ``max_abs_pitch_rad``;
    * the depth reading exceeds ``max_depth_m`` (None: no limit);
    * |depth reading − z_d| has stayed above ``max_depth_error_m`` for ``max_depth_error_s``
      (None: off). Default 2 m for 10 s: a controller that lost depth (a second, unhandled
      fault; a wrong reconfiguration) is stopped before the vehicle is lost, while a descent the
      controller is following never trips it (the reference is blended, the errors of the
      shipped missions stay under 1 m).

    Each abort is logged as a message event ("abort: ...").
    """

    max_abs_pitch_rad: float | None = 0.7854  # 45° by default; a large value disables it
    # (added later: left out of the recorded mission table at their defaults, so the logs of
    # missions that do not set them, e.g. the shipped samples, record the same JSON as before)
    max_depth_m: float | None = field(default=None, metadata={config.OMIT_DEFAULT: True})
    max_depth_error_m: float | None = field(default=2.0, metadata={config.OMIT_DEFAULT: True})
    max_depth_error_s: float = field(default=10.0, metadata={config.OMIT_DEFAULT: True})

    def __post_init__(self):
        if self.max_abs_pitch_rad is not None and not self.max_abs_pitch_rad > 0:
            raise ValueError("safety.max_abs_pitch_rad must be > 0")
        if self.max_depth_m is not None and not self.max_depth_m > 0:
            raise ValueError("safety.max_depth_m must be > 0")
        if self.max_depth_error_m is not None and not self.max_depth_error_m > 0:
            raise ValueError("safety.max_depth_error_m must be > 0")
        if not self.max_depth_error_s >= 0:
            raise ValueError("safety.max_depth_error_s must be >= 0")


@dataclass(frozen=True)
class Mission:
    name: str
    duration_s: float
    reference: ReferenceProfile
    description: str = ""
    seed: int = 0
    start_time_unix_s: float = DEFAULT_START_TIME_UNIX_S
    control_dt_s: float = 0.02
    vehicle: str = ""
    initial_depth_m: float | None = None
    initial_surge_mps: float = 0.0
    # a replay starts at a logged pitch (left out of the recorded table at its default)
    initial_pitch_rad: float = field(default=0.0, metadata={config.OMIT_DEFAULT: True})
    faults: tuple[Fault, ...] = ()
    plant: PlantErrors = field(default_factory=PlantErrors)
    sensors: SensorSettings = field(default_factory=SensorSettings)
    waves: Waves = field(default_factory=Waves)
    safety: Safety = field(default_factory=Safety)
    controller: dict[str, Any] = field(default_factory=dict)
    source: str = field(default="", compare=False)  # file it came from (not written to logs)

    def __post_init__(self):
        if not self.duration_s > 0:
            raise ValueError("duration_s must be > 0")
        if not 0 < self.control_dt_s <= 0.1:
            raise ValueError("control_dt_s must be in (0, 0.1] s")
        if abs(self.control_dt_s * 1e9 - round(self.control_dt_s * 1e9)) > 1e-3:
            raise ValueError("control_dt_s must be a whole number of nanoseconds")
        if self.seed < 0:
            raise ValueError("seed must be >= 0")
        seen: set[str] = set()
        for f in self.faults:
            if f.thruster in seen:
                raise ValueError(f"two faults on the {f.thruster} thruster; give at most one each")
            seen.add(f.thruster)

    @property
    def dt_ns(self) -> int:
        return int(round(self.control_dt_s * 1e9))

    @property
    def n_steps(self) -> int:
        """Number of control steps; samples at k·dt for k = 0..n_steps."""
        return int(round(self.duration_s / self.control_dt_s))

    def with_seed(self, seed: int) -> Mission:
        return replace(self, seed=seed)

    def to_dict(self) -> dict[str, Any]:
        d = config.to_dict(self)
        d.pop("source", None)
        return d


def mission_from_dict(data: dict[str, Any], where: str = "mission") -> Mission:
    return config.from_dict(Mission, data, where=where)


def load_mission(path: str | Path) -> Mission:
    """Read a mission TOML file (strict)."""
    p = Path(path)
    data = dict(config.read_toml(p))
    data.setdefault("source", str(p))
    try:
        m = config.from_dict(Mission, data, where=str(p))
    except ConfigError as exc:
        msg = str(exc)
        raise ConfigError(msg if msg.startswith(str(p)) else f"{p}: {msg}") from None
    return m


def builtin_missions() -> dict[str, Path]:
    """Name -> file of the missions shipped in ``mares_logs/data/missions``."""
    folder = config.packaged_data(BUILTIN_DIR)
    return {p.stem: p for p in sorted(folder.glob("*.toml"))}


def resolve_mission(name_or_path: str | Path) -> Mission:
    """A mission file path, or the name of a built-in mission."""
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        return load_mission(p)
    shipped = builtin_missions()
    if str(name_or_path) in shipped:
        return load_mission(shipped[str(name_or_path)])
    raise ConfigError(f"{name_or_path}: no such mission file or built-in mission "
                      f"(built-in: {', '.join(shipped) or 'none'})")
