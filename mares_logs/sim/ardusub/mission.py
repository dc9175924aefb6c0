"""ROV missions (ArduSub vehicles) as TOML → frozen dataclasses (strict, like sim/mission.py).

Same layout as the MARES missions (``name``, ``duration_s``, ``seed``, ``[reference]``,
``[[faults]]``, ``[plant]``, ``[waves]``, ``[controller]``), with ``vehicle`` naming a shipped
ArduSub vehicle file (``"bluerov2"``, ``"bluerov2_heavy"``) or a path, and::

    [reference]                    # breakpoints; numbers linear between them (corners blended),
    t_s      = [0.0, 10.0, 60.0]   # mode held from its breakpoint on (a step)
    mode     = [2, 2, 2]           # ArduSub mode numbers: 0 STABILIZE, 2 ALT_HOLD, 19 MANUAL
    depth_m  = [0.3, 3.0, 3.0]     # ALT_HOLD target [m, + down]
    forward  = [0.0, 0.3, 0.0]     # pilot sticks in [−1, 1] (optional, zeros)
    lateral / yaw / throttle / roll_rad / pitch_rad    (optional, zeros)

    [[faults]]                     # by thruster name (m1..m8), kinds of sim/faults.py
    thruster = "m5"; kind = "dead"; onset_s = 40.0

    [ardusub]                      # the autopilot's parameters and the world around it
    mot_direction = [-1, -1, 1, -1, -1, 1]   # MOT_n_DIRECTION as set (and logged)
    misset_direction = [5]         # motors whose wiring needs the OTHER direction (a fault)
    ground_pressure_pa = 101325.0  # stored BARO2_GND_PRESS (surface reference); default = surface pressure
    batt_low_volt = 14.0           # BATT_LOW_VOLT (0 = off) → battery failsafe, SURFACE

    [battery]                      # mares_logs/sim/ardusub/battery.py
    initial_soc = 0.9

    [sensors]                      # rates/noise (vehicle file's when omitted) and log rates
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ... import config
from ...errors import ConfigError
from ..faults import FAULT_KINDS, Fault
from ..mission import DEFAULT_START_TIME_UNIX_S, PlantErrors, Waves
from .battery import BatteryParams

BUILTIN_DIR = "missions/rov"
#: Real BlueROV2 MOT_1..6_DIRECTION (bluerov2.md §2.1) and real Heavy 1..8 (ardusub-small.tlog).
REAL_BLUEROV2_DIRECTIONS = (-1, -1, 1, -1, -1, 1)
REAL_HEAVY_DIRECTIONS = (-1, -1, 1, 1, -1, 1, 1, -1)


@dataclass(frozen=True)
class ThrusterFault(Fault):
    """A fault of sim/faults.py on any named thruster (MARES's Fault only knows stern/bow)."""

    def __post_init__(self):
        if not self.thruster:
            raise ValueError("fault thruster name is empty")
        if self.kind not in FAULT_KINDS:
            raise ValueError(f"fault kind must be one of {sorted(FAULT_KINDS)}, got '{self.kind}'")
        if not self.onset_s >= 0:
            raise ValueError("fault onset_s must be >= 0")
        FAULT_KINDS[self.kind].check(self)


@dataclass(frozen=True)
class RovReference:
    t_s: tuple[float, ...]
    mode: tuple[int, ...]
    depth_m: tuple[float, ...] = ()
    forward: tuple[float, ...] = ()
    lateral: tuple[float, ...] = ()
    yaw: tuple[float, ...] = ()
    throttle: tuple[float, ...] = ()
    roll_rad: tuple[float, ...] = ()
    pitch_rad: tuple[float, ...] = ()
    blend_s: float = 4.0

    NUMERIC = ("depth_m", "forward", "lateral", "yaw", "throttle", "roll_rad", "pitch_rad")

    def __post_init__(self):
        n = len(self.t_s)
        if n < 1 or any(b <= a for a, b in zip(self.t_s, self.t_s[1:])):
            raise ValueError("reference.t_s needs strictly increasing breakpoints")
        if len(self.mode) != n:
            raise ValueError(f"reference.mode has {len(self.mode)} values for {n} breakpoints")
        for k in self.NUMERIC:
            v = getattr(self, k)
            if v and len(v) != n:
                raise ValueError(f"reference.{k} has {len(v)} values for {n} breakpoints")
        for k in ("forward", "lateral", "yaw", "throttle"):
            if any(abs(x) > 1 for x in getattr(self, k)):
                raise ValueError(f"reference.{k}: pilot sticks are in [-1, 1]")


@dataclass(frozen=True)
class ArduSubSetup:
    """Autopilot parameters (as logged) and the truth they may disagree with."""

    mot_direction: tuple[int, ...] = ()  # MOT_n_DIRECTION; () = the real vehicle's set for its frame
    misset_direction: tuple[int, ...] = ()  # motor numbers whose true direction is −MOT_n_DIRECTION
    pwm_min_us: int = 1100  # MOT_PWM_MIN
    pwm_max_us: int = 1900  # MOT_PWM_MAX
    fv_coupling_k: float = 1.0  # MOT_FV_CPLNG_K
    spec_grav: float = 1.0  # BARO_SPEC_GRAV (fresh water)
    surface_pressure_pa: float = 101325.0  # true air pressure at the surface today
    ground_pressure_pa: float | None = None  # stored BARO2_GND_PRESS; None = surface_pressure_pa
    air_baro_ground_pressure_pa: float = 101300.0  # BARO1_GND_PRESS (board baro; logged only)
    water_temperature_c: float = 15.0
    batt_low_volt: float = 0.0  # BATT_LOW_VOLT; 0 disables the battery failsafe (ArduSub default)
    batt_low_timer_s: float = 10.0  # BATT_LOW_TIMER (real Heavy log: 10)
    # FS_CRASH_CHECK: 0 off (the frame files' value), 1 warn, 2 disarm, when the roll/pitch error
    # exceeds 30° for 2 s outside MANUAL (bluerov2.md §5; the 1/2 meanings are INFERRED from
    # ArduSub's parameter list)
    fs_crash_check: int = 0
    firmware: str = "ArduSub V4.1.1 (mares-logs sim)"


@dataclass(frozen=True)
class RovSensors:
    depth_rate_hz: float | None = None  # vehicle file's when None
    depth_sigma_m: float | None = None
    ahrs_rate_hz: float | None = None
    roll_sigma_rad: float | None = None
    pitch_sigma_rad: float | None = None
    yaw_sigma_rad: float | None = None
    rate_sigma_rad_s: float | None = None
    servo_rate_hz: float = 10.0  # SERVO_OUTPUT_RAW / RCOU rate (RCOU is 10 Hz in ArduSub; tlog: GCS-set)
    status_rate_hz: float = 10.0  # SYS_STATUS / BAT / CTUN / GLOBAL_POSITION_INT
    heartbeat_rate_hz: float = 1.0


@dataclass(frozen=True)
class RovMission:
    name: str
    duration_s: float
    vehicle: str
    reference: RovReference
    description: str = ""
    seed: int = 0
    start_time_unix_s: float = DEFAULT_START_TIME_UNIX_S
    control_dt_s: float = 0.02
    initial_depth_m: float = 0.1  # of the origin [m, + down]
    initial_heading_rad: float = 0.0
    faults: tuple[ThrusterFault, ...] = ()
    plant: PlantErrors = field(default_factory=PlantErrors)
    sensors: RovSensors = field(default_factory=RovSensors)
    waves: Waves = field(default_factory=Waves)
    ardusub: ArduSubSetup = field(default_factory=ArduSubSetup)
    battery: BatteryParams = field(default_factory=BatteryParams)
    controller: dict[str, Any] = field(default_factory=dict)
    source: str = field(default="", compare=False)

    def __post_init__(self):
        if self.ardusub.fs_crash_check not in (0, 1, 2):
            raise ValueError("ardusub.fs_crash_check must be 0 (off), 1 (warn) or 2 (disarm)")
        if not self.duration_s > 0:
            raise ValueError("duration_s must be > 0")
        if not 0 < self.control_dt_s <= 0.1:
            raise ValueError("control_dt_s must be in (0, 0.1] s")
        names = [f.thruster for f in self.faults]
        if len(set(names)) != len(names):
            raise ValueError("give at most one fault per thruster")

    @property
    def dt_ns(self) -> int:
        return int(round(self.control_dt_s * 1e9))

    @property
    def n_steps(self) -> int:
        return int(round(self.duration_s / self.control_dt_s))

    def with_seed(self, seed: int) -> RovMission:
        return replace(self, seed=seed)

    def to_dict(self) -> dict[str, Any]:
        d = config.to_dict(self)
        d.pop("source", None)
        return d


def _moving_average(x: np.ndarray, h: int) -> np.ndarray:
    if h <= 0:
        return x.copy()
    xp = np.concatenate([np.full(h, x[0]), x, np.full(h, x[-1])])
    c = np.concatenate([[0.0], np.cumsum(xp)])
    return (c[2 * h + 1:] - c[:-(2 * h + 1)]) / (2 * h + 1)


def reference_grid(ref: RovReference, t: np.ndarray, dt: float) -> dict[str, np.ndarray]:
    """References on the control grid: numbers linear between breakpoints with corners
    rounded over ``blend_s`` (as the MARES missions), ``depth_m_rate`` its slope, ``mode`` held."""
    tb = np.asarray(ref.t_s, dtype=float)
    h = int(round(ref.blend_s / (2 * dt)))
    out: dict[str, np.ndarray] = {}
    for k in RovReference.NUMERIC:
        v = np.asarray(getattr(ref, k) or (0.0,) * tb.size, dtype=float)
        out[k] = _moving_average(np.interp(t, tb, v), h)
    slope = np.zeros_like(t)
    if tb.size > 1:
        d = np.asarray(ref.depth_m or (0.0,) * tb.size, dtype=float)
        seg = np.diff(d) / np.diff(tb)
        i = np.searchsorted(tb, t, side="right") - 1
        inside = (i >= 0) & (i < tb.size - 1)
        slope[inside] = seg[i[inside]]
    out["depth_m_rate"] = _moving_average(slope, h)
    j = np.clip(np.searchsorted(tb, t, side="right") - 1, 0, tb.size - 1)
    out["mode"] = np.asarray(ref.mode, dtype=np.int64)[j]
    return out


def load_rov_mission(path: str | Path) -> RovMission:
    p = Path(path)
    data = dict(config.read_toml(p))
    data.setdefault("source", str(p))
    try:
        return config.from_dict(RovMission, data, where=str(p))
    except ConfigError as exc:
        msg = str(exc)
        raise ConfigError(msg if msg.startswith(str(p)) else f"{p}: {msg}") from None


def builtin_rov_missions() -> dict[str, Path]:
    folder = config.packaged_data(BUILTIN_DIR)
    return {p.stem: p for p in sorted(folder.glob("*.toml"))}


def is_rov_mission_file(path: str | Path) -> bool:
    """A mission file is an ROV mission when it has an ``[ardusub]`` table or its vehicle file
    describes an ArduSub frame (``ardusub_frame_config``): what the sample command uses to pick
    the simulator."""
    from ...vehicle.params import load_vehicle

    data = config.read_toml(path)
    if "ardusub" in data:
        return True
    vehicle = str(data.get("vehicle", ""))
    if not vehicle:
        return False
    p = Path(vehicle)
    if p.suffix == ".toml" and not p.is_absolute():
        p = Path(path).parent / p
    try:
        vp = load_vehicle(p if p.suffix == ".toml" else vehicle)
    except (ConfigError, OSError, ValueError):
        return False  # the MARES loader reports the problem with its own message
    return getattr(vp, "ardusub_frame_config", None) is not None
