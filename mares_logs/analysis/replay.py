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
SCHEDULABLE = set(CONTROLLERS)  # logged modes a schedule can switch to ("other" is not one)


@dataclass(frozen=True)
class ReplaySettings:
    health: str = "detected"
    control_dt_s: float = 0.02
    reference_grid_s: float = 0.1
    seed: int = 0
    max_duration_s: float = 7200.0

    def __post_init__(self):
        if self.health not in HEALTH:
            raise ValueError(f"health must be one of {list(HEALTH)}, is {self.health!r}")
        if not 0 < self.control_dt_s <= 0.1:
            raise ValueError("control_dt_s must be in (0, 0.1]")
        if not self.reference_grid_s >= self.control_dt_s:
            raise ValueError("reference_grid_s must be >= control_dt_s")
        if not self.max_duration_s > 0:
            raise ValueError("max_duration_s must be > 0")


@dataclass(frozen=True)
class ReplayConfig:
    replay: ReplaySettings = field(default_factory=ReplaySettings)
    compare: CompareConfig = field(default_factory=CompareConfig)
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
                   analysis: AnalysisConfig | None = None, progress=None) -> ReplayInputs:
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
    if st.health == "detected":
        from ..estimation.fdi import run_fdi

        analysis = analysis or load_analysis_config()
        try:
            events = run_fdi(frame, vehicle, analysis, progress=progress).detection.events
            ran = True
        except MissingChannelError as exc:
            events = []
            notes.append(f"thruster health: the detector cannot run on this log ({exc}); "
                         "healthy thrusters assumed")
        seen = set()
        for ev in events:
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
    return ReplayInputs(mission, t0, start_mode, changes, fault_d, detections, notes, ran)


def shift_frame(frame: Frame, dt_s: float, source: str = "") -> Frame:
    """The same frame with every time (data and events) shifted by dt_s."""
    data = frame.data.copy()
    data["t_s"] = data["t_s"] + dt_s
    ev = frame.events.copy()
    if len(ev):
        ev["t_s"] = ev["t_s"] + dt_s
    return replace(frame, data=data, events=ev,
                   meta=replace(frame.meta, source_format="simulation (replay)", source_path=source))


@dataclass
class ReplayRun:
    label: str  # e.g. "as_recorded", "what-if: reconfigure at 63.2 s"
    controller: str
    schedule: list[tuple[float, str]]  # (recorded t, mode) switches of the simulated vehicle
    simulated: Frame  # on the recorded time axis
    comparison: Comparison
    result: SimResult

    def to_dict(self) -> dict:
        return {"label": self.label, "controller": self.controller,
                "schedule": [{"t_s": t, "mode": m} for t, m in self.schedule],
                "comparison": self.comparison.to_dict()}


@dataclass
class ReplayResult:
    source: str
    inputs: ReplayInputs
    run: ReplayRun
    what_if: ReplayRun | None = None

    def to_dict(self) -> dict:
        i = self.inputs
        return {"source": self.source, "t0_s": i.t0_s, "duration_s": i.mission.duration_s,
                "start_mode": i.start_mode,
                "logged_mode_changes": [{"t_s": t, "mode": m} for t, m in i.mode_changes],
                "injected_faults": i.faults, "detections": i.detections, "notes": i.notes,
                "run": self.run.to_dict(), "what_if": self.what_if.to_dict() if self.what_if else None}

    def summary(self) -> str:
        i = self.inputs
        lines = [f"replay of {self.source}: t = {i.t0_s:.1f} s + {i.mission.duration_s:.1f} s, "
                 f"start mode {i.start_mode}"]
        for f in i.faults:
            lines.append(f"  plant fault: {f['thruster']} {f['kind']} from t = {f['onset_s']:.1f} s"
                         + (f" (γ = {f['gamma']:.2f})" if f.get("gamma") is not None else ""))
        if not i.faults:
            lines.append("  plant: healthy thrusters")
        lines += [f"  note: {n}" for n in i.notes]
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
    return ReplayRun(label, controller, [(t0, start)] + list(schedule), sim, cmp_, res)


def replay(frame: Frame, vehicle: VehicleParams, controller: str = "as_recorded", *, what_if: bool = False,
           rcfg: ReplayConfig | None = None, analysis: AnalysisConfig | None = None,
           degraded: DegradedConfig | None = None, normal: NormalGains | None = None,
           progress=None) -> ReplayResult:
    """Simulate ``frame``'s dive with ``controller`` (one of :data:`CHOICES`) and compare."""
    if controller not in CHOICES:
        raise ConfigError(f"controller must be one of {list(CHOICES)}, got {controller!r}")
    rcfg = rcfg or load_replay_config()
    if what_if and rcfg.replay.health != "detected":
        rcfg = replace(rcfg, replay=replace(rcfg.replay, health="detected"))
    mdl = VerticalModel.from_params(vehicle)
    degraded = degraded if degraded is not None else load_degraded_config(model=mdl)
    normal = normal if normal is not None else load_gains()
    inputs = replay_mission(frame, vehicle, rcfg, analysis, progress=progress)
    ctrls = build_controllers(mdl, degraded, normal)
    src = _source(frame)

    if controller == "as_recorded":
        schedule = list(inputs.mode_changes)
        if not len(frame.series("mode")[0]) and inputs.detections:
            ev = inputs.detections[0]
            schedule = [(float(ev["detected_s"]), MODE_FOR_FAULTY[ev["thruster"]])]
            inputs.notes.append("no mode column: as_recorded switches at the detected fault")
        run = _run("as_recorded", "as_recorded", inputs, frame, vehicle, ctrls, schedule, inputs.start_mode,
                   rcfg, raise_surge=False)
    else:
        m = inputs.mission
        if controller != "normal":
            m = _degraded_surge(m, degraded.mode(controller).required_surge_mps)
        run = _run(controller, controller, inputs, frame, vehicle, ctrls, [], controller, rcfg,
                   raise_surge=False, mission=m)

    wi = None
    if what_if:
        if not inputs.detections:
            why = ("the detector found no fault in this log" if inputs.detector_ran
                   else "the detector could not run on this log")
            inputs.notes.append(f"what-if: {why}: nothing to reconfigure")
        else:
            ev = inputs.detections[0]
            t_det, mode = float(ev["detected_s"]), MODE_FOR_FAULTY[ev["thruster"]]
            ctrls2 = build_controllers(mdl, degraded, normal)
            wi = _run(f"what-if: reconfigure to {mode} at the detected {t_det:.1f} s", mode, inputs, frame,
                      vehicle, ctrls2, [(t_det, mode)], inputs.start_mode, rcfg, raise_surge=True)
    return ReplayResult(src, inputs, run, wi)


def frames_to_write(result: ReplayResult) -> dict[str, Frame]:
    """label -> simulated frame (for ``-o``)."""
    out = {"simulated": result.run.simulated}
    if result.what_if is not None:
        out["what_if"] = result.what_if.simulated
    return out


__all__ = ["CHOICES", "ReplayConfig", "ReplayInputs", "ReplayMission", "ReplayResult", "ReplayRun",
           "load_replay_config", "replay", "replay_mission", "shift_frame", "frames_to_write"]
