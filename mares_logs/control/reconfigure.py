"""Automatic reconfiguration inside the closed loop (paper sections III + IV; docs/method.md).

:class:`Reconfigurer` is a :class:`~mares_logs.control.supervision.Supervisor`: every control
step it runs the augmented EKF causally (predict over the last step with the command that
acted, update with the samples that arrived now: depth at its rate, θ and q at the AHRS
rate) and a streaming form of the detector (:class:`StreamingDetector`). On the first
decision it identifies the faulty thruster, switches to the one-thruster controller that
does without it (faulty stern → bow_only, faulty bow → stern_only) and raises the surge
reference to that mode's required speed (controller_degraded.toml). It latches: one
reconfiguration per run.

:class:`ScheduledSupervisor` replays a given switching schedule instead (the mode changes
of a recorded log, or "reconfigure at the detected time" for what-if runs).

Causal decision rules (the offline detector of mares_logs/estimation/detector.py, with what
cannot be known causally made conservative):

* no decision before t₀ + ``warmup_s``;
* undecidable while a vertical thruster is commanded below ``idle_force_n`` (its γ is
  unobservable; offline, only idle stretches longer than ``idle_min_s`` count, but a causal
  rule cannot know how long the stretch will last) or while a measurement has been missing
  for more than ``gap_s``;
* ``integrated`` mode: I_k = e^{−Δt/τ_f} I_{k−1} + max(δ_k − δ_thr, 0) Δt with δ_k = 0 on
  undecidable steps, decide when I > I_thr; ``threshold`` mode: decide when δ > δ_thr;
* no decision either where the model is not valid (the offline rules): both (``saturation``)
  thrusters at ``saturation_fraction`` of their limit, |θ̂| > ``max_pitch_rad``, ẑ above
  ``surface_depth_m``;
* identification by :func:`~mares_logs.estimation.detector.identify` at the largest δ within
  ``identify_window_s`` after the decision (the offline detector's ``identify_at = "window"``;
  offline the default reads the whole event, which a closed loop cannot wait for); the switch
  waits for that window (0 s = identify and switch at the decision).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from ..estimation.config import AnalysisConfig, DetectorConfig
from ..estimation.detector import identify
from ..estimation.ekf import AugmentedEKF
from ..vehicle.params import VehicleParams
from .base import Controller
from .degraded_config import MODE_FOR_FAULTY
from .supervision import StepInput, SupervisorDecision


@dataclass(frozen=True)
class Detection:
    thruster: str  # "stern" or "bow"
    detected_s: float
    delta: float  # δ at the switch
    gamma_stern: float  # γ at the largest δ of the identification window
    gamma_bow: float
    mode: str  # the controller mode switched to
    switched_s: float  # time of the switch (detected_s + identify_window_s)

    def to_dict(self) -> dict:
        return {"thruster": self.thruster, "detected_s": self.detected_s, "switched_s": self.switched_s,
                "delta": self.delta, "gamma_stern": self.gamma_stern, "gamma_bow": self.gamma_bow,
                "switched_to": self.mode}


class StreamingDetector:
    """Causal fault decision on δ (eq. 12) from an EKF advanced step by step."""

    def __init__(self, cfg: DetectorConfig | None = None, vertical_limit_n: float = math.inf):
        self.cfg = cfg or DetectorConfig()
        self.vertical_limit_n = float(vertical_limit_n)
        self.reset()

    def reset(self) -> None:
        self.t0 = math.nan
        self.t_prev = math.nan
        self.integral = 0.0
        self.last_seen: dict[str, float] = {}

    def step(self, t: float, delta: float, f_vert_cmd, present: tuple[str, ...],
             theta_rad: float = 0.0, z_m: float = math.inf) -> bool:
        """Advance to t with δ, the vertical commands that acted and the estimated θ, z;
        True = decide a fault now."""
        cfg = self.cfg
        if math.isnan(self.t0):
            self.t0 = self.t_prev = t
        for name in present:
            self.last_seen[name] = t
        gap = any(t - self.last_seen.get(n, self.t0) > cfg.gap_s for n in ("depth_m", "pitch_rad"))
        fs, fb = abs(float(f_vert_cmd[0])), abs(float(f_vert_cmd[1]))
        idle = min(fs, fb) < cfg.idle_force_n
        at_lim = cfg.saturation_fraction * self.vertical_limit_n
        saturated = {"both": fs >= at_lim and fb >= at_lim, "any": fs >= at_lim or fb >= at_lim,
                     "off": False}[cfg.saturation]
        invalid = saturated or abs(theta_rad) > cfg.max_pitch_rad or z_m < cfg.surface_depth_m
        decidable = ((t >= self.t0 + cfg.warmup_s) and not idle and not gap and not invalid
                     and math.isfinite(delta))
        dt = t - self.t_prev
        self.t_prev = t
        if cfg.mode == "threshold":
            return decidable and delta > cfg.delta_threshold
        excess = max(delta - cfg.delta_threshold, 0.0) if decidable else 0.0
        self.integral = self.integral * math.exp(-dt / cfg.forgetting_time_s) + excess * dt
        return decidable and self.integral > cfg.integral_threshold_s


@dataclass
class SupervisorTrace:
    """Per-step record of what the in-loop estimator saw (for reports and tests)."""

    t: list[float] = field(default_factory=list)
    gamma_stern: list[float] = field(default_factory=list)
    gamma_bow: list[float] = field(default_factory=list)
    delta: list[float] = field(default_factory=list)

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: np.asarray(v, float) for k, v in self.__dict__.items()}


class Reconfigurer:
    """EKF + detector in the loop; switches to the degraded controller on a decision.

    ``controllers`` maps the degraded modes ("bow_only", "stern_only") to controller objects
    (built at the edge, e.g. by :func:`mares_logs.control.registry.build_controllers`); each
    must have ``required_surge_mps`` unless ``raise_surge`` is False.
    """

    def __init__(self, vehicle: VehicleParams, controllers: Mapping[str, Controller],
                 analysis: AnalysisConfig | None = None, *, raise_surge: bool = True):
        analysis = analysis or AnalysisConfig()
        self.ekf = AugmentedEKF(vehicle, analysis.ekf)
        self.detector = StreamingDetector(analysis.detector, vehicle.vertical_pair.vertical_limit_n)
        self.controllers = dict(controllers)
        self.raise_surge = raise_surge
        self.trace = SupervisorTrace()
        self.detection: Detection | None = None
        self.detected_s: float | None = None  # decision time (identification follows the window)
        self._best: tuple[float, np.ndarray, np.ndarray] | None = None  # (δ, γ, P_γ) at the largest δ
        self._t_prev = math.nan

    def step(self, inp: StepInput) -> SupervisorDecision | None:
        if self.detection is not None:
            return None  # latched: one reconfiguration per run
        ekf = self.ekf
        y: dict[str, float] = {}
        if inp.depth is not None:
            y["depth_m"] = inp.depth[1]
        if inp.ahrs is not None:
            y["pitch_rad"], y["pitch_rate_rad_s"] = inp.ahrs
        u = inp.surge_mps if math.isfinite(inp.surge_mps) else 0.0
        if math.isnan(self._t_prev):
            if "depth_m" not in y or "pitch_rad" not in y:
                return None  # start the filter on the first full set of measurements
            th0 = y["pitch_rad"]  # the sensor reads z − x_s sin θ: start the CB depth from it
            ekf.reset(z=y["depth_m"] + ekf.x_s * math.sin(th0), theta=th0, q=y["pitch_rate_rad_s"], t=inp.t_s)
        else:
            ekf.predict(inp.t_s - self._t_prev, inp.previous_command_n[2:4], u)
            if y:
                ekf.update(inp.t_s, y)
        self._t_prev = inp.t_s
        delta = ekf.delta
        g = ekf.gamma
        tr = self.trace
        tr.t.append(inp.t_s)
        tr.gamma_stern.append(float(g[0]))
        tr.gamma_bow.append(float(g[1]))
        tr.delta.append(delta)
        cfg = self.detector.cfg
        if self.detected_s is None:
            if not self.detector.step(inp.t_s, delta, inp.previous_command_n[2:4], tuple(y),
                                      float(ekf.x[1]), float(ekf.x[0])):
                return None
            self.detected_s = inp.t_s
        # identify at the largest δ within identify_window_s after the decision (the offline
        # detector's identify_at = "window"): the switch waits for that window
        if self._best is None or delta > self._best[0]:
            self._best = (delta, g, ekf.P_gamma)
        if inp.t_s < self.detected_s + cfg.identify_window_s - 1e-9:
            return None
        d_id, g, p_g = self._best
        thruster = identify(g, p_g, cfg.identification)
        mode = MODE_FOR_FAULTY[thruster]
        ctrl = self.controllers[mode]
        ctrl.reset()
        self.detection = Detection(thruster, self.detected_s, delta, float(g[0]), float(g[1]), mode,
                                   inp.t_s)
        surge = float(ctrl.required_surge_mps) if self.raise_surge else None  # type: ignore[attr-defined]
        return SupervisorDecision(
            controller=ctrl, surge_ref_mps=surge,
            message=(f"fault detected on the {thruster} thruster (δ = {delta:.2f}, γ_s = {g[0]:+.2f}, "
                     f"γ_b = {g[1]:+.2f}): switching to {mode}"
                     + (f", surge reference {surge:g} m/s" if surge is not None else "")))


class ScheduledSupervisor:
    """Switch controllers at given times: ``schedule`` = [(t_s, mode), ...] in time order.

    ``controllers`` maps every scheduled mode to a controller object. With ``raise_surge``
    a switch to a controller that has ``required_surge_mps`` raises the surge reference to it
    (what the vehicle would have done had it reconfigured).
    """

    def __init__(self, schedule, controllers: Mapping[str, Controller], *, raise_surge: bool = False):
        self.schedule = sorted((float(t), str(m)) for t, m in schedule)
        missing = {m for _, m in self.schedule} - set(controllers)
        if missing:
            raise ValueError(f"no controller for scheduled mode(s) {sorted(missing)}")
        self.controllers = dict(controllers)
        self.raise_surge = raise_surge
        self._next = 0

    def step(self, inp: StepInput) -> SupervisorDecision | None:
        if self._next >= len(self.schedule) or inp.t_s + 1e-9 < self.schedule[self._next][0]:
            return None
        while self._next + 1 < len(self.schedule) and inp.t_s + 1e-9 >= self.schedule[self._next + 1][0]:
            self._next += 1  # several switches inside one step: the last one wins
        t_sw, mode = self.schedule[self._next]
        self._next += 1
        if mode == inp.mode:
            return None
        ctrl = self.controllers[mode]
        ctrl.reset()
        surge = getattr(ctrl, "required_surge_mps", None) if self.raise_surge else None
        return SupervisorDecision(controller=ctrl, surge_ref_mps=surge,
                                  message=f"scheduled switch to {mode} (t = {t_sw:.2f} s)")
