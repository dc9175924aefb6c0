"""ArduSub's AP_Motors6DOF mixer as data + pure functions (bluerov2.md §1.2, §1.5, §2).

    demand  c = [roll, pitch, yaw, throttle, forward, lateral] ∈ [−1, 1]⁶  (throttle + up)
    raw_n   = Σ_k factor[n, k] · c_k                (with the frame's group normalisation /
                                                     forward-vertical decoupling, see below)
    out_n   = clip(MOT_n_DIRECTION · raw_n, −1, 1)   what the firmware turns into PWM
    PWM_n   = 1500 + out_n · (PWM_max − 1500)  if out_n > 0
              1500 + out_n · (1500 − PWM_min)  otherwise   (MOT_PWM_MIN/MAX, default 1100/1900)

The physical force along the thruster's vehicle-file ``direction`` is

    f_n = D_n · curve(PWM_n)                         (docs/vehicle-file.md)

where D_n is the direction the motor's wiring/propeller REALLY needs (``direction_true``)
and ``curve`` the thruster's PWM → N bench curve (+ for PWM > 1500). On a correctly
commissioned vehicle D_n = MOT_n_DIRECTION, so f_n has the sign of raw_n. A MIS-SET
MOT_n_DIRECTION (log says +1, wiring needs −1) makes f_n push the wrong way: a fault that
the simulator injects by giving ``direction_true`` ≠ the logged parameter.

Frames are read from ``mares_logs/data/ardusub_frames.toml``; the two mixer variants are
selected by the frame's data (``normalise_groups``, ``fv_coupling_direction``), not by name.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np

from ... import config
from ...errors import ConfigError

FRAMES_FILE = "ardusub_frames.toml"
#: Column order of the factor tables and of the demand vector.
AXES = ("roll", "pitch", "yaw", "throttle", "forward", "lateral")
#: Axes of the vertical group (roll, pitch, throttle) in VECTORED_6DOF's normalisation.
VERTICAL_AXES = (0, 1, 3)
NEUTRAL_PWM_US = 1500


@dataclass(frozen=True)
class FrameSpec:
    """One ArduSub FRAME_CONFIG: the motor factor table and its mixer variant."""

    config: int  # FRAME_CONFIG value
    name: str  # ArduSub frame name (SUB_FRAME_*)
    banner: str  # boot message naming the frame
    motor_factors: tuple[tuple[float, ...], ...]  # [motor n−1][axis in AXES]
    normalise_groups: bool = False  # VECTORED_6DOF: groups each divided by max |sum| > 1
    fv_coupling_direction: tuple[int, ...] = ()  # VECTORED: per motor −1/0/+1

    def __post_init__(self):
        if any(len(r) != len(AXES) for r in self.motor_factors):
            raise ValueError(f"frame {self.config}: every motor needs {len(AXES)} factors {AXES}")
        if self.fv_coupling_direction and len(self.fv_coupling_direction) != self.n_motors:
            raise ValueError(f"frame {self.config}: fv_coupling_direction needs {self.n_motors} values")

    @property
    def n_motors(self) -> int:
        return len(self.motor_factors)

    @property
    def factors(self) -> np.ndarray:
        """(n_motors, 6) factor matrix."""
        return np.asarray(self.motor_factors, dtype=float)


@dataclass(frozen=True)
class _FramesFile:
    frame: tuple[FrameSpec, ...]


@cache
def _frames(path: str) -> dict[int, FrameSpec]:
    data = config.from_dict(_FramesFile, dict(config.read_toml(Path(path))), where=path)
    return {f.config: f for f in data.frame}


def load_frame(frame_config: int, path: str | Path | None = None) -> FrameSpec:
    """The motor table of ArduSub FRAME_CONFIG ``frame_config`` (1 BlueROV2, 2 Heavy)."""
    p = str(path or config.packaged_data(FRAMES_FILE))
    frames = _frames(p)
    if frame_config not in frames:
        raise ConfigError(f"{p}: no ArduSub frame with FRAME_CONFIG = {frame_config} "
                          f"(known: {sorted(frames)})")
    return frames[frame_config]


@dataclass(frozen=True)
class MotorParams:
    """The MOT_* parameters that shape the mixer output (ArduSub names and defaults)."""

    direction: tuple[int, ...]  # MOT_n_DIRECTION, ±1, as set on the vehicle (and logged)
    pwm_min_us: int = 1100  # MOT_PWM_MIN (frame files leave 0 → RC3_MIN 1100; 4.2 log 1100)
    pwm_max_us: int = 1900  # MOT_PWM_MAX (→ RC3_MAX 1900)
    fv_coupling_k: float = 1.0  # MOT_FV_CPLNG_K, default 1.0 (frame files and real log)

    def __post_init__(self):
        if any(d not in (-1, 1) for d in self.direction):
            raise ValueError(f"MOT_n_DIRECTION values must be -1 or +1, got {self.direction}")
        if not self.pwm_min_us < NEUTRAL_PWM_US < self.pwm_max_us:
            raise ValueError("need MOT_PWM_MIN < 1500 < MOT_PWM_MAX")


def mix_raw(frame: FrameSpec, demand: np.ndarray, fv_coupling_k: float = 1.0) -> np.ndarray:
    """Per-motor mixer sum before MOT_n_DIRECTION and the clip (bluerov2.md §1.5)."""
    c = np.clip(np.asarray(demand, dtype=float), -1.0, 1.0)
    F = frame.factors
    if frame.normalise_groups:
        # output_armed_stabilizing_vectored_6dof: the vertical (roll+pitch+throttle) and the
        # horizontal (yaw+forward+lateral) sums are each scaled by their largest |sum| > 1,
        # so a saturated demand keeps its direction within the group
        mask = np.zeros(len(AXES), dtype=bool)
        mask[list(VERTICAL_AXES)] = True
        vert = F[:, mask] @ c[mask]
        horz = F[:, ~mask] @ c[~mask]
        return vert / max(1.0, float(np.max(np.abs(vert)))) + horz / max(1.0, float(np.max(np.abs(horz))))
    raw = F @ c
    if frame.fv_coupling_direction:
        # VECTORED: the forward command of motors 1-4 is limited to ±(1 − K|throttle|) when its
        # sign matches the motor's coupling direction (decouples the vectored thrusters'
        # forward push from the vertical thrust; MOT_FV_CPLNG_K, bluerov2.md §1.5)
        lim = max(0.0, 1.0 - fv_coupling_k * abs(c[3]))
        fwd = c[4]
        for n, d in enumerate(frame.fv_coupling_direction):
            if d != 0 and fwd * d > 0 and abs(fwd) > lim:
                raw[n] += (math.copysign(lim, fwd) - fwd) * F[n, 4]
    return raw


def mix(frame: FrameSpec, demand: np.ndarray, motors: MotorParams) -> np.ndarray:
    """out_n = clip(MOT_n_DIRECTION · raw_n, −1, 1): the normalised outputs the firmware maps to PWM."""
    d = np.asarray(motors.direction, dtype=float)
    if d.size != frame.n_motors:
        raise ValueError(f"{frame.name} has {frame.n_motors} motors, got {d.size} MOT_n_DIRECTION values")
    return np.clip(d * mix_raw(frame, demand, motors.fv_coupling_k), -1.0, 1.0)


def out_to_pwm(out: np.ndarray, motors: MotorParams) -> np.ndarray:
    """Normalised output → PWM [µs] (AP_Motors6DOF calc_thrust_to_pwm, bluerov2.md §2.2).

    The firmware stores the PWM in an int16 (C conversion truncates; the values are positive,
    so truncation = floor; INFERRED from the int16 return type)."""
    o = np.asarray(out, dtype=float)
    span = np.where(o > 0, motors.pwm_max_us - NEUTRAL_PWM_US, NEUTRAL_PWM_US - motors.pwm_min_us)
    return np.floor(NEUTRAL_PWM_US + o * span + 1e-9).astype(np.int64)


def pwm_to_out(pwm_us: np.ndarray, motors: MotorParams) -> np.ndarray:
    """Inverse of :func:`out_to_pwm` (up to its 1 µs quantisation)."""
    p = np.asarray(pwm_us, dtype=float) - NEUTRAL_PWM_US
    span = np.where(p > 0, motors.pwm_max_us - NEUTRAL_PWM_US, NEUTRAL_PWM_US - motors.pwm_min_us)
    return p / span


def motor_force(pwm_us: np.ndarray, direction_true: np.ndarray, curve,
                voltage_v: float | None = None) -> np.ndarray:
    """Force along each thruster's ``direction`` [N]: f_n = D_n · curve(PWM_n) (see module doc).

    ``curve`` is any object with ``force(pwm_us, voltage_v)`` (the vehicle file's thrust curve)."""
    f = np.asarray(curve.force(np.asarray(pwm_us, dtype=float), voltage_v), dtype=float)
    return np.asarray(direction_true, dtype=float) * f
