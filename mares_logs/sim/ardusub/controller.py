"""An ArduSub-like onboard controller for ROVs: depth hold + attitude stabilise + pilot sticks.

Output: the six mixer inputs c = [roll, pitch, yaw, throttle, forward, lateral] ∈ [−1, 1]
(throttle + UP, as ArduSub's bidirectional throttle; mixer.py turns them into motor outputs).

Modes (ArduSub numbers, bluerov2.md §5), each a method in :data:`MODE_STEPS`:

* MANUAL (19): sticks straight to the mixer, no stabilisation (the rate loop does not run);
* STABILIZE (0): roll/pitch held at their references (default level), heading held while the
  yaw stick is centred, else the stick is a yaw-rate target; throttle from the stick;
* ALT_HOLD (2): STABILIZE + depth hold:
      climb target   w_t = clip(K_z (z_ref − ẑ) + ż_ref, −w_up, w_dn)     [m/s, + down]
      heave demand   h   = K_p (w_t − ŵ) + K_i ∫(w_t − ŵ) + K_d d/dt(...)
      throttle           = −h                                             (+ up)
  where ẑ, ŵ come from an alpha-beta filter on the depth ArduSub computes (10 Hz);
* SURFACE (9): ALT_HOLD with the climb target at −w_up until the surface (battery failsafe);
  the loop then switches to ALT_HOLD at the surface (ModeReason 27 SURFACE_COMPLETE).

Attitude axes: rate target = clip(K_angle · wrap(angle_ref − angle), ±rate_max), then a rate PID
on the AHRS rate (p, q, r). Forward and lateral sticks go straight to the mixer in every mode,
as in ArduSub's STABILIZE/ALT_HOLD.

Gains: ``mares_logs/data/ardusub_controller.toml`` (ASSUMPTIONS, see that file).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ... import config

GAINS_FILE = "ardusub_controller.toml"

STABILIZE, ALT_HOLD, SURFACE, MANUAL = 0, 2, 9, 19
MODE_NAMES = {STABILIZE: "STABILIZE", ALT_HOLD: "ALT_HOLD", SURFACE: "SURFACE", MANUAL: "MANUAL"}


@dataclass(frozen=True)
class DepthGains:
    pos_p_1_s: float = 1.0
    climb_max_up_mps: float = 0.5
    climb_max_down_mps: float = 0.5
    vel_p: float = 1.2
    vel_i: float = 0.6
    vel_d: float = 0.0
    vel_imax: float = 0.5
    estimator_alpha: float = 0.5
    estimator_beta: float = 0.12


@dataclass(frozen=True)
class AxisGains:
    angle_p: float = 6.0
    rate_max_rad_s: float = 1.5
    rate_p: float = 0.135
    rate_i: float = 0.09
    rate_d: float = 0.0036
    rate_imax: float = 0.5


@dataclass(frozen=True)
class PilotGains:
    yaw_rate_max_rad_s: float = 1.0
    yaw_deadzone: float = 0.05


@dataclass(frozen=True)
class ControllerGains:
    depth: DepthGains = field(default_factory=DepthGains)
    roll: AxisGains = field(default_factory=AxisGains)
    pitch: AxisGains = field(default_factory=AxisGains)
    yaw: AxisGains = field(default_factory=AxisGains)
    pilot: PilotGains = field(default_factory=PilotGains)


def load_gains(path: str | Path | None = None, overrides: dict[str, Any] | None = None) -> ControllerGains:
    """Gains from the shipped TOML (or ``path``), with a mission's ``[controller]`` overrides."""
    data = dict(config.read_toml(path or config.packaged_data(GAINS_FILE)))
    for section, values in (overrides or {}).items():
        data[section] = {**data.get(section, {}), **values} if isinstance(values, dict) else values
    return config.from_dict(ControllerGains, data, where=str(path or GAINS_FILE))


@dataclass(frozen=True)
class Measurement:
    """What the autopilot knows at a control step (latest sample of each sensor)."""

    depth_m: float  # ArduSub's depth [m, + down] = −(its baro altitude), NaN before the first sample
    depth_is_new: bool  # a depth sample arrived at this step
    roll_rad: float  # [rad], + starboard down
    pitch_rad: float  # [rad], + nose up
    yaw_rad: float  # [rad], + clockwise from above
    p_rad_s: float  # body roll rate
    q_rad_s: float
    r_rad_s: float


@dataclass(frozen=True)
class PilotReference:
    """Mission / pilot input at a control step."""

    mode: int  # ArduSub mode number
    depth_m: float = 0.0  # ALT_HOLD target [m, + down]
    depth_rate_m_s: float = 0.0  # its rate (feedforward)
    roll_rad: float = 0.0
    pitch_rad: float = 0.0
    throttle: float = 0.0  # stick, + up (STABILIZE, MANUAL)
    forward: float = 0.0  # sticks in [−1, 1]
    lateral: float = 0.0
    yaw: float = 0.0  # stick: yaw-rate demand in stabilised modes, raw yaw in MANUAL


@dataclass(frozen=True)
class ControlStatus:
    """What ArduSub would log about its targets (ATT.Des*, CTUN)."""

    demand: tuple[float, float, float, float, float, float]  # mixer inputs
    des_roll_rad: float
    des_pitch_rad: float
    des_yaw_rad: float
    target_depth_m: float  # NaN outside depth-holding modes
    climb_target_m_s: float  # + down, NaN outside depth-holding modes
    depth_est_m: float
    climb_est_m_s: float


def _clip(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else hi if x > hi else x


def wrap_pi(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


class _Pid:
    """PID with a clamped integrator; the derivative is on the error, backward difference."""

    def __init__(self, kp: float, ki: float, kd: float, imax: float):
        self.kp, self.ki, self.kd, self.imax = kp, ki, kd, imax
        self.reset()

    def reset(self) -> None:
        self.i = 0.0
        self.prev: float | None = None

    def step(self, err: float, dt: float) -> float:
        self.i = _clip(self.i + self.ki * err * dt, -self.imax, self.imax)
        d = 0.0 if self.prev is None or dt <= 0 else (err - self.prev) / dt
        self.prev = err
        return self.kp * err + self.i + self.kd * d


class _AlphaBeta:
    """Depth and climb-rate estimate from the (10 Hz) depth: predict every step, correct on samples."""

    def __init__(self, alpha: float, beta: float):
        self.alpha, self.beta = alpha, beta
        self.reset()

    def reset(self) -> None:
        self.z = math.nan
        self.w = 0.0
        self.t_last: float | None = None

    def step(self, t: float, depth: float, is_new: bool, dt: float) -> None:
        if math.isnan(self.z):
            if is_new and not math.isnan(depth):
                self.z, self.w, self.t_last = depth, 0.0, t
            return
        self.z += self.w * dt
        if is_new:
            period = t - self.t_last if self.t_last is not None and t > self.t_last else dt
            r = depth - self.z
            self.z += self.alpha * r
            self.w += self.beta * r / period
            self.t_last = t


class _Axis:
    def __init__(self, g: AxisGains):
        self.g = g
        self.pid = _Pid(g.rate_p, g.rate_i, g.rate_d, g.rate_imax)

    def step(self, angle_ref: float, angle: float, rate: float, dt: float, rate_ff: float = 0.0) -> float:
        g = self.g
        target = _clip(g.angle_p * wrap_pi(angle_ref - angle) + rate_ff, -g.rate_max_rad_s, g.rate_max_rad_s)
        return _clip(self.pid.step(target - rate, dt), -1.0, 1.0)


class ArduSubController:
    """``step(t, measurement, reference) -> ControlStatus``; call ``reset()`` before a run."""

    def __init__(self, gains: ControllerGains, dt_s: float):
        self.gains, self.dt = gains, dt_s
        dg = gains.depth
        self.depth_pid = _Pid(dg.vel_p, dg.vel_i, dg.vel_d, dg.vel_imax)
        self.est = _AlphaBeta(dg.estimator_alpha, dg.estimator_beta)
        self.roll, self.pitch, self.yaw = _Axis(gains.roll), _Axis(gains.pitch), _Axis(gains.yaw)
        self.reset()

    def reset(self) -> None:
        self.depth_pid.reset()
        self.est.reset()
        for ax in (self.roll, self.pitch, self.yaw):
            ax.pid.reset()
        self.heading_target: float | None = None
        self.surface_target: float | None = None
        self.mode: int | None = None

    # -- pieces shared by the modes ------------------------------------------------------
    def _attitude(self, m: Measurement, ref: PilotReference) -> tuple[float, float, float, float]:
        dt, pg = self.dt, self.gains.pilot
        if self.heading_target is None:
            self.heading_target = m.yaw_rad
        yaw_ff = 0.0
        if abs(ref.yaw) > pg.yaw_deadzone:
            # stick = yaw-rate demand: the heading target follows the vehicle, the rate is fed forward
            yaw_ff = ref.yaw * pg.yaw_rate_max_rad_s
            self.heading_target = m.yaw_rad
        r = self.roll.step(ref.roll_rad, m.roll_rad, m.p_rad_s, dt)
        p = self.pitch.step(ref.pitch_rad, m.pitch_rad, m.q_rad_s, dt)
        y = self.yaw.step(self.heading_target, m.yaw_rad, m.r_rad_s, dt, rate_ff=yaw_ff)
        return r, p, y, self.heading_target

    def _depth(self, depth_ref: float, rate_ff: float) -> tuple[float, float]:
        dg = self.gains.depth
        if math.isnan(self.est.z):
            return 0.0, math.nan
        w_t = _clip(dg.pos_p_1_s * (depth_ref - self.est.z) + rate_ff, -dg.climb_max_up_mps,
                    dg.climb_max_down_mps)
        heave = self.depth_pid.step(w_t - self.est.w, self.dt)
        return _clip(-heave, -1.0, 1.0), w_t

    def _status(self, c, m, ref, des_yaw, target_depth, w_t) -> ControlStatus:
        return ControlStatus(tuple(float(v) for v in c), ref.roll_rad, ref.pitch_rad, des_yaw,
                             target_depth, w_t, self.est.z, self.est.w)

    # -- modes ---------------------------------------------------------------------------
    def _manual(self, m: Measurement, ref: PilotReference) -> ControlStatus:
        self.heading_target = None  # re-captured on entering a stabilised mode
        c = (0.0, 0.0, ref.yaw, ref.throttle, ref.forward, ref.lateral)
        return self._status(c, m, ref, m.yaw_rad, math.nan, math.nan)

    def _stabilize(self, m: Measurement, ref: PilotReference) -> ControlStatus:
        r, p, y, hd = self._attitude(m, ref)
        return self._status((r, p, y, ref.throttle, ref.forward, ref.lateral), m, ref, hd, math.nan, math.nan)

    def _alt_hold(self, m: Measurement, ref: PilotReference) -> ControlStatus:
        r, p, y, hd = self._attitude(m, ref)
        thr, w_t = self._depth(ref.depth_m, ref.depth_rate_m_s)
        return self._status((r, p, y, thr, ref.forward, ref.lateral), m, ref, hd, ref.depth_m, w_t)

    def _surface(self, m: Measurement, ref: PilotReference) -> ControlStatus:
        # climb at the maximum rate: a target that keeps moving up at w_up
        if self.surface_target is None:
            self.surface_target = self.est.z if not math.isnan(self.est.z) else 0.0
        self.surface_target = max(-0.5, self.surface_target - self.gains.depth.climb_max_up_mps * self.dt)
        r, p, y, hd = self._attitude(m, ref)
        thr, w_t = self._depth(self.surface_target, -self.gains.depth.climb_max_up_mps)
        # the pilot keeps forward/lateral control while surfacing
        return self._status((r, p, y, thr, ref.forward, ref.lateral), m, ref, hd, self.surface_target, w_t)

    def step(self, t: float, m: Measurement, ref: PilotReference) -> ControlStatus:
        self.est.step(t, m.depth_m, m.depth_is_new, self.dt)
        if ref.mode != self.mode:
            # ArduSub re-initialises the depth controller's target and integrator on a mode change
            self.depth_pid.i = _clip(self.depth_pid.i, -self.gains.depth.vel_imax, self.gains.depth.vel_imax)
            self.surface_target = None
            self.mode = ref.mode
        return MODE_STEPS[ref.mode](self, m, ref)


#: Mode number → the method that runs it (a table, so adding a mode is one line).
MODE_STEPS = {MANUAL: ArduSubController._manual, STABILIZE: ArduSubController._stabilize,
              ALT_HOLD: ArduSubController._alt_hold, SURFACE: ArduSubController._surface}
