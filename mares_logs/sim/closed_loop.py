"""Closed-loop simulation of the vertical plane: plant + sensors + controller (+ supervisor).

Timing, per control step k (t_k = k·dt, dt = ``mission.control_dt_s``, default 0.02 s):

1. sensors due at t_k sample the plant state x(t_k) (sensors.py); the controller's
   observation holds the latest sample of each sensor;
2. the supervisor, if any, is called with this step's new samples and the command that
   acted over [t_{k−1}, t_k]; it may hand back a new controller, a new surge reference
   and/or a message (this is where detection + reconfiguration plug in);
3. the active controller returns f_cmd = [port, stbd, stern, bow]; it is saturated to the
   vehicle's limits and quantised like a logger stores it: that is what the log records;
   before that, the mission's failsafes (``[safety]``, :class:`~mares_logs.sim.mission.Safety`)
   replace the controller by :class:`~mares_logs.control.abort.ThrustersOff` (mode "other")
   once |θ_AHRS| exceeds its limit, the depth reading exceeds ``max_depth_m`` or
   |reading − z_d| has exceeded ``max_depth_error_m`` for ``max_depth_error_s``, and log the
   abort as a message event (checked on new samples only);
4. the plant integrates over [t_k, t_{k+1}] with f_cmd held (one RK4 step, plant.py), the
   faults' f_eff = a f + b held over the step.

Samples exist for k = 0 … n_steps (both ends). Nothing reads the wall clock: log times
are ``mission.start_time_unix_s`` + k·dt, computed in integer nanoseconds.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .. import config
from ..control.abort import ThrustersOff
from ..control.base import Controller, Observation, Reference
from ..control.normal import NormalController, load_gains
from ..control.supervision import StepInput, Supervisor
from ..frame import Frame, FrameMeta, Provenance, Signal, assemble
from ..vehicle.dynamics import VerticalModel
from ..vehicle.params import VehicleParams, load_vehicle
from .disturbances import WaveLoads, floating_depth, plant_vehicle
from .faults import VERTICAL_THRUSTERS, FaultProfile, Healthy
from .mission import Mission, PlantErrors
from .plant import Plant
from .sensors import QUANTA, SensorNoise, SensorPlan, sensor_plan, wrap_angle

#: MCAP topics the frame's columns come from (the layout of notes/mapping-spec.md).
TOPIC = {"depth": "/mares/depth", "attitude": "/mares/attitude", "thrusters": "/mares/thrusters",
         "surge": "/mares/surge", "reference": "/mares/reference", "mode": "/mares/mode",
         "event": "/mares/event"}
SURGE_SOURCE = "estimated"


def qf(x: float, q: float) -> float:
    """Quantise x to a multiple of q, as a logger would store it (short JSON text)."""
    return round(round(x / q) * q, 10)


# --- result ---------------------------------------------------------------------------
@dataclass
class SimResult:
    frame: Frame  # what a log records (sensor readings, commanded forces, references, mode)
    truth: pd.DataFrame  # true state etc. on the control grid (see TRUTH_COLUMNS)
    ground_truth: dict[str, Any]  # faults, injected model errors, seed, hashes
    mission: Mission
    vehicle: VehicleParams  # nominal (what the controller uses)
    plant_vehicle: VehicleParams  # what the plant simulated
    samples: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)  # per-topic arrays + t_ns
    events: list[tuple[int, str, str]] = field(default_factory=list)  # (t_ns, kind, text)

    def depth_rms_error_m(self, after_s: float = 0.0) -> float:
        """RMS of true depth z − z_d over t ≥ after_s (control grid)."""
        tr = self.truth
        sel = tr["t_s"].to_numpy() >= after_s
        e = tr["z"].to_numpy()[sel] - tr["depth_ref_m"].to_numpy()[sel]
        return float(np.sqrt(np.mean(e * e)))


TRUTH_COLUMNS = (
    ("t_s", "s", "time since start"), ("z", "m", "true depth of the CB, + down"),
    ("theta", "rad", "true pitch, + nose up"), ("u", "m/s", "true surge"), ("w", "m/s", "true heave"),
    ("q", "rad/s", "true pitch rate"),
    ("f_cmd_port", "N", "commanded (saturated)"), ("f_cmd_stbd", "N", ""), ("f_cmd_stern", "N", ""),
    ("f_cmd_bow", "N", ""),
    ("f_act_port", "N", "thruster output after the lag"), ("f_act_stbd", "N", ""), ("f_act_stern", "N", ""),
    ("f_act_bow", "N", ""),
    ("f_eff_stern", "N", "effective force after the fault"), ("f_eff_bow", "N", ""),
    ("gamma_stern", "1", "injected γ (NaN while stuck)"), ("gamma_bow", "1", ""),
    ("gamma_equiv_stern", "1", "1 − f_eff/f_act where |f_act| ≥ 0.05 N, else NaN"),
    ("gamma_equiv_bow", "1", ""),
    ("wave_force_n", "N", "wave heave force at t"), ("wave_moment_nm", "N·m", "wave pitch moment at t"),
    ("depth_reading_clean_m", "m", "noise-free sensor reading z − x_s sin θ + offset"),
    ("depth_ref_m", "m", "z_d"), ("pitch_ref_rad", "rad", "θ_d"), ("surge_ref_mps", "m/s", "u_d"),
)


# --- references ------------------------------------------------------------------------
def _moving_average(x: np.ndarray, h: int) -> np.ndarray:
    """Centred moving average over 2h + 1 samples, the ends held (edge padding)."""
    if h <= 0:
        return x.copy()
    xp = np.concatenate([np.full(h, x[0]), x, np.full(h, x[-1])])
    c = np.concatenate([[0.0], np.cumsum(xp)])
    return (c[2 * h + 1:] - c[:-(2 * h + 1)]) / (2 * h + 1)


def reference_grid(mission: Mission, t: np.ndarray) -> dict[str, np.ndarray]:
    """z_d, ż_d, z̈_d (and the same for θ_d, u_d) on the uniform control grid t.

    The mission's breakpoints are joined linearly (held after the last one) and the corners
    are rounded by a centred moving average of width ``reference.blend_s`` (parabolic
    blends): the rate is then continuous and the acceleration bounded, so a ramp's start
    does not kick the controller with a step in w_d. The derivatives are those of the
    blended profile (moving averages of the segment slopes; slope differences / width).
    """
    a = mission.reference.arrays()
    tb = a["t_s"]
    dt = mission.control_dt_s
    h = int(round(mission.reference.blend_s / (2 * dt)))
    out = {}
    for key in ("depth_m", "pitch_rad", "surge_mps"):
        v = a[key]
        slope = np.zeros_like(t)
        if tb.size > 1:
            seg = np.diff(v) / np.diff(tb)
            i = np.searchsorted(tb, t, side="right") - 1
            inside = (i >= 0) & (i < tb.size - 1)
            slope[inside] = seg[i[inside]]
        out[key] = _moving_average(np.interp(t, tb, v), h)
        out[key + "_rate"] = _moving_average(slope, h)
        if h > 0:
            sp = np.concatenate([np.full(h, slope[0]), slope, np.full(h, slope[-1])])
            out[key + "_acc"] = (sp[2 * h:] - sp[:-2 * h]) / ((2 * h + 1) * dt)
        else:
            out[key + "_acc"] = np.zeros_like(t)
    return out


def _resolve_vehicle(mission: Mission, vehicle: VehicleParams | None) -> VehicleParams:
    if vehicle is not None:
        return vehicle
    if not mission.vehicle:
        return load_vehicle()
    p = Path(mission.vehicle)
    if not p.is_absolute() and mission.source:
        p = Path(mission.source).parent / p
    return load_vehicle(p)


def default_controller(mission: Mission, vehicle: VehicleParams) -> NormalController:
    return NormalController(VerticalModel.from_params(vehicle), load_gains(overrides=mission.controller))


# --- the loop --------------------------------------------------------------------------
def simulate(
    mission: Mission,
    vehicle: VehicleParams | None = None,
    controller: Controller | None = None,
    supervisor: Supervisor | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> SimResult:
    """Run ``mission`` in closed loop; see the module doc for the order of operations.

    ``vehicle`` is the NOMINAL vehicle (what the controller knows; default: the mission's
    ``vehicle`` file or the shipped one); the plant uses it with ``mission.plant`` errors.
    ``controller`` defaults to :class:`~mares_logs.control.normal.NormalController` with the
    mission's gain overrides; it is ``reset()`` once before the run. ``progress(done, total)``
    is called about a hundred times.
    """
    vp = _resolve_vehicle(mission, vehicle)
    plan = sensor_plan(mission, vp)
    pvp = plant_vehicle(vp, mission.plant, depth_x_m=plan.depth_x_m)
    pmdl = VerticalModel.from_params(pvp)
    rng = np.random.default_rng(mission.seed)
    waves = WaveLoads(mission.waves, rng, g=pvp.rigid_body.g_m_s2)  # phases first, then noise
    n = mission.n_steps
    noise = SensorNoise.draw(plan, n, rng)
    plant = Plant(pmdl, waves, deadband_n=mission.plant.thrust_deadband_n,
                  reverse_ratio=mission.plant.thrust_reverse_ratio)
    ctrl = controller if controller is not None else default_controller(mission, vp)
    ctrl.reset()

    dt = mission.control_dt_s
    dt_ns = mission.dt_ns
    start_ns = int(round(mission.start_time_unix_s * 1e9))
    k_all = np.arange(n + 1)
    t_grid = k_all * dt_ns / 1e9
    ref = reference_grid(mission, t_grid)
    profiles: dict[str, FaultProfile] = {th: Healthy() for th in VERTICAL_THRUSTERS}
    for f in mission.faults:
        profiles[f.thruster] = f.profile()
    lim_v, lim_h = vp.vertical_pair.vertical_limit_n, vp.vertical_pair.horizontal_limit_n

    z0 = (mission.initial_depth_m if mission.initial_depth_m is not None
          else floating_depth(pmdl.W, pmdl.B, pvp.rigid_body.diameter_m))
    theta0 = float(mission.initial_pitch_rad)
    s = [float(z0), theta0, float(mission.initial_surge_mps), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]

    # logged samples (preallocated; filled in the loop)
    nd, na, nu_, nr, nm = plan.depth_every, plan.ahrs_every, plan.surge_every, plan.reference_every, \
        plan.mode_every
    depth_log = np.empty(n // nd + 1)
    att_log = np.empty((n // na + 1, 4))  # roll, pitch, yaw, pitch rate
    surge_log = np.empty(n // nu_ + 1)
    thr_log = np.empty((n + 1, 4))  # port, stbd, stern, bow (saturated, quantised)
    truth = np.full((n + 1, len(TRUTH_COLUMNS)), np.nan)
    mode_k: list[int] = []
    mode_v: list[str] = []
    events: list[tuple[int, str, str]] = [(0, "message", f"mission {mission.name} started")]

    qz, qa, qr, qu, qfn = (QUANTA["depth_m"], QUANTA["angle_rad"], QUANTA["rate_rad_s"],
                           QUANTA["surge_mps"], QUANTA["force_n"])
    x_s, b_z, b_th = plan.depth_x_m, plan.depth_offset_m, plan.pitch_offset_rad
    zd, zd_r, zd_a = ref["depth_m"], ref["depth_m_rate"], ref["depth_m_acc"]
    thd, thd_r = ref["pitch_rad"], ref["pitch_rad_rate"]
    ud, ud_r = ref["surge_mps"], ref["surge_mps_rate"]
    surge_override: float | None = None
    depth_held = depth_t_held = th_held = q_held = u_held = math.nan
    prev_cmd = np.zeros(4)
    mode = ctrl.mode
    report_every = max(1, n // 100)
    safety = mission.safety
    pitch_limit, depth_limit, err_limit = safety.max_abs_pitch_rad, safety.max_depth_m, safety.max_depth_error_m
    err_since = math.nan  # since when |depth reading − z_d| > max_depth_error_m (NaN: not now)
    aborted = False

    for k in range(n + 1):
        t = k * dt_ns / 1e9
        z, th, u, w, q = s[0], s[1], s[2], s[3], s[4]
        new_depth = new_ahrs = None
        if k % nd == 0:
            j = k // nd
            depth_held = qf(z - x_s * math.sin(th) + b_z + noise.depth[j], qz)
            depth_t_held = t
            depth_log[j] = depth_held
            new_depth = (t, depth_held)
        if k % na == 0:
            j = k // na
            th_held = qf(wrap_angle(th + b_th + noise.pitch[j]), qa)
            q_held = qf(q + noise.rate[j], qr)
            att_log[j, 0] = qf(noise.roll[j], qa)
            att_log[j, 1] = th_held
            att_log[j, 2] = qf(wrap_angle(plan.heading_rad + noise.yaw[j]), qa)
            att_log[j, 3] = q_held
            new_ahrs = (th_held, q_held)
        if k % nu_ == 0:
            j = k // nu_
            u_held = qf(u + noise.surge[j], qu)
            surge_log[j] = u_held
        u_ref = ud[k] if surge_override is None else surge_override
        u_ref_rate = ud_r[k] if surge_override is None else 0.0
        r = Reference(depth_m=float(zd[k]), depth_rate_m_s=float(zd_r[k]), depth_acc_m_s2=float(zd_a[k]),
                      pitch_rad=float(thd[k]),
                      pitch_rate_rad_s=float(thd_r[k]), surge_mps=float(u_ref),
                      surge_rate_m_s2=float(u_ref_rate))
        if supervisor is not None:
            dec = supervisor.step(StepInput(t, new_depth, new_ahrs, u_held, prev_cmd.copy(), mode, r))
            if dec is not None:
                if dec.message:
                    events.append((k * dt_ns, "message", dec.message))
                if dec.surge_ref_mps is not None:
                    surge_override = float(dec.surge_ref_mps)
                    r = Reference(r.depth_m, r.depth_rate_m_s, r.depth_acc_m_s2, r.pitch_rad,
                                  r.pitch_rate_rad_s, surge_override, 0.0)
                if dec.controller is not None:
                    ctrl = dec.controller
        if not aborted:
            why = None
            if pitch_limit is not None and new_ahrs is not None and abs(th_held) > pitch_limit:
                why = f"|pitch| > {math.degrees(pitch_limit):.0f} deg"
            elif new_depth is not None:
                err = abs(depth_held - r.depth_m)
                if depth_limit is not None and depth_held > depth_limit:
                    why = f"depth {depth_held:.2f} m > max_depth_m = {depth_limit:g} m"
                elif err_limit is not None and err > err_limit:
                    if math.isnan(err_since):
                        err_since = t
                    if t - err_since >= safety.max_depth_error_s - 1e-9:
                        why = (f"|depth − z_d| = {err:.2f} m > {err_limit:g} m for "
                               f"{safety.max_depth_error_s:g} s")
                else:
                    err_since = math.nan
            if why is not None:
                aborted = True
                ctrl = ThrustersOff()
                events.append((k * dt_ns, "message", f"abort: {why}, thrusters off"))
        if ctrl.mode != mode or k == 0 or k % nm == 0:
            # mode reports: periodic (heartbeat-like) and at every change; the frame's
            # mode_change events are derived from them, as ingest derives them
            mode = ctrl.mode
            mode_k.append(k)
            mode_v.append(mode)
        obs = Observation(t, depth_held, depth_t_held, th_held, q_held, u_held)
        f = ctrl.command(t, obs, r)
        fcmd = (qf(min(max(float(f[0]), -lim_h), lim_h), qfn), qf(min(max(float(f[1]), -lim_h), lim_h), qfn),
                qf(min(max(float(f[2]), -lim_v), lim_v), qfn), qf(min(max(float(f[3]), -lim_v), lim_v), qfn))
        thr_log[k] = fcmd
        prev_cmd[:] = fcmd
        a_s, b_s = profiles["stern"].affine_at(t)
        a_b, b_b = profiles["bow"].affine_at(t)
        aff = (a_s, b_s, a_b, b_b)
        fe_s, fe_b = plant.effective_vertical(s, aff)
        Fw, Mw = waves.at(t, z) if waves else (0.0, 0.0)
        row = truth[k]
        row[0:6] = (t, z, th, u, w, q)
        row[6:10] = fcmd
        row[10:14] = s[5:9]
        row[14], row[15] = fe_s, fe_b
        row[16], row[17] = profiles["stern"].gamma_at(t), profiles["bow"].gamma_at(t)
        for col, fa, fe in ((18, s[7], fe_s), (19, s[8], fe_b)):
            row[col] = 1.0 - fe / fa if abs(fa) >= 0.05 else math.nan
        row[20], row[21] = Fw, Mw
        row[22] = z - x_s * math.sin(th) + b_z
        row[23], row[24], row[25] = r.depth_m, r.pitch_rad, r.surge_mps
        ref["surge_mps"][k] = r.surge_mps  # the logged reference follows a supervisor override
        if k < n:
            s = plant.step(t, s, dt, fcmd, aff)
        if progress is not None and (k % report_every == 0 or k == n):
            progress(k, n)
    events.append((n * dt_ns, "message", f"mission {mission.name} ended"))

    truth_df = pd.DataFrame(truth, columns=[c for c, _, _ in TRUTH_COLUMNS])
    t_ns = {"depth": start_ns + np.arange(depth_log.size, dtype=np.int64) * nd * dt_ns,
            "attitude": start_ns + np.arange(att_log.shape[0], dtype=np.int64) * na * dt_ns,
            "surge": start_ns + np.arange(surge_log.size, dtype=np.int64) * nu_ * dt_ns,
            "thrusters": start_ns + k_all.astype(np.int64) * dt_ns,
            "reference": start_ns + k_all[::nr].astype(np.int64) * dt_ns,
            "mode": start_ns + np.asarray(mode_k, dtype=np.int64) * dt_ns}
    ref_idx = k_all[::nr]
    samples = {
        "depth": {"t_ns": t_ns["depth"], "depth_m": depth_log},
        "attitude": {"t_ns": t_ns["attitude"], "roll_rad": att_log[:, 0], "pitch_rad": att_log[:, 1],
                     "yaw_rad": att_log[:, 2], "pitch_rate_rad_s": att_log[:, 3]},
        "thrusters": {"t_ns": t_ns["thrusters"], "port_n": thr_log[:, 0], "stbd_n": thr_log[:, 1],
                      "stern_n": thr_log[:, 2], "bow_n": thr_log[:, 3]},
        "surge": {"t_ns": t_ns["surge"], "surge_mps": surge_log},
        "reference": {"t_ns": t_ns["reference"],
                      "depth_m": np.array([qf(v, qz) for v in zd[ref_idx]]),
                      "pitch_rad": np.array([qf(v, qa) for v in thd[ref_idx]]),
                      "surge_mps": np.array([qf(v, qu) for v in ref["surge_mps"][ref_idx]])},
        "mode": {"t_ns": t_ns["mode"], "mode": np.asarray(mode_v, dtype=object)},
    }
    event_list = [(start_ns + tk, kind, text) for tk, kind, text in events]
    frame = frame_from_samples(samples, event_list, start_ns, vehicle_name=vp.name)
    gt = ground_truth(mission, vp, pvp, plan, waves, t_grid)
    return SimResult(frame=frame, truth=truth_df, ground_truth=gt, mission=mission, vehicle=vp,
                     plant_vehicle=pvp, samples=samples, events=event_list)


def _seconds(t_ns: np.ndarray | int) -> np.ndarray:
    """ns -> s exactly as the MCAP ingest converts log_time (float64(ns) · 1e-9)."""
    return np.asarray(t_ns, dtype=np.int64).astype(np.float64) * 1e-9


def frame_from_samples(samples: dict[str, dict[str, np.ndarray]], events: list[tuple[int, str, str]],
                       start_ns: int, vehicle_name: str = "") -> Frame:
    """The standard frame of a simulated log: exactly what ingesting its MCAP gives.

    ``events`` are the /mares/event messages; mode_change events are derived from the mode
    reports (first report and every change, text = new mode, source /mares/mode), like the
    ingest's ``[mode]`` mapping does, and listed before same-time messages.
    """
    sigs: list[Signal] = []

    def add(column: str, topic: str, fld: str, values: np.ndarray, t_ns: np.ndarray):
        sigs.append(Signal(column, _seconds(t_ns), values, Provenance(TOPIC[topic], fld)))

    d, a, th, su, rf, md = (samples[k] for k in ("depth", "attitude", "thrusters", "surge", "reference",
                                                  "mode"))
    add("depth_m", "depth", "depth_m", d["depth_m"], d["t_ns"])
    for col in ("pitch_rad", "pitch_rate_rad_s", "roll_rad", "yaw_rad"):
        add(col, "attitude", col, a[col], a["t_ns"])
    add("surge_mps", "surge", "surge_mps", su["surge_mps"], su["t_ns"])
    add("surge_source", "surge", "source", np.full(su["t_ns"].size, SURGE_SOURCE, dtype=object), su["t_ns"])
    for th_name in ("stern", "bow", "port", "stbd"):
        add(f"thrust_{th_name}_n", "thrusters", f"{th_name}_n", th[f"{th_name}_n"], th["t_ns"])
    add("depth_ref_m", "reference", "depth_m", rf["depth_m"], rf["t_ns"])
    add("pitch_ref_rad", "reference", "pitch_rad", rf["pitch_rad"], rf["t_ns"])
    add("surge_ref_mps", "reference", "surge_mps", rf["surge_mps"], rf["t_ns"])
    add("mode", "mode", "mode", md["mode"], md["t_ns"])
    rows = []
    prev = None
    for t, mode in zip(_seconds(md["t_ns"]), md["mode"]):
        if mode != prev:
            rows.append((float(t), "mode_change", str(mode), TOPIC["mode"]))
            prev = mode
    rows += [(float(_seconds(t)), kind, text, TOPIC["event"]) for t, kind, text in events]
    ev = pd.DataFrame(rows, columns=["t_s", "kind", "text", "source"])
    ev = ev.astype({"t_s": "float64", "kind": "object", "text": "object", "source": "object"})
    frame, _ = assemble(sigs, t0=float(_seconds(start_ns)), events=ev, start_time_is_unix=True,
                        meta=FrameMeta(source_format="simulation", vehicle=vehicle_name))
    return frame


def ground_truth(mission: Mission, vp: VehicleParams, pvp: VehicleParams, plan: SensorPlan,
                 waves: WaveLoads, t_grid: np.ndarray) -> dict[str, Any]:
    """What was injected: the answer key a detector is scored against."""
    dt = mission.control_dt_s
    faults = []
    for f in mission.faults:
        k_on = int(math.ceil(f.onset_s / dt - 1e-9))
        faults.append(f.to_truth(onset_step_s=round(k_on * dt, 9)))
    return {
        "mission": mission.name,
        "seed": mission.seed,
        "start_time_unix_s": mission.start_time_unix_s,
        "control_dt_s": dt,
        "duration_s": mission.duration_s,
        "faults": faults,
        "model_errors": {
            "buoyancy_delta_n": mission.plant.buoyancy_delta_n,
            "damping_scale": mission.plant.damping_scale,
            "added_mass_scale": mission.plant.added_mass_scale,
            **{k: getattr(mission.plant, k) for k in ("cg_x_delta_m", "thruster_lag_scale", "stern_gain",
                                                         "bow_gain", "thrust_reverse_ratio", "thrust_deadband_n")
               if getattr(mission.plant, k) != PlantErrors.__dataclass_fields__[k].default},
            "depth_offset_m": plan.depth_offset_m,
            "depth_sensor_x_m": plan.depth_x_m,
            "depth_sensor_x_m_in_vehicle_file": vp.sensors.depth_x_m,
            "pitch_offset_rad": plan.pitch_offset_rad,
            "surface_buoyancy_model": True,
            "waves": {"period_s": list(mission.waves.period_s),
                      "heave_amplitude_n": list(mission.waves.heave_amplitude_n),
                      "pitch_amplitude_nm": list(mission.waves.pitch_amplitude_nm),
                      "phase_rad": list(waves.phase)},
        },
        "sensors": plan.to_dict(),
        "vehicle_name": vp.name,
        "vehicle_hash": config.config_hash(_strip_source(vp)),
        "plant_vehicle_hash": config.config_hash(_strip_source(pvp)),
        "thrust_limits_n": {"vertical": vp.vertical_pair.vertical_limit_n,
                            "horizontal": vp.vertical_pair.horizontal_limit_n},
        "thruster_time_constant_s": pvp.vertical_pair.time_constant_s,
    }


def _strip_source(vp: VehicleParams) -> VehicleParams:
    from dataclasses import replace

    return replace(vp, source="")
