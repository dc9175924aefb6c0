"""Closed loop for an ArduSub ROV: sensors → ArduSub-like controller → mixer → PWM → thrusters → 6-DOF plant.

Per control step k (t_k = k·dt, default 0.02 s):

1. sensors sample the plant: the AHRS (roll/pitch/yaw and rates, with noise) every step (the
   attitude loop's rate; the log keeps the vehicle file's AHRS rate); the Bar30-class pressure
   at the vehicle file's depth-sensor position at the depth rate (10 Hz), converted into
   ArduSub's depth with the STORED surface reference (BARO2_GND_PRESS; re-tared to the
   current pressure whenever the computed altitude is > 0, as ArduSub's update_calibration,
   bluerov2.md §6.2);
2. the mode: the mission's schedule, overridden (latched) by the battery failsafe
   (voltage < BATT_LOW_VOLT for BATT_LOW_TIMER → ERR 6/1, SURFACE with reason 4);
3. the controller gives the six mixer inputs; the mixer gives out_n and PWM_n (logged);
4. the physical commanded force along each thruster's direction is
   f_n = D_n^true · curve_n(PWM_n, V_battery), saturated at the thruster's limits;
5. the plant integrates [t_k, t_k+1] (plant.py: lag, faults, waves, surface); the battery
   current follows the thrusters' actual forces (battery.py).

All noise is drawn up front from the mission's seed; log times are start + k·dt in integer ns.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ... import config
from ...errors import ConfigError
from ..disturbances import WaveLoads, plant_vehicle
from ..faults import FaultProfile, Healthy
from . import battery as bat
from .controller import ALT_HOLD, MANUAL, SURFACE, ArduSubController, Measurement, PilotReference, load_gains
from .mission import REAL_BLUEROV2_DIRECTIONS, REAL_HEAVY_DIRECTIONS, RovMission, reference_grid
from .mixer import FrameSpec, MotorParams, load_frame, mix, out_to_pwm
from .plant import RovPlant

WATER_PA_PER_M = 9800.0  # ArduSub's water-baro altitude: (p_gnd − p) / (9800 · SPEC_GRAV) [BARO]
SURFACE_DEPTH_M = 0.10  # SURFACE_DEPTH −10 cm default: "surfaced" above this depth [SBD]
SURFACE_HYSTERESIS_M = 0.05
MODE_REASON_RC, MODE_REASON_BATTERY, MODE_REASON_SURFACE_COMPLETE = 1, 4, 27
#: depth held after the battery failsafe has surfaced the vehicle (INFERRED behaviour: SURFACE →
#: ALT_HOLD with reason SURFACE_COMPLETE, bluerov2.md §5 lists the reason)
SURFACE_HOLD_DEPTH_M = 0.05
ERR_FAILSAFE_BATT, ERR_CRASH_CHECK = 6, 12
CRASH_ANGLE_RAD, CRASH_TIME_S = math.radians(30.0), 2.0  # ArduSub crash check (bluerov2.md §5)
EV_ARMED, EV_DISARMED, EV_SURFACED, EV_NOT_SURFACED = 10, 11, 163, 164
DEFAULT_DIRECTIONS = {6: REAL_BLUEROV2_DIRECTIONS, 8: REAL_HEAVY_DIRECTIONS}


@dataclass
class RovResult:
    mission: RovMission
    vehicle: Any  # nominal VehicleParams
    frame_spec: FrameSpec  # the ArduSub FRAME_CONFIG (motor table), not the standard frame
    motor_names: tuple[str, ...]  # thruster names in motor order (m1, m2, ...)
    motors: MotorParams  # as logged
    direction_true: tuple[int, ...]
    params: dict[str, float]  # the parameter dump at the start of the log (name → value)
    samples: dict[str, dict[str, np.ndarray]]  # per-stream arrays + "t_ns"
    truth: dict[str, np.ndarray]  # per control step
    ground_truth: dict[str, Any]
    modes: list[tuple[int, int, int]] = field(default_factory=list)  # (t_ns, mode, reason) changes
    messages: list[tuple[int, int, str]] = field(default_factory=list)  # (t_ns, MAV_SEVERITY, text)
    errors: list[tuple[int, int, int]] = field(default_factory=list)  # (t_ns, subsys, ecode)
    ev: list[tuple[int, int]] = field(default_factory=list)  # (t_ns, id)
    param_changes: list[tuple[int, str, float]] = field(default_factory=list)

    def depth_rms_error_m(self, after_s: float = 0.0) -> float:
        """RMS of (true depth of the depth sensor − ALT_HOLD target) over ALT_HOLD steps with
        t ≥ after_s: what ArduSub holds is the depth at its sensor, not at the origin."""
        tr = self.truth
        sel = (tr["t_s"] >= after_s) & (tr["mode"] == ALT_HOLD)
        e = tr["sensor_depth_m"][sel] - tr["depth_ref_m"][sel]
        return float(np.sqrt(np.mean(e * e))) if e.size else math.nan


def resolve_vehicle(mission: RovMission, vehicle=None):
    if vehicle is not None:
        return vehicle
    from ...vehicle.params import load_vehicle

    p = Path(mission.vehicle)
    if p.suffix == ".toml" and not p.is_absolute() and mission.source:
        p = Path(mission.source).parent / p
    return load_vehicle(p if p.suffix == ".toml" else mission.vehicle)


def motor_order(vp, frame: FrameSpec) -> tuple:
    """The vehicle's thrusters sorted by ArduSub motor number; must be 1..n of the frame."""
    ths = sorted(vp.thrusters, key=lambda t: t.motor)
    if [t.motor for t in ths] != list(range(1, frame.n_motors + 1)):
        raise ConfigError(f"{vp.name}: FRAME_CONFIG {frame.config} needs thrusters with motor = "
                          f"1..{frame.n_motors}, got {[t.motor for t in ths]}")
    return tuple(ths)


def param_dump(frame: FrameSpec, motors: MotorParams, m: RovMission, ground_pa: float) -> dict[str, float]:
    """The parameters a log carries at its start (PARM / PARAM_VALUE)."""
    a = m.ardusub
    p: dict[str, float] = {"FRAME_CONFIG": float(frame.config)}
    for n, d in enumerate(motors.direction, start=1):
        p[f"MOT_{n}_DIRECTION"] = float(d)
    p.update({"MOT_PWM_MIN": float(motors.pwm_min_us), "MOT_PWM_MAX": float(motors.pwm_max_us),
              "MOT_FV_CPLNG_K": float(motors.fv_coupling_k)})
    for n in range(1, frame.n_motors + 1):
        p[f"SERVO{n}_FUNCTION"] = float(32 + n)  # Motor n = function 33 + n − 1 on output n [MC, SRV]
    p.update({"BARO_SPEC_GRAV": a.spec_grav, "BARO1_GND_PRESS": a.air_baro_ground_pressure_pa,
              "BARO2_GND_PRESS": float(ground_pa), "BARO_PRIMARY": 1.0,
              "BATT_LOW_VOLT": a.batt_low_volt, "BATT_LOW_TIMER": a.batt_low_timer_s,
              "BATT_FS_LOW_ACT": 2.0 if a.batt_low_volt > 0 else 0.0,
              "FS_CRASH_CHECK": float(a.fs_crash_check), "SURFACE_DEPTH": -100 * SURFACE_DEPTH_M,
              "SERVO_RATE": 50.0})
    return p


def simulate_rov(mission: RovMission, vehicle=None, controller=None,
                 progress: Callable[[int, int], None] | None = None) -> RovResult:
    """Run ``mission`` on ``vehicle`` (VehicleParams; default the mission's vehicle file).
    ``controller`` = any object with ``reset()`` and ``step(t, Measurement, PilotReference)
    -> ControlStatus`` (default :class:`ArduSubController` with the mission's gain overrides)."""
    vp = resolve_vehicle(mission, vehicle)
    if getattr(vp, "ardusub_frame_config", None) is None:
        raise ConfigError(f"{vp.name}: not an ArduSub vehicle (no ardusub_frame_config in its file)")
    frame = load_frame(int(vp.ardusub_frame_config))
    ths = motor_order(vp, frame)
    names = tuple(t.name for t in ths)
    a = mission.ardusub
    logged_dir = a.mot_direction or DEFAULT_DIRECTIONS.get(frame.n_motors, (1,) * frame.n_motors)
    motors = MotorParams(tuple(int(d) for d in logged_dir), a.pwm_min_us, a.pwm_max_us, a.fv_coupling_k)
    bad = [n for n in a.misset_direction if not 1 <= n <= frame.n_motors]
    if bad:
        raise ConfigError(f"ardusub.misset_direction: no motor(s) {bad} on {frame.name}")
    dir_true = np.array([-d if n in a.misset_direction else d for n, d in enumerate(motors.direction, 1)],
                        dtype=float)
    # motors grouped by thrust curve: one vectorised curve evaluation per curve and step
    curve_groups = [(vp.curve(c), np.array([i for i, t in enumerate(ths) if t.curve == c]))
                    for c in dict.fromkeys(t.curve for t in ths)]
    # the file's limits are for MOT_n_DIRECTION = +1 (the propeller's strong side along +direction);
    # a motor wired the other way has its strong side against the direction
    fwd = np.array([t.max_forward_n for t in ths])
    rev = np.array([t.max_reverse_n for t in ths])
    f_max = np.where(dir_true > 0, fwd, rev)
    f_rev = np.where(dir_true > 0, rev, fwd)
    profiles: list[FaultProfile] = [Healthy() for _ in ths]
    for f in mission.faults:
        if f.thruster not in names:
            raise ConfigError(f"fault on '{f.thruster}': {vp.name} has thrusters {list(names)}")
        profiles[names.index(f.thruster)] = f.profile()

    if mission.plant.curve:
        raise ValueError("plant.thrust_deadband_n / thrust_reverse_ratio are modelled by the MARES simulator "
                         "only; the ArduSub plant has its own thrust curves")
    pvp = plant_vehicle(vp, mission.plant)
    rb = vp.rigid_body
    rho, g = rb.rho_kg_m3, rb.g_m_s2
    rng = np.random.default_rng(mission.seed)
    waves = WaveLoads(mission.waves, rng, g=g)
    plant = RovPlant(pvp, names, waves)

    dt, dt_ns, n = mission.control_dt_s, mission.dt_ns, mission.n_steps
    s, vs = mission.sensors, vp.sensors

    def every(rate, what):
        k = 1.0 / (rate * dt)
        if abs(k - round(k)) > 1e-6 or round(k) < 1:
            raise ConfigError(f"sensors.{what} = {rate} Hz is not the control rate divided by a whole number")
        return int(round(k))

    def pick(x, y, default):
        return x if x is not None else (y if y is not None else default)

    nd = every(pick(s.depth_rate_hz, vs.depth_rate_hz, 10.0), "depth_rate_hz")
    na = every(pick(s.ahrs_rate_hz, vs.ahrs_rate_hz, 50.0), "ahrs_rate_hz")
    nsv, nst, nhb = (every(s.servo_rate_hz, "servo_rate_hz"), every(s.status_rate_hz, "status_rate_hz"),
                     every(s.heartbeat_rate_hz, "heartbeat_rate_hz"))
    sig_z = pick(s.depth_sigma_m, vs.depth_sigma_m, 0.005)
    sig_ang = (pick(s.roll_sigma_rad, getattr(vs, "roll_sigma_rad", None), 0.0035),
               pick(s.pitch_sigma_rad, vs.pitch_sigma_rad, 0.0035),
               pick(s.yaw_sigma_rad, getattr(vs, "yaw_sigma_rad", None), 0.0087))
    sig_rate = pick(s.rate_sigma_rad_s, getattr(vs, "rate_sigma_rad_s", None), vs.pitch_rate_sigma_rad_s)
    n_d, n_a = n // nd + 1, n // na + 1
    noise_z = rng.normal(0.0, 1.0, n_d) * sig_z
    noise_ang = rng.normal(0.0, 1.0, (n + 1, 3)) * np.asarray(sig_ang)
    noise_rate = rng.normal(0.0, 1.0, (n + 1, 3)) * sig_rate
    r_s = np.asarray(vs.depth_position_m, dtype=float)

    ctrl = controller if controller is not None else ArduSubController(
        load_gains(overrides=mission.controller), dt)
    ctrl.reset()
    t_grid = np.arange(n + 1) * dt_ns / 1e9
    ref = reference_grid(mission.reference, t_grid, dt)

    ground_pa = a.ground_pressure_pa if a.ground_pressure_pa is not None else a.surface_pressure_pa
    params = param_dump(frame, motors, mission, ground_pa)
    start_ns = int(round(mission.start_time_unix_s * 1e9))
    x0 = np.zeros(12)
    x0[2], x0[5] = mission.initial_depth_m, mission.initial_heading_rad
    s_plant = plant.initial_state(x0)
    N = len(ths)
    f_act = np.zeros(N)
    soc = mission.battery.initial_soc
    current = bat.current_a(mission.battery, f_act)
    volt = bat.terminal_voltage_v(mission.battery, soc, current)

    # logs
    depth_log = np.empty((n_d, 3))  # press [Pa], ArduSub depth [m], ground pressure [Pa]
    ahrs_log = np.empty((n_a, 6))
    servo_idx = np.arange(0, n + 1, nsv)
    status_idx = np.arange(0, n + 1, nst)
    hb_idx = np.arange(0, n + 1, nhb)
    pwm_all = np.empty((n + 1, N), dtype=np.int64)
    ctun_all = np.empty((n + 1, 8))  # target depth, climb target, depth est, climb est, thr in, des r/p/y
    truth = {k: np.empty(n + 1) for k in ("t_s", "z", "depth_ref_m", "volt_v", "current_a", "soc",
                                          "sensor_depth_m", "ardusub_depth_m", "wave_force_n")}
    truth["mode"] = np.empty(n + 1, dtype=np.int64)
    truth["eta"], truth["nu"] = np.empty((n + 1, 6)), np.empty((n + 1, 6))
    for k in ("f_cmd", "f_act", "f_eff", "gamma", "out"):
        truth[k] = np.empty((n + 1, N))
    truth["pwm"] = pwm_all
    modes: list[tuple[int, int, int]] = []
    msgs = [(0, 6, mission.ardusub.firmware), (0, 6, frame.banner)]
    errs: list[tuple[int, int, int]] = []
    evs: list[tuple[int, int]] = [(0, EV_ARMED)]
    pchanges: list[tuple[int, str, float]] = []
    held = dict(depth=math.nan, roll=0.0, pitch=0.0, yaw=0.0, p=0.0, q=0.0, r=0.0)
    low_since: float | None = None
    failsafe = surface_done = False
    armed = True
    crash_since: float | None = None
    armed_log = np.ones(n + 1, dtype=bool)
    surfaced: bool | None = None
    mode_now: int | None = None
    report_every = max(1, n // 100)

    for k in range(n + 1):
        t = k * dt_ns / 1e9
        t_rel_ns = k * dt_ns
        eta, nu = s_plant[:6], s_plant[6:12]
        phi, th = eta[3], eta[4]
        z_sensor = eta[2] - math.sin(th) * r_s[0] + math.cos(th) * math.sin(phi) * r_s[1] \
            + math.cos(th) * math.cos(phi) * r_s[2]
        new_depth = k % nd == 0
        if new_depth:
            j = k // nd
            press = round(a.surface_pressure_pa + rho * g * (z_sensor + noise_z[j]), 1)
            alt = (ground_pa - press) / (WATER_PA_PER_M * a.spec_grav)
            if alt > 0:  # above the stored surface: ArduSub re-tares (update_calibration)
                ground_pa = press
                alt = 0.0
                pchanges.append((t_rel_ns, "BARO2_GND_PRESS", float(press)))
            held["depth"] = round(-alt, 4)
            depth_log[j] = (press, held["depth"], ground_pa)
        # the attitude controller reads the AHRS/gyro every control step (ArduSub runs it at
        # 400 Hz); the log only carries every na-th sample (the vehicle file's AHRS log rate)
        ang = np.array([phi, th, eta[5]]) + noise_ang[k]
        ang[2] = math.remainder(ang[2], 2 * math.pi)
        rates = nu[3:] + noise_rate[k]
        held.update(roll=ang[0], pitch=ang[1], yaw=ang[2], p=rates[0], q=rates[1], r=rates[2])
        if k % na == 0:
            ahrs_log[k // na, :3], ahrs_log[k // na, 3:] = ang, rates

        # battery failsafe (latched): voltage below BATT_LOW_VOLT for BATT_LOW_TIMER
        if a.batt_low_volt > 0 and not failsafe:
            if volt < a.batt_low_volt:
                low_since = t if low_since is None else low_since
                if t - low_since >= a.batt_low_timer_s:
                    failsafe = True
                    errs.append((t_rel_ns, ERR_FAILSAFE_BATT, 1))
                    used_mah = (mission.battery.initial_soc - soc) * mission.battery.capacity_ah * 1000
                    msgs.append((t_rel_ns, 4, f"Battery 1 is low {volt:.2f}V used {used_mah:.0f} mAh"))
            else:
                low_since = None
        if failsafe and not surface_done and new_depth and held["depth"] < SURFACE_DEPTH_M:
            surface_done = True
        mode = (ALT_HOLD if surface_done else SURFACE) if failsafe else int(ref["mode"][k])
        if mode != mode_now:
            reason = MODE_REASON_RC if not failsafe else \
                MODE_REASON_SURFACE_COMPLETE if surface_done else MODE_REASON_BATTERY
            modes.append((t_rel_ns, mode, reason))
            mode_now = mode
        depth_target = SURFACE_HOLD_DEPTH_M if surface_done else float(ref["depth_m"][k])
        depth_rate = 0.0 if surface_done else float(ref["depth_m_rate"][k])
        if new_depth:
            d = held["depth"]
            if surfaced is None or (not surfaced and d < SURFACE_DEPTH_M) or \
                    (surfaced and d > SURFACE_DEPTH_M + SURFACE_HYSTERESIS_M):
                now = d < SURFACE_DEPTH_M
                if surfaced is not None or now:
                    evs.append((t_rel_ns, EV_SURFACED if now else EV_NOT_SURFACED))
                surfaced = now

        meas = Measurement(held["depth"], new_depth, held["roll"], held["pitch"], held["yaw"],
                           held["p"], held["q"], held["r"])
        pref = PilotReference(mode, depth_target, depth_rate,
                              float(ref["roll_rad"][k]), float(ref["pitch_rad"][k]),
                              float(ref["throttle"][k]),
                              float(ref["forward"][k]), float(ref["lateral"][k]), float(ref["yaw"][k]))
        st = ctrl.step(t, meas, pref)
        # crash check: roll/pitch error > 30° for 2 s outside MANUAL → ERR 12/1 (and disarm if 2)
        if armed and a.fs_crash_check and mode != MANUAL and (
                abs(held["roll"] - st.des_roll_rad) > CRASH_ANGLE_RAD
                or abs(held["pitch"] - st.des_pitch_rad) > CRASH_ANGLE_RAD):
            crash_since = t if crash_since is None else crash_since
            if t - crash_since >= CRASH_TIME_S:
                errs.append((t_rel_ns, ERR_CRASH_CHECK, 1))
                if a.fs_crash_check == 2:
                    armed = False
                    msgs.append((t_rel_ns, 2, "Crash: Disarming"))
                    evs.append((t_rel_ns, EV_DISARMED))
                else:
                    msgs.append((t_rel_ns, 4, "Crash: Going down"))
                    crash_since = math.inf  # warn once
        elif crash_since is not None and math.isfinite(crash_since):
            crash_since = None
        # disarmed: every motor at 1500 µs (AP_Motors6DOF, bluerov2.md §2.2)
        out = mix(frame, np.asarray(st.demand), motors) if armed else np.zeros(N)
        armed_log[k] = armed
        pwm = out_to_pwm(out, motors)
        f_curve = np.empty(N)
        for curve, idx in curve_groups:
            f_curve[idx] = curve.force(pwm[idx].astype(float), volt)
        f_cmd = np.clip(dir_true * f_curve, -f_rev, f_max)
        aff = [p.affine_at(t) for p in profiles]
        A = np.array([q[0] for q in aff])
        Bc = np.array([q[1] for q in aff])

        pwm_all[k] = pwm
        ctun_all[k] = (st.target_depth_m, st.climb_target_m_s, st.depth_est_m, st.climb_est_m_s,
                       st.demand[3], st.des_roll_rad, st.des_pitch_rad, st.des_yaw_rad)
        truth["t_s"][k], truth["z"][k], truth["depth_ref_m"][k] = t, eta[2], depth_target
        truth["volt_v"][k], truth["current_a"][k], truth["soc"][k] = volt, current, soc
        truth["sensor_depth_m"][k], truth["ardusub_depth_m"][k] = z_sensor, held["depth"]
        truth["wave_force_n"][k] = waves.at(t, eta[2])[0] if waves else 0.0
        truth["mode"][k] = mode
        truth["eta"][k], truth["nu"][k] = eta, nu
        truth["f_cmd"][k], truth["f_act"][k], truth["f_eff"][k] = f_cmd, f_act, A * f_act + Bc
        truth["gamma"][k] = [p.gamma_at(t) for p in profiles]
        truth["out"][k] = out
        if k < n:
            s_plant = plant.step(t, s_plant, f_cmd, A, Bc, dt)
            f_act = plant.forces(s_plant)
            current = bat.current_a(mission.battery, f_act)
            soc = bat.soc_after(mission.battery, soc, current, dt)
            volt = bat.terminal_voltage_v(mission.battery, soc, current)
        if progress is not None and (k % report_every == 0 or k == n):
            progress(k, n)
    if armed:
        evs.append((n * dt_ns, EV_DISARMED))

    def tns(idx):
        return start_ns + np.asarray(idx, dtype=np.int64) * dt_ns

    samples = {
        "depth": {"t_ns": tns(np.arange(n_d) * nd), "press_pa": depth_log[:, 0],
                  "depth_m": depth_log[:, 1], "ground_press_pa": depth_log[:, 2]},
        "ahrs": {"t_ns": tns(np.arange(n_a) * na), "roll_rad": ahrs_log[:, 0], "pitch_rad": ahrs_log[:, 1],
                 "yaw_rad": ahrs_log[:, 2], "p_rad_s": ahrs_log[:, 3], "q_rad_s": ahrs_log[:, 4],
                 "r_rad_s": ahrs_log[:, 5]},
        "servo": {"t_ns": tns(servo_idx), "pwm_us": pwm_all[servo_idx]},
        "status": {"t_ns": tns(status_idx), "volt_v": np.round(truth["volt_v"][status_idx], 3),
                   "current_a": np.round(truth["current_a"][status_idx], 2),
                   "consumed_mah": np.round((mission.battery.initial_soc - truth["soc"][status_idx])
                                            * mission.battery.capacity_ah * 1000, 1),
                   "mode": truth["mode"][status_idx], "target_depth_m": ctun_all[status_idx, 0],
                   "climb_target_m_s": ctun_all[status_idx, 1], "depth_est_m": ctun_all[status_idx, 2],
                   "climb_est_m_s": ctun_all[status_idx, 3], "throttle": ctun_all[status_idx, 4],
                   "des_roll_rad": ctun_all[status_idx, 5], "des_pitch_rad": ctun_all[status_idx, 6],
                   "des_yaw_rad": ctun_all[status_idx, 7]},
        "heartbeat": {"t_ns": tns(hb_idx), "mode": truth["mode"][hb_idx], "armed": armed_log[hb_idx]},
    }
    gt = ground_truth(mission, vp, names, motors, dir_true, waves)
    to_abs = [(start_ns + t, *rest) for t, *rest in modes]
    return RovResult(mission=mission, vehicle=vp, frame_spec=frame, motor_names=names, motors=motors,
                     direction_true=tuple(int(d) for d in dir_true), params=params, samples=samples,
                     truth=truth, ground_truth=gt, modes=to_abs,
                     messages=[(start_ns + t, sev, txt) for t, sev, txt in msgs],
                     errors=[(start_ns + t, s_, c) for t, s_, c in errs],
                     ev=[(start_ns + t, i) for t, i in evs],
                     param_changes=[(start_ns + t, nm, v) for t, nm, v in pchanges])


def ground_truth(m: RovMission, vp, names, motors: MotorParams, dir_true: np.ndarray,
                 waves: WaveLoads) -> dict[str, Any]:
    dt = m.control_dt_s
    faults = []
    for f in m.faults:
        k_on = int(math.ceil(f.onset_s / dt - 1e-9))
        faults.append(f.to_truth(onset_step_s=round(k_on * dt, 9)))
    for n in m.ardusub.misset_direction:
        faults.append({"thruster": names[n - 1], "kind": "misset_direction", "onset_s": 0.0,
                       "onset_step_s": 0.0, "gamma": 2.0, "logged_direction": motors.direction[n - 1],
                       "true_direction": int(dir_true[n - 1])})
    return {
        "mission": m.name, "seed": m.seed, "start_time_unix_s": m.start_time_unix_s, "control_dt_s": dt,
        "duration_s": m.duration_s, "vehicle_name": vp.name, "faults": faults,
        "motor_names": list(names), "mot_direction_logged": list(motors.direction),
        "mot_direction_true": [int(d) for d in dir_true],
        "model_errors": {"buoyancy_delta_n": m.plant.buoyancy_delta_n, "damping_scale": m.plant.damping_scale,
                         "added_mass_scale": m.plant.added_mass_scale,
                         "waves": {"period_s": list(m.waves.period_s),
                                   "heave_amplitude_n": list(m.waves.heave_amplitude_n),
                                   "pitch_amplitude_nm": list(m.waves.pitch_amplitude_nm),
                                   "phase_rad": list(waves.phase)}},
        "surface_pressure_pa": m.ardusub.surface_pressure_pa,
        "stored_ground_pressure_pa": (m.ardusub.ground_pressure_pa if m.ardusub.ground_pressure_pa is not None
                                      else m.ardusub.surface_pressure_pa),
        "battery": config.to_dict(m.battery),
    }
