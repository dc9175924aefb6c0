"""Automatic reconfiguration inside the closed loop (paper sections III + IV; docs/method.md §3.4).

:class:`Reconfigurer` is a :class:`~mares_logs.control.supervision.Supervisor`: every control
step it runs the augmented EKF causally (predict over the last step with the command that
acted, update with the samples that arrived now: depth at its rate, θ and q at the AHRS
rate) and a streaming form of the detector (:class:`StreamingDetector`, the offline rules of
:mod:`mares_logs.estimation.detector` evaluated causally). What it does with a decision
depends on what the decision would cost:

1. **Normal mode (both vertical thrusters judged, δ of eq. 12).** A decision (I > I_thr in
   ``integrated`` mode) only opens a *confirmation*: switching to one thruster is irreversible
   in a dive (the vehicle must then keep ``required_surge_mps``; the other thruster is never
   judged again), so the switch waits until, over the trailing ``confirm_s`` (``[supervisor]``
   of controller_degraded.toml; ``wave_confirm_s`` when any step of it was wave-affected):

   * the evidence persists: decidable steps with δ > δ_thr cover ≥ ``min_evidence_fraction``
     of the window;
   * it agrees: ≥ ``min_agreement`` of that evidence time, each estimate read on its own by
     :func:`~mares_logs.estimation.detector.identify`, points at the same thruster;
   * the loss is one the two-thruster controller should not fly with: the identified
     thruster's γ (from the window's last evidence estimate, the offline ``identify_at =
     "last"`` rule restricted to the window) has its 95 % lower bound ≥ ``min_switch_gamma``.

   Then it switches to the one-thruster controller that does without it (faulty stern →
   ``bow_only``, faulty bow → ``stern_only``) and raises the surge reference to that mode's
   ``required_surge_mps``. If the decision statistic falls back below its threshold first,
   the decision is dropped and logged ("not confirmed").

2. **One-thruster mode (the active thruster i judged alone).** The disabled thruster is idle,
   so δ of eq. 12 no longer says anything; the measure is the active thruster's own
   δ₁ = |γ_i| / √P_ii (eq. 12 with the idle thruster's entries removed, same f_λ = √, same
   δ_thr, I_thr and rules except saturation: a dead active thruster is commanded at its limit
   by design, and that is the evidence). δ₁ has no
   difference to cancel common-mode model errors, and at the constant trim command of
   one-thruster flight γ_i and the heave bias are nearly collinear (docs/method.md pitfall 2):
   measured in waves ×2, γ_b of a healthy bow drifted to 0.63 (δ₁ = 10). So a second fault
   also needs the consequence it is about: the depth lost, |reading − z_d| >
   ``lost_depth_error_m`` for ``lost_depth_s`` (before the mission failsafe's 2 m for 10 s).
   A confirmed second fault means the active thruster is failing too:

   * if the disabled thruster j was **shown faulty** (its confirmation window had no
     wave-affected step and γ_j's 95 % lower bound was ≥ ``shown_faulty_gamma``), both are
     lost: abort to the surface (:class:`~mares_logs.control.abort.ThrustersOff`; the vehicle
     is positively buoyant);
   * otherwise the first switch may have been wrong (evidence taken in waves, or a marginal
     loss): switch to the one-thruster mode that uses j again;
   * a fault after that aborts.

Causal decision rules, against the offline detector's (``[detector]`` of analysis.toml, the
same keys):

* warm-up, missing measurements (``gap_s``), saturation (``saturation``,
  ``saturation_fraction``), |θ̂| > ``max_pitch_rad``: as offline;
* surface: ẑ above ``surface_depth_m`` **and for ``surface_settle_s`` after it**, as offline;
* idle: undecidable while a judged thruster is commanded below ``idle_force_n``; offline only
  idle stretches longer than ``idle_min_s`` count, but a causal rule cannot know how long the
  stretch will last, so the loop is stricter;
* wave-affected (:class:`WaveIndicator`: ẑ above ``wave_depth_m`` and the causal wave-band RMS
  of the normalised depth innovation above ``wave_innovation_rms``, held ``wave_hold_s``; the
  offline :func:`~mares_logs.estimation.detector.wave_affected_mask` evaluated step by step):
  offline this makes a stretch undecidable; **in the loop it lengthens the confirmation
  instead** (``wave_confirm_s``) and marks the evidence as "not shown faulty". Why not as
  offline: the paper's own scenario (z_d = 0.7 m in waves) is wave-affected from t = 7.9 s to
  the end (measured, offline detector on ``paper_bow_only_z070``): with the offline rule the
  vehicle would never reconfigure after its stern died, which is the case the paper's
  method exists for;
* ``integrated`` mode: I_k = e^{−Δt/τ_f} I_{k−1} + max(δ_k − δ_thr, 0) Δt with δ_k = 0 on
  undecidable steps, decide when I > I_thr; ``threshold`` mode: decide when δ > δ_thr.

Every decision, switch, dropped decision and abort is a message event in the log.

:class:`ScheduledSupervisor` replays a given switching schedule instead (the mode changes
of a recorded log, or "reconfigure at the detected time" for what-if runs).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from ..estimation.config import AnalysisConfig, DetectorConfig
from ..estimation.detector import THRUSTERS, Z95, identify
from ..estimation.ekf import AugmentedEKF
from ..vehicle.params import VehicleParams
from .abort import ThrustersOff
from .base import Controller
from .degraded_config import MODE_FOR_FAULTY, SupervisorSettings
from .supervision import StepInput, SupervisorDecision

#: the thruster a one-thruster mode keeps (index into THRUSTERS = ("stern", "bow"))
_ACTIVE_OF_MODE = {"bow_only": 1, "stern_only": 0}


@dataclass(frozen=True)
class Detection:
    thruster: str  # "stern" or "bow"
    detected_s: float
    delta: float  # δ at the switch
    gamma_stern: float  # γ of the estimate the thruster was identified from
    gamma_bow: float
    mode: str  # the controller mode switched to
    switched_s: float  # time of the switch (after the confirmation window)

    def to_dict(self) -> dict:
        return {"thruster": self.thruster, "detected_s": self.detected_s, "switched_s": self.switched_s,
                "delta": self.delta, "gamma_stern": self.gamma_stern, "gamma_bow": self.gamma_bow,
                "switched_to": self.mode}


class WaveIndicator:
    """Causal, sample-by-sample form of :func:`~mares_logs.estimation.detector.wave_band_rms` and
    :func:`~mares_logs.estimation.detector.wave_affected_mask`: 2nd-order Butterworth band-pass of
    the normalised depth innovation ν_z/√S_z (the same design and transposed direct form II), a
    trailing RMS over ``wave_window_s``, nothing said for the first quarter window; wave-affected
    while ẑ < ``wave_depth_m`` and the RMS > ``wave_innovation_rms``, held ``wave_hold_s``. The
    sample rate is the depth sensor's, read from its first two samples (offline: the median)."""

    def __init__(self, cfg: DetectorConfig):
        self.cfg = cfg
        self.sos: np.ndarray | None = None
        self.zi = np.zeros((2, 2))
        self.t_first = math.nan
        self.buf: deque[float] = deque()
        self.acc = 0.0
        self.rms = math.nan
        self.n = 0
        self.hold_until = -math.inf
        self._pending: float | None = None

    def add(self, t: float, v: float) -> None:
        """A new normalised depth innovation v at t."""
        cfg = self.cfg
        if self.sos is None:
            if math.isnan(self.t_first):
                self.t_first, self._pending = t, v
                return
            from ..estimation.bandpass import butter2_bandpass_sos

            fs = 1.0 / max(t - self.t_first, 1e-6)
            hi = min(cfg.wave_band_high_hz, 0.45 * fs)
            if not hi > cfg.wave_band_low_hz:
                self.sos = np.zeros((0, 6))
                return
            self.sos = butter2_bandpass_sos(cfg.wave_band_low_hz, hi, fs)
            self.n = max(int(round(cfg.wave_window_s * fs)), 1)
            self._filter(self._pending)
        if self.sos.shape[0]:
            self._filter(v)

    def _filter(self, x: float) -> None:
        sos, zi = self.sos, self.zi
        cur = x
        for s in range(sos.shape[0]):
            new = sos[s, 0] * cur + zi[s, 0]
            zi[s, 0] = sos[s, 1] * cur - sos[s, 4] * new + zi[s, 1]
            zi[s, 1] = sos[s, 2] * cur - sos[s, 5] * new
            cur = new
        self.buf.append(cur * cur)
        self.acc += cur * cur
        if len(self.buf) > self.n:
            self.acc -= self.buf.popleft()
        k = len(self.buf)
        self.rms = math.sqrt(max(self.acc, 0.0) / k) if k > max(self.n // 4, 1) else math.nan

    def affected(self, t: float, z_m: float) -> bool:
        cfg = self.cfg
        if cfg.wave_depth_m <= 0:
            return False
        now = z_m < cfg.wave_depth_m and math.isfinite(self.rms) and self.rms > cfg.wave_innovation_rms
        if now:
            self.hold_until = t + cfg.wave_hold_s
            return True
        return t < self.hold_until


class StreamingDetector:
    """Causal fault decision from an EKF advanced step by step (the rules of the module doc).

    ``judged`` are the indices (0 = stern, 1 = bow) of the thrusters whose commands the idle and
    saturation rules look at: both in normal mode, the active one in a one-thruster mode."""

    def __init__(self, cfg: DetectorConfig | None = None, vertical_limit_n: float = math.inf):
        self.cfg = cfg or DetectorConfig()
        self.vertical_limit_n = float(vertical_limit_n)
        self.reset()

    def reset(self) -> None:
        self.t0 = math.nan
        self.t_prev = math.nan
        self.integral = 0.0
        self.last_seen: dict[str, float] = {}
        self.surface_until = -math.inf
        self.waves = WaveIndicator(self.cfg)
        self.decidable = False
        self.wave_affected = False

    def rearm(self) -> None:
        """Forget the accumulated evidence (after a switch or a dropped decision)."""
        self.integral = 0.0

    def step(self, t: float, delta: float, f_vert_cmd, present: tuple[str, ...],
             theta_rad: float = 0.0, z_m: float = math.inf, depth_innovation: float | None = None,
             judged: tuple[int, ...] = (0, 1)) -> bool:
        """Advance to t with δ, the vertical commands that acted, the estimated θ, z and the new
        normalised depth innovation (None: no depth sample now); True = decide a fault now.
        ``self.decidable`` and ``self.wave_affected`` say what the rules found at t."""
        cfg = self.cfg
        if math.isnan(self.t0):
            self.t0 = self.t_prev = t
        for name in present:
            self.last_seen[name] = t
        if depth_innovation is not None and math.isfinite(depth_innovation):
            self.waves.add(t, depth_innovation)
        gap = any(t - self.last_seen.get(n, self.t0) > cfg.gap_s for n in ("depth_m", "pitch_rad"))
        f = [abs(float(f_vert_cmd[i])) for i in judged]
        idle = min(f) < cfg.idle_force_n
        at_lim = cfg.saturation_fraction * self.vertical_limit_n
        sat = [v >= at_lim for v in f]
        # one judged thruster (one-thruster mode): no saturation rule. Offline it marks "no pitch
        # authority left" with two thrusters; with one, a dead active thruster is commanded at its
        # limit by design, and that is the evidence
        saturated = len(f) > 1 and {"both": all(sat), "any": any(sat), "off": False}[cfg.saturation]
        if z_m < cfg.surface_depth_m:
            self.surface_until = t + cfg.surface_settle_s
        surface = t < self.surface_until
        invalid = saturated or abs(theta_rad) > cfg.max_pitch_rad or surface
        self.wave_affected = self.waves.affected(t, z_m)
        decidable = ((t >= self.t0 + cfg.warmup_s) and not idle and not gap and not invalid
                     and math.isfinite(delta))
        self.decidable = decidable
        dt = t - self.t_prev
        self.t_prev = t
        if cfg.mode == "threshold":
            return decidable and delta > cfg.delta_threshold
        excess = max(delta - cfg.delta_threshold, 0.0) if decidable else 0.0
        self.integral = self.integral * math.exp(-dt / cfg.forgetting_time_s) + excess * dt
        return decidable and self.integral > cfg.integral_threshold_s

    def above(self, delta: float) -> bool:
        """The decision statistic is above its threshold (the decision still stands)."""
        cfg = self.cfg
        if cfg.mode == "threshold":
            return delta > cfg.delta_threshold
        return self.integral > cfg.integral_threshold_s


@dataclass
class SupervisorTrace:
    """Per-step record of what the in-loop estimator saw (for reports and tests)."""

    t: list[float] = field(default_factory=list)
    gamma_stern: list[float] = field(default_factory=list)
    gamma_bow: list[float] = field(default_factory=list)
    delta: list[float] = field(default_factory=list)  # the judged measure (δ, or δ₁ in one-thruster mode)
    decidable: list[bool] = field(default_factory=list)
    wave_affected: list[bool] = field(default_factory=list)

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: np.asarray(v, float) for k, v in self.__dict__.items()}


@dataclass(frozen=True)
class _Evidence:
    t: float
    dt: float
    evidence: bool  # decidable and measure > δ_thr
    choice: int  # index into THRUSTERS the estimate points at on its own
    wave: bool


class Reconfigurer:
    """EKF + detector in the loop; confirmed decisions switch controllers (module doc).

    ``controllers`` maps the degraded modes ("bow_only", "stern_only") to controller objects
    (built at the edge, e.g. by :func:`mares_logs.control.registry.build_controllers`); each
    has ``required_surge_mps`` (used unless ``raise_surge`` is False). ``settings`` default:
    the ``[supervisor]`` defaults of controller_degraded.toml.
    """

    def __init__(self, vehicle: VehicleParams, controllers: Mapping[str, Controller],
                 analysis: AnalysisConfig | None = None, *, raise_surge: bool = True,
                 settings: SupervisorSettings | None = None):
        analysis = analysis or AnalysisConfig()
        self.ekf = AugmentedEKF(vehicle, analysis.ekf)
        self.detector = StreamingDetector(analysis.detector, vehicle.vertical_pair.vertical_limit_n)
        self.settings = settings or SupervisorSettings()
        self.controllers = dict(controllers)
        self.raise_surge = raise_surge
        self.trace = SupervisorTrace()
        self.detection: Detection | None = None  # the first switch
        self.detected_s: float | None = None  # decision time of the pending confirmation
        self.actions: list[tuple[float, str]] = []  # (t, what): switches, dropped decisions, aborts
        self.mode = "normal"  # the mode the supervisor put the vehicle in ("aborted" after an abort)
        self.shown_faulty: dict[str, bool] = {}  # thrusters switched off -> shown faulty?
        self._window: deque[_Evidence] = deque()
        self._last_est: tuple[np.ndarray, np.ndarray] | None = None  # (γ, P_γ) of the last evidence step
        self._t_prev = math.nan
        self._err_since = math.nan  # since when |depth reading − z_d| > lost_depth_error_m

    # -- measures ----------------------------------------------------------------------------
    def _measure(self, g: np.ndarray, p_g: np.ndarray) -> tuple[float, int]:
        """(δ or δ₁, the thruster the estimate points at)."""
        if self.mode == "normal":
            return self.ekf.delta, THRUSTERS.index(identify(g, p_g, self.detector.cfg.identification))
        i = _ACTIVE_OF_MODE[self.mode]
        return abs(float(g[i])) / math.sqrt(max(float(p_g[i, i]), 1e-30)), i

    def _judged(self) -> tuple[int, ...]:
        return (0, 1) if self.mode == "normal" else (_ACTIVE_OF_MODE[self.mode],)

    # -- the step ----------------------------------------------------------------------------
    def step(self, inp: StepInput) -> SupervisorDecision | None:
        if self.mode == "aborted" or inp.mode == ThrustersOff.mode:
            return None  # aborted (here or by the mission's failsafe): nothing left to reconfigure
        ekf = self.ekf
        y: dict[str, float] = {}
        if inp.depth is not None:
            y["depth_m"] = inp.depth[1]
        if inp.ahrs is not None:
            y["pitch_rad"], y["pitch_rate_rad_s"] = inp.ahrs
        u = inp.surge_mps if math.isfinite(inp.surge_mps) else 0.0
        v_depth = None
        if math.isnan(self._t_prev):
            if "depth_m" not in y or "pitch_rad" not in y:
                return None  # start the filter on the first full set of measurements
            th0 = y["pitch_rad"]  # the sensor reads z − x_s sin θ: start the CB depth from it
            ekf.reset(z=y["depth_m"] + ekf.x_s * math.sin(th0), theta=th0, q=y["pitch_rate_rad_s"], t=inp.t_s)
        else:
            ekf.predict(inp.t_s - self._t_prev, inp.previous_command_n[2:4], u)
            if y:
                up = ekf.update(inp.t_s, y)
                if "depth_m" in y and up.innovation_var[0] > 0:
                    v_depth = float(up.innovation[0] / math.sqrt(up.innovation_var[0]))
        if inp.depth is not None:  # since when the depth reading is off its reference (one-thruster rule)
            if abs(inp.depth[1] - inp.reference.depth_m) > self.settings.lost_depth_error_m:
                if math.isnan(self._err_since):
                    self._err_since = inp.t_s
            else:
                self._err_since = math.nan
        dt = 0.0 if math.isnan(self._t_prev) else inp.t_s - self._t_prev
        self._t_prev = inp.t_s
        g, p_g = ekf.gamma, ekf.P_gamma
        measure, choice = self._measure(g, p_g)
        det = self.detector
        decided = det.step(inp.t_s, measure, inp.previous_command_n[2:4], tuple(y), float(ekf.x[1]),
                           float(ekf.x[0]), v_depth, self._judged())
        tr = self.trace
        tr.t.append(inp.t_s)
        tr.gamma_stern.append(float(g[0]))
        tr.gamma_bow.append(float(g[1]))
        tr.delta.append(measure)
        tr.decidable.append(det.decidable)
        tr.wave_affected.append(det.wave_affected)
        # the trailing evidence window (kept for the longest confirmation)
        s = self.settings
        ev = det.decidable and measure > det.cfg.delta_threshold
        self._window.append(_Evidence(inp.t_s, dt, ev, choice, det.wave_affected))
        while self._window and self._window[0].t < inp.t_s - s.wave_confirm_s - 1e-9:
            self._window.popleft()
        if ev:
            self._last_est = (g, p_g)
        if self.detected_s is None:
            if decided:
                self.detected_s = inp.t_s
            return None
        return self._confirm(inp, measure)

    def _confirm(self, inp: StepInput, measure: float) -> SupervisorDecision | None:
        s, det, t = self.settings, self.detector, inp.t_s
        t_d = self.detected_s
        assert t_d is not None
        if not det.above(measure):  # the evidence faded before it was confirmed: drop the decision
            self.detected_s = None
            det.rearm()
            msg = f"fault decision at t = {t_d:.2f} s not confirmed ({self._why_not}): no reconfiguration"
            self.actions.append((t, "dropped"))
            return SupervisorDecision(message=msg)
        since = [e for e in self._window if e.t > t_d - 1e-9]
        wave = any(e.wave for e in since)
        win_s = s.wave_confirm_s if wave else s.confirm_s
        if t < t_d + win_s - 1e-9:
            self._why_not = "evidence faded within the confirmation window"
            return None
        win = [e for e in self._window if e.t > t - win_s + 1e-9]
        wave = any(e.wave for e in win)
        total = sum(e.dt for e in win) or 1e-9
        evid = [e for e in win if e.evidence]
        ev_s = sum(e.dt for e in evid)
        if ev_s < s.min_evidence_fraction * total or self._last_est is None:
            self._why_not = f"evidence {ev_s:.2f} s of {total:.2f} s"
            return None
        g, p_g = self._last_est
        if self.mode == "normal":
            who = THRUSTERS.index(identify(g, p_g, det.cfg.identification))
        else:
            who = _ACTIVE_OF_MODE[self.mode]
        agree = sum(e.dt for e in evid if e.choice == who) / max(ev_s, 1e-9)
        lo = float(g[who]) - Z95 * math.sqrt(max(float(p_g[who, who]), 0.0))
        if self.mode != "normal" and not (t - self._err_since >= s.lost_depth_s - 1e-9):
            self._why_not = (f"depth held (|depth − z_d| ≤ {s.lost_depth_error_m:g} m within the last "
                             f"{s.lost_depth_s:g} s)")
            return None
        if agree < s.min_agreement:
            self._why_not = f"agreement {agree:.2f} < {s.min_agreement:g}"
            return None
        if lo < s.min_switch_gamma:
            self._why_not = (f"γ_{THRUSTERS[who]} = {float(g[who]):+.2f}, 95 % lower bound {lo:+.2f} "
                             f"< min_switch_gamma = {s.min_switch_gamma:g}")
            return None
        return self._act(inp, THRUSTERS[who], g, lo, wave, measure)

    _why_not = "evidence faded within the confirmation window"

    def _act(self, inp: StepInput, thruster: str, g: np.ndarray, lo: float, wave: bool,
             measure: float) -> SupervisorDecision:
        s, t = self.settings, inp.t_s
        t_d = self.detected_s
        self.detected_s = None
        self.detector.rearm()
        self._window.clear()
        self._last_est = None
        shown = (not wave) and lo >= s.shown_faulty_gamma
        what = (f"fault confirmed on the {thruster} thruster (decided t = {t_d:.2f} s, measure {measure:.2f}, "
                f"γ_s = {g[0]:+.2f}, γ_b = {g[1]:+.2f}, γ_{thruster[0]} 95 % lower bound {lo:+.2f}"
                f"{', in waves' if wave else ''})")
        if self.mode == "normal":
            new = MODE_FOR_FAULTY[thruster]
        else:
            other = THRUSTERS[1 - THRUSTERS.index(thruster)]  # the thruster switched off earlier
            if self.shown_faulty.get(other, True) or len(self.shown_faulty) >= 2:
                self.mode = "aborted"
                self.actions.append((t, "abort"))
                why = ("it was shown faulty" if len(self.shown_faulty) < 2
                       else "both thrusters have been switched off once")
                return SupervisorDecision(controller=ThrustersOff(), message=(
                    f"{what}; the {other} thruster is off because {why}: abort to the surface, thrusters off"))
            new = MODE_FOR_FAULTY[thruster]  # the mode that uses the other thruster again
            what += f"; the {other} thruster was never shown faulty: switching back to it"
        self.shown_faulty[thruster] = shown
        ctrl = self.controllers[new]
        ctrl.reset()
        if self.detection is None:
            assert t_d is not None
            self.detection = Detection(thruster, t_d, measure, float(g[0]), float(g[1]), new, t)
        self.mode = new
        self.actions.append((t, new))
        surge = float(ctrl.required_surge_mps) if self.raise_surge else None  # type: ignore[attr-defined]
        return SupervisorDecision(controller=ctrl, surge_ref_mps=surge, message=(
            f"{what}: switching to {new}" + (f", surge reference {surge:g} m/s" if surge is not None else "")))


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
