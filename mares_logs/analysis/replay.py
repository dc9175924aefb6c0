"""Replay a recorded dive in the simulator with a chosen controller, and compare.

From a recorded :class:`~mares_logs.frame.Frame` (:func:`replay_mission`):

* start t₀ = the first time with both a depth and a pitch sample; initial state
  z₀ = reading + x_s sin θ₀ (so the simulated nose sensor reads what the log read), θ₀ from
  the AHRS, w = q = 0, u₀ = the first surge sample (0 if none);
* references held (zero-order) on a ``reference_grid_s`` grid: ``depth_ref_m`` (if the log
  has none, the recorded depth itself, noted), ``pitch_ref_rad`` (0 if none),
  ``surge_ref_mps`` (else the recorded ``surge_mps``, noted; else 0);
* thruster health (``health``): ``healthy`` (no fault) or ``detected``: the EKF + detector
  run over the log (:func:`~mares_logs.estimation.fdi.run_fdi`) and each event becomes a plant
  fault from its onset, with the γ of the estimate it was identified from (0.9 ≤ γ ≤ 1.1: dead,
  γ > 1.1: reversed, 0 < γ < 0.9: partial loss; γ ≤ 0 is not a loss: skipped, noted).

Controllers (:func:`replay`): a fixed one (``normal``, ``bow_only``, ``stern_only``; a
degraded one runs with the surge reference raised to at least its mode's required speed),
or ``as_recorded``: start in the logged mode and switch at the logged mode changes
(:class:`~mares_logs.control.reconfigure.ScheduledSupervisor`); a log without a ``mode``
column switches at the detected fault instead. What-if (``what_if=True``): the same
replay, plus a second run that keeps the logged start mode and reconfigures at the detected
time of the first fault event (faulty stern → bow_only, bow → stern_only, surge raised):
what reconfiguring would have done on a vehicle that did not.

The simulated frame is put on the recorded log's time axis (t_s shifted by t₀) and
compared with :func:`~mares_logs.analysis.compare.compare_frames`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from .. import config
from ..control.base import Controller
from ..control.degraded_config import MODE_FOR_FAULTY, DegradedConfig, load_degraded_config
from ..control.normal import NormalGains, load_gains
from ..control.reconfigure import ScheduledSupervisor
from ..control.registry import CONTROLLERS, build_controllers
from ..errors import AnalysisError, ConfigError, MissingChannelError
from ..estimation.config import AnalysisConfig, load_analysis_config
from ..estimation.fdi import FdiResult
from ..estimation.verdict import Verdict
from ..frame import Frame
from ..sim.closed_loop import SimResult, simulate
from ..sim.faults import Fault
from ..sim.mission import Mission, ReferenceProfile
from ..vehicle.dynamics import VerticalModel
from ..vehicle.params import VehicleParams
from .compare import CompareConfig, Comparison, compare_frames

DEFAULT_REPLAY_FILE = "replay.toml"
CHOICES = ("normal", "bow_only", "stern_only", "as_recorded")
HEALTH = ("healthy", "detected")
WHAT_IF_SWITCH = ("supervisor", "detection")
SCHEDULABLE = set(CONTROLLERS)  # logged modes a schedule can switch to ("other" is not one)


@dataclass(frozen=True)
class ReplaySettings:
    health: str = "detected"
    control_dt_s: float = 0.02
    reference_grid_s: float = 0.1
    seed: int = 0
    max_duration_s: float = 7200.0
    # what-if: when the simulated vehicle switches to the one-thruster controller. "supervisor":
    # at the detection + [detector] identify_window_s, as the in-loop Reconfigurer does (it waits
    # for its identification window); "detection": at the detection instant
    what_if_switch: str = "supervisor"

    def __post_init__(self):
        if self.what_if_switch not in WHAT_IF_SWITCH:
            raise ValueError(f"what_if_switch must be one of {list(WHAT_IF_SWITCH)}, is {self.what_if_switch!r}")
        if self.health not in HEALTH:
            raise ValueError(f"health must be one of {list(HEALTH)}, is {self.health!r}")
        if not 0 < self.control_dt_s <= 0.1:
            raise ValueError("control_dt_s must be in (0, 0.1]")
        if not self.reference_grid_s >= self.control_dt_s:
            raise ValueError("reference_grid_s must be >= control_dt_s")
        if not self.max_duration_s > 0:
            raise ValueError("max_duration_s must be > 0")


@dataclass(frozen=True)
class FitSettings:
    """When a replay is said not to describe the log (``[fit]`` of replay.toml): both loops track
    the same reference, so tracking RMSE stays small even with a wrong model; the thrust the
    simulated controller needed against what the recorded one commanded shows the mismatch."""

    max_residual_rms_n: float = 2.0  # RMS(recorded − simulated command) [N]
    max_residual_mean_n: float = 1.0  # |mean(recorded − simulated command)| [N]: a constant load the model lacks

    def __post_init__(self):
        config.require_positive(self, ["max_residual_rms_n", "max_residual_mean_n"])


@dataclass(frozen=True)
class ReplayConfig:
    replay: ReplaySettings = field(default_factory=ReplaySettings)
    compare: CompareConfig = field(default_factory=CompareConfig)
    fit: FitSettings = field(default_factory=FitSettings)
    source: str = ""


def load_replay_config(path: str | Path | None = None) -> ReplayConfig:
    return config.load(ReplayConfig, path, default_file=DEFAULT_REPLAY_FILE, record_source=True)


#: A mission built from a log is a plain :class:`Mission` (it starts at the logged pitch through
#: ``Mission.initial_pitch_rad``); the name is kept for callers.
ReplayMission = Mission


@dataclass
class ReplayInputs:
    mission: ReplayMission
    t0_s: float  # recorded time of the simulation's t = 0
    start_mode: str  # logged mode at t0 ("normal" if unknown)
    mode_changes: list[tuple[float, str]]  # logged (recorded t, mode) after t0
    faults: list[dict]  # plant faults injected (recorded time axis)
    detections: list[dict]  # the detector's events on the log (recorded time axis)
    notes: list[str]
    detector_ran: bool = False
    verdict: Verdict | None = None  # the FDI stage's verdict on the log (health "detected")


def _source(frame: Frame) -> str:
    return frame.meta.source_path or "frame"


def _held_on(t_grid: np.ndarray, ts: np.ndarray, v: np.ndarray) -> np.ndarray:
    i = np.searchsorted(ts, t_grid, side="right") - 1
    return v[np.clip(i, 0, ts.size - 1)]


def _fault_from_event(ev, t0: float, notes: list[str]) -> Fault | None:
    g = float(ev.gamma)
    onset = max(float(ev.onset_s) - t0, 0.0)
    if not math.isfinite(g) or g <= 0:
        notes.append(f"{ev.thruster} event at {ev.detected_s:.1f} s has γ = {g:.2f} ≤ 0 (not a loss): "
                     "not injected")
        return None
    if 0.9 <= g <= 1.1:
        return Fault(ev.thruster, "dead", onset)
    if g > 1.1:
        return Fault(ev.thruster, "reversed", onset, gamma=g)
    return Fault(ev.thruster, "loss", onset, gamma=g)


def replay_mission(frame: Frame, vehicle: VehicleParams, rcfg: ReplayConfig | None = None,
                   analysis: AnalysisConfig | None = None, progress=None,
                   fdi: FdiResult | None = None) -> ReplayInputs:
    """The simulation a recorded log asks for (see the module doc)."""
    rcfg = rcfg or load_replay_config()
    st = rcfg.replay
    src = _source(frame)
    notes: list[str] = []
    td, zd = frame.series("depth_m")
    tp, pp = frame.series("pitch_rad")
    if td.size == 0 or tp.size == 0:
        missing = [c for c, t in (("depth_m", td), ("pitch_rad", tp)) if t.size == 0]
        raise MissingChannelError(f"{src}: cannot replay without {' and '.join(missing)} samples")
    t0 = float(max(td[0], tp[0]))
    t_end = float(frame.t[-1])
    if t_end - t0 > st.max_duration_s:
        notes.append(f"log is {t_end - t0:.0f} s long: replay limited to max_duration_s = "
                     f"{st.max_duration_s:g} s")
        t_end = t0 + st.max_duration_s
    if t_end - t0 < 10 * st.control_dt_s:
        raise AnalysisError(f"{src}: only {t_end - t0:.3f} s with depth and pitch: nothing to replay")
    theta0 = float(_held_on(np.array([t0]), tp, pp)[0])
    z_read0 = float(_held_on(np.array([t0]), td, zd)[0])
    z0 = z_read0 + vehicle.sensors.depth_x_m * math.sin(theta0)

    grid = np.arange(t0, t_end + 1e-9, st.reference_grid_s)
    tr, zr = frame.series("depth_ref_m")
    if tr.size == 0:
        tr, zr = td, zd
        notes.append("no depth_ref_m in the log: the recorded depth is used as the depth reference")
    ref_depth = _held_on(grid, tr, zr)
    tpr, pr = frame.series("pitch_ref_rad")
    ref_pitch = _held_on(grid, tpr, pr) if tpr.size else np.zeros(grid.size)
    tu, ur = frame.series("surge_ref_mps")
    if tu.size == 0:
        tu, ur = frame.series("surge_mps")
        if tu.size:
            notes.append("no surge_ref_mps in the log: the recorded surge speed is used as the "
                         "surge reference")
        else:
            notes.append("no surge speed in the log: surge reference 0 m/s")
    ref_surge = _held_on(grid, tu, ur) if tu.size else np.zeros(grid.size)
    ts_, us_ = frame.series("surge_mps")
    u0 = float(_held_on(np.array([t0]), ts_, us_)[0]) if ts_.size else 0.0

    faults: list[Fault] = []
    detections: list[dict] = []
    ran = False
    verdict: Verdict | None = None
    if st.health == "detected":
        if fdi is None:
            from ..estimation.fdi import run_fdi

            try:
                fdi = run_fdi(frame, vehicle, analysis or load_analysis_config(), progress=progress)
            except MissingChannelError as exc:
                notes.append(f"thruster health: the detector cannot run on this log ({exc}); "
                             "healthy thrusters assumed")
        if fdi is not None:
            ran, verdict = True, fdi.verdict
            if verdict.untrusted_events:
                notes.append(f"thruster health: the FDI verdict is {verdict.kind.replace('_', ' ')}, so its "
                             f"{len(verdict.untrusted_events)} event(s) are not trusted: healthy thrusters assumed")
        seen = set()
        for ev in (fdi.detection.events if fdi is not None and not verdict.untrusted_events else []):
            detections.append(ev.to_dict())
            if ev.thruster in seen:
                notes.append(f"second {ev.thruster} event at {ev.detected_s:.1f} s: "
                             "only the first is injected")
                continue
            f = _fault_from_event(ev, t0, notes)
            if f is not None:
                faults.append(f)
                seen.add(ev.thruster)

    tm, mv = frame.series("mode")
    start_mode, changes = "normal", []
    if tm.size:
        before = mv[tm <= t0]
        start_mode = str(before[-1]) if before.size else str(mv[0])
        after = tm > t0
        last = start_mode
        for t, m in zip(tm[after], mv[after]):
            if str(m) != last:
                changes.append((float(t), str(m)))
                last = str(m)
        skipped = [m for _, m in changes if m not in SCHEDULABLE]
        if skipped:
            notes.append(f"{len(skipped)} logged mode change(s) to modes the simulator has no controller for "
                         f"({sorted(set(skipped))}): ignored")
        changes = [(t, m) for t, m in changes if m in SCHEDULABLE]
    if start_mode not in SCHEDULABLE:
        notes.append(f"logged mode at the start is {start_mode!r}: starting with the normal controller")
        start_mode = "normal"

    vd = vehicle.sensors
    mission = ReplayMission(
        name=f"replay of {Path(src).name}", duration_s=float(grid[-1] - t0), seed=st.seed,
        control_dt_s=st.control_dt_s, initial_depth_m=z0, initial_surge_mps=max(u0, 0.0),
        initial_pitch_rad=theta0,
        reference=ReferenceProfile(tuple(grid - t0), tuple(ref_depth), tuple(ref_surge), tuple(ref_pitch)),
        faults=tuple(faults),
        description=f"replay of {src} from t = {t0:.3f} s (depth sensor x = {vd.depth_x_m:g} m)",
    )
    fault_d = [{**config.to_dict(f), "onset_s": f.onset_s + t0} for f in faults]
    return ReplayInputs(mission, t0, start_mode, changes, fault_d, detections, notes, ran, verdict)


def shift_frame(frame: Frame, dt_s: float, source: str = "") -> Frame:
    """The same frame with every time (data and events) shifted by dt_s."""
    data = frame.data.copy()
    data["t_s"] = data["t_s"] + dt_s
    ev = frame.events.copy()
    if len(ev):
        ev["t_s"] = ev["t_s"] + dt_s
    return replace(frame, data=data, events=ev,
                   meta=replace(frame.meta, source_format="simulation (replay)", source_path=source))


@dataclass(frozen=True)
class ThrustResidual:
    """Recorded − simulated command of one thruster over the replay, at the recorded samples."""

    thruster: str
    n: int
    mean_n: float  # [N]: a constant load the model lacks (buoyancy, trim) shows here
    rms_n: float  # [N]
    recorded_rms_n: float  # RMS of the recorded command [N], the scale of rms_n

    def to_dict(self) -> dict:
        return {"thruster": self.thruster, "n": self.n, "mean_n": self.mean_n, "rms_n": self.rms_n,
                "recorded_rms_n": self.recorded_rms_n}


@dataclass(frozen=True)
class ReplayFit:
    """Does the replay describe the log: ``fits``, ``does_not_fit`` or ``unknown`` (and why)."""

    verdict: str
    reasons: tuple[str, ...]
    residuals: tuple[ThrustResidual, ...]

    def to_dict(self) -> dict:
        return {"verdict": self.verdict, "reasons": list(self.reasons),
                "thrust_residuals": [r.to_dict() for r in self.residuals]}


def thrust_residuals(recorded: Frame, simulated: Frame, thrusters: tuple[str, ...] = ("stern", "bow")
                     ) -> tuple[ThrustResidual, ...]:
    """Per vertical thruster: mean and RMS of recorded − simulated command (simulated
    interpolated to the recorded sample times inside the simulated span)."""
    out = []
    lo, hi = float(simulated.t[0]), float(simulated.t[-1])
    for th in thrusters:
        col = f"thrust_{th}_n"
        tr, xr = recorded.series(col)
        ts, xs = simulated.series(col)
        inside = (tr >= lo) & (tr <= hi)
        if not inside.any() or ts.size == 0:
            continue
        r = xr[inside] - np.interp(tr[inside], ts, xs)
        out.append(ThrustResidual(th, int(r.size), float(np.mean(r)), float(np.sqrt(np.mean(r * r))),
                                  float(np.sqrt(np.mean(xr[inside] ** 2)))))
    return tuple(out)


def judge_fit(recorded: Frame, residuals: tuple[ThrustResidual, ...], verdict: Verdict | None,
              cfg: FitSettings) -> ReplayFit:
    """The replay's model-fit verdict (:class:`FitSettings`); the FDI stage's model mismatch wins."""
    reasons = []
    if verdict is not None and verdict.model_mismatch:
        reasons.append(f"the FDI stage's verdict on this log is MODEL MISMATCH ({'; '.join(verdict.reasons)})")
    missing = [th for th in ("stern", "bow") if not recorded.has(f"thrust_{th}_n")]
    if missing:
        present = sorted(c for c in recorded.columns_present() if c.startswith("thrust_") and c.endswith("_n"))
        reasons.append(f"the log records no command for the vehicle file's {' and '.join(missing)} thruster(s) "
                       f"(it has {', '.join(present) or 'no thrust columns'}): the simulated commands cannot be "
                       "checked against it, and depth/pitch RMSE only say that both loops follow the same "
                       "reference")
        return ReplayFit("does_not_fit" if verdict is not None and verdict.model_mismatch else "unknown",
                         tuple(reasons), residuals)
    for r in residuals:
        if r.rms_n > cfg.max_residual_rms_n:
            reasons.append(f"{r.thruster} command residual RMS {r.rms_n:.2f} N (limit {cfg.max_residual_rms_n:g} N)")
        if abs(r.mean_n) > cfg.max_residual_mean_n:
            reasons.append(f"{r.thruster} command residual mean {r.mean_n:+.2f} N "
                           f"(limit ±{cfg.max_residual_mean_n:g} N): a steady load the vehicle model lacks")
    return ReplayFit("does_not_fit" if reasons else "fits", tuple(reasons), residuals)


@dataclass
class ReplayRun:
    label: str  # e.g. "as_recorded", "what-if: reconfigure at 63.2 s"
    controller: str
    schedule: list[tuple[float, str]]  # (recorded t, mode) switches of the simulated vehicle
    simulated: Frame  # on the recorded time axis
    comparison: Comparison
    result: SimResult
    residuals: tuple[ThrustResidual, ...] = ()

    def to_dict(self) -> dict:
        return {"label": self.label, "controller": self.controller,
                "schedule": [{"t_s": t, "mode": m} for t, m in self.schedule],
                "comparison": self.comparison.to_dict(),
                "thrust_residuals": [r.to_dict() for r in self.residuals]}


@dataclass
class ReplayResult:
    source: str
    inputs: ReplayInputs
    run: ReplayRun
    what_if: ReplayRun | None = None
    fit: ReplayFit = field(default_factory=lambda: ReplayFit("unknown", (), ()))
    what_if_refused: str = ""  # why no what-if run was made although one was asked for

    def to_dict(self) -> dict:
        i = self.inputs
        return {"source": self.source, "t0_s": i.t0_s, "duration_s": i.mission.duration_s,
                "start_mode": i.start_mode,
                "logged_mode_changes": [{"t_s": t, "mode": m} for t, m in i.mode_changes],
                "injected_faults": i.faults, "detections": i.detections, "notes": i.notes,
                "fdi_verdict": i.verdict.text if i.verdict is not None else None,
                "model_fit": self.fit.to_dict(), "what_if_refused": self.what_if_refused or None,
                "run": self.run.to_dict(), "what_if": self.what_if.to_dict() if self.what_if else None}

    def fit_lines(self) -> list[str]:
        """The model-fit verdict and the thrust residuals, as the summary and the report print them."""
        words = {"fits": "the model describes the recorded commands",
                 "does_not_fit": "the vehicle model does NOT describe this log: the tracking errors below are "
                                 "not evidence that the replay is right",
                 "unknown": "cannot be checked against the recorded commands"}[self.fit.verdict]
        lines = [f"model fit: {self.fit.verdict.replace('_', ' ').upper()}: {words}"]
        lines += [f"  reason: {r}" for r in self.fit.reasons]
        for r in self.fit.residuals:
            lines.append(f"  thrust residual (recorded − simulated, {self.run.label}) {r.thruster}: mean "
                         f"{r.mean_n:+.2f} N, RMS {r.rms_n:.2f} N (recorded command RMS {r.recorded_rms_n:.2f} N)")
        if self.what_if_refused:
            lines.append(f"what-if refused: {self.what_if_refused}")
        return lines

    def summary(self) -> str:
        i = self.inputs
        lines = [f"replay of {self.source}: t = {i.t0_s:.1f} s + {i.mission.duration_s:.1f} s, "
                 f"start mode {i.start_mode}"]
        if i.verdict is not None:
            lines.append(f"  FDI verdict: {i.verdict.text}")
        for f in i.faults:
            lines.append(f"  plant fault: {f['thruster']} {f['kind']} from t = {f['onset_s']:.1f} s"
                         + (f" (γ = {f['gamma']:.2f})" if f.get("gamma") is not None else ""))
        if not i.faults:
            lines.append("  plant: healthy thrusters")
        lines += [f"  note: {n}" for n in i.notes]
        lines += self.fit_lines()
        for run in (self.run, self.what_if):
            if run is None:
                continue
            sw = ", ".join(f"{m} at {t:.1f} s" for t, m in run.schedule) or "no switch"
            lines += ["", f"[{run.label}] controller {run.controller}; switches: {sw}",
                      run.comparison.summary()]
        return "\n".join(lines)


def _degraded_surge(mission: Mission, u_req: float) -> Mission:
    a = mission.reference
    surge = tuple(max(v, u_req) for v in (a.surge_mps or (0.0,) * len(a.t_s)))
    return replace(mission, reference=replace(a, surge_mps=surge),
                   initial_surge_mps=max(mission.initial_surge_mps, 0.0))


def _run(label: str, controller: str, inputs: ReplayInputs, frame: Frame, vehicle: VehicleParams,
         ctrls: dict[str, Controller], schedule: list[tuple[float, str]], start: str, rcfg: ReplayConfig,
         raise_surge: bool, mission: Mission | None = None) -> ReplayRun:
    t0 = inputs.t0_s
    m = mission or inputs.mission
    sup = ScheduledSupervisor([(t - t0, mode) for t, mode in schedule], ctrls, raise_surge=raise_surge) \
        if schedule else None
    res = simulate(m, vehicle, controller=ctrls[start], supervisor=sup)
    sim = shift_frame(res.frame, t0, source=f"{_source(frame)} [{label}]")
    cmp_ = compare_frames(frame, sim, rcfg.compare)
    return ReplayRun(label, controller, [(t0, start)] + list(schedule), sim, cmp_, res, thrust_residuals(frame, sim))


def switch_time(detected_s: float, rcfg: ReplayConfig, analysis: AnalysisConfig) -> float:
    """When a simulated supervisor switches controller after a detection (``what_if_switch``)."""
    if rcfg.replay.what_if_switch == "supervisor":
        return detected_s + analysis.detector.identify_window_s
    return detected_s


def replay(frame: Frame, vehicle: VehicleParams, controller: str = "as_recorded", *, what_if: bool = False,
           rcfg: ReplayConfig | None = None, analysis: AnalysisConfig | None = None,
           degraded: DegradedConfig | None = None, normal: NormalGains | None = None,
           progress=None, fdi: FdiResult | None = None) -> ReplayResult:
    """Simulate ``frame``'s dive with ``controller`` (one of :data:`CHOICES`) and compare.

    ``fdi``: the FDI stage's result on this frame, when the caller already has it (else it is run).
    The what-if run is refused (``what_if_refused``) when the FDI verdict does not trust its events
    (model mismatch) or found none."""
    if controller not in CHOICES:
        raise ConfigError(f"controller must be one of {list(CHOICES)}, got {controller!r}")
    rcfg = rcfg or load_replay_config()
    analysis = analysis or load_analysis_config()
    if what_if and rcfg.replay.health != "detected":
        rcfg = replace(rcfg, replay=replace(rcfg.replay, health="detected"))
    mdl = VerticalModel.from_params(vehicle)
    degraded = degraded if degraded is not None else load_degraded_config(model=mdl)
    normal = normal if normal is not None else load_gains()
    inputs = replay_mission(frame, vehicle, rcfg, analysis, progress=progress, fdi=fdi)
    ctrls = build_controllers(mdl, degraded, normal)
    src = _source(frame)
    when = "the supervisor's switch" if rcfg.replay.what_if_switch == "supervisor" else "the detection"

    if controller == "as_recorded":
        schedule = list(inputs.mode_changes)
        if not len(frame.series("mode")[0]) and inputs.detections:
            ev = inputs.detections[0]
            schedule = [(switch_time(float(ev["detected_s"]), rcfg, analysis), MODE_FOR_FAULTY[ev["thruster"]])]
            inputs.notes.append(f"no mode column: as_recorded switches at {when} after the detected fault")
        run = _run("as_recorded", "as_recorded", inputs, frame, vehicle, ctrls, schedule, inputs.start_mode,
                   rcfg, raise_surge=False)
    else:
        m = inputs.mission
        if controller != "normal":
            m = _degraded_surge(m, degraded.mode(controller).required_surge_mps)
        run = _run(controller, controller, inputs, frame, vehicle, ctrls, [], controller, rcfg,
                   raise_surge=False, mission=m)

    wi, refused = None, ""
    if what_if:
        v = inputs.verdict
        if v is not None and v.untrusted_events:
            refused = (f"the FDI verdict on this log is {v.kind.replace('_', ' ').upper()}: its "
                       f"{len(v.untrusted_events)} event(s) are not trusted, so there is no fault to reconfigure "
                       "for")
        elif not inputs.detections:
            refused = ("the detector found no fault in this log" if inputs.detector_ran
                       else "the detector could not run on this log") + ": nothing to reconfigure"
        else:
            ev = inputs.detections[0]
            t_det, mode = float(ev["detected_s"]), MODE_FOR_FAULTY[ev["thruster"]]
            t_sw = switch_time(t_det, rcfg, analysis)
            ctrls2 = build_controllers(mdl, degraded, normal)
            label = (f"what-if: reconfigure to {mode} at {t_sw:.1f} s (detected {t_det:.1f} s + identification "
                     f"window {t_sw - t_det:g} s)" if t_sw > t_det else
                     f"what-if: reconfigure to {mode} at the detected {t_det:.1f} s")
            wi = _run(label, mode, inputs, frame, vehicle, ctrls2, [(t_sw, mode)], inputs.start_mode, rcfg,
                      raise_surge=True)
        if refused:
            inputs.notes.append(f"what-if: {refused}")
    fit = judge_fit(frame, run.residuals, inputs.verdict, rcfg.fit)
    return ReplayResult(src, inputs, run, wi, fit, refused)


def frames_to_write(result: ReplayResult) -> dict[str, Frame]:
    """label -> simulated frame (for ``-o``)."""
    out = {"simulated": result.run.simulated}
    if result.what_if is not None:
        out["what_if"] = result.what_if.simulated
    return out


__all__ = ["CHOICES", "ReplayConfig", "ReplayInputs", "ReplayMission", "ReplayResult", "ReplayRun",
           "load_replay_config", "replay", "replay_mission", "shift_frame", "frames_to_write", "thrust_residuals",
           "judge_fit", "switch_time", "ReplayFit", "ThrustResidual", "FitSettings"]
