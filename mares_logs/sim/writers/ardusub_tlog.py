"""ArduSub-style MAVLink telemetry (.tlog) of a simulated ROV (mares_logs.sim.ardusub).

What real ArduSub tlogs carry (ardusub-small.tlog, bluerov2.md §2.3, §5, §6.3), from system 1,
component 1, each packet preceded by its 8-byte big-endian Unix time [µs]:

* at the start: HEARTBEAT, STATUSTEXT firmware line and frame banner ("Frame: VECTORED_6DOF"),
  the PARAM_VALUE list (FRAME_CONFIG, MOT_n_DIRECTION, MOT_PWM_MIN/MAX, SERVOn_FUNCTION,
  BARO_SPEC_GRAV, BARO2_GND_PRESS, ...; param_index 0..n−1 as after a GCS download);
* HEARTBEAT at 1 Hz and on every mode change: type 12 (SUBMARINE), autopilot 3, custom_mode =
  the ArduSub mode number, base_mode = CUSTOM_MODE_ENABLED | SAFETY_ARMED while armed;
* SYS_STATUS at the status rate: voltage_battery [mV], current_battery [cA], battery_remaining;
* ATTITUDE at the AHRS rate; SCALED_PRESSURE2 (Bar30, baro instance 1) at the depth rate,
  press_abs [hPa], temperature [cdegC];
* GLOBAL_POSITION_INT at the status rate: relative_alt [mm, + up] = −ArduSub's depth, which is
  relative to the STORED surface reference (BARO2_GND_PRESS), not to the first sample;
* VFR_HUD (alt = −depth, climb, heading, throttle %) at the status rate;
* SERVO_OUTPUT_RAW at the servo rate: motor n on servo n (SERVOn_FUNCTION = 33 + n − 1), µs;
* STATUSTEXT for messages, PARAM_VALUE (param_index 65535, unsolicited) for parameter changes
  (the re-tared BARO2_GND_PRESS), a disarmed HEARTBEAT at the end.
"""

from __future__ import annotations

import math
import struct
from pathlib import Path

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from ...outputs import atomic_open
from ..ardusub.loop import RovResult
from .tlog import _Sink

SYSTEM_ID, COMPONENT_ID = 1, 1
ARMED = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mavlink.MAV_MODE_FLAG_SAFETY_ARMED
DISARMED = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED


def _servo_fields(pwm: np.ndarray) -> list[int]:
    ch = [0] * 16
    for i, p in enumerate(pwm[:16]):
        ch[i] = int(p)
    return ch


def write_ardusub_tlog(result: RovResult, path: str | Path) -> Path:
    path = Path(path)
    smp = result.samples
    t0 = int(smp["servo"]["t_ns"][0])
    a = result.mission.ardusub
    rows: list[tuple[int, int, int, object]] = []  # (t_ns, order, seq, builder)
    sink = _Sink()
    mav = mavlink.MAVLink(sink, srcSystem=SYSTEM_ID, srcComponent=COMPONENT_ID)

    def ms(t: int) -> int:
        return int((t - t0) // 1_000_000)

    def heartbeat(mode: int, base: int):
        return lambda: mav.heartbeat_encode(mavlink.MAV_TYPE_SUBMARINE, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                            base, int(mode), mavlink.MAV_STATE_ACTIVE)

    # start of log: heartbeat, banner, parameter list
    rows.append((t0, 0, -1, heartbeat(result.modes[0][1], ARMED)))
    names = list(result.params)
    for i, name in enumerate(names):
        rows.append((t0, 1, i, lambda name=name, i=i: mav.param_value_encode(
            name.encode(), float(result.params[name]), mavlink.MAV_PARAM_TYPE_REAL32, len(names), i)))
    for i, (t, sev, text) in enumerate(result.messages):
        rows.append((int(t), 2, i, lambda sev=sev, text=text: mav.statustext_encode(sev, text.encode()[:50])))
    for i, (t, name, value) in enumerate(result.param_changes):
        rows.append((int(t), 1, len(names) + i, lambda name=name, value=value: mav.param_value_encode(
            name.encode(), float(value), mavlink.MAV_PARAM_TYPE_REAL32, len(names), 65535)))
    hb = smp["heartbeat"]
    for i, (t, mode, armed) in enumerate(zip(hb["t_ns"], hb["mode"], hb["armed"])):
        rows.append((int(t), 0, i, heartbeat(int(mode), ARMED if armed else DISARMED)))
    for i, (t, mode, _reason) in enumerate(result.modes[1:]):
        rows.append((int(t), 0, 10**6 + i, heartbeat(int(mode), ARMED)))
    t_end = int(hb["t_ns"][-1]) if hb["t_ns"].size else t0
    last_t = max(t_end, int(smp["servo"]["t_ns"][-1]))
    rows.append((last_t, 9, 0, heartbeat(int(hb["mode"][-1]), DISARMED)))

    at = smp["ahrs"]
    for i, t in enumerate(at["t_ns"]):
        rows.append((int(t), 3, i, lambda t=int(t), i=i: mav.attitude_encode(
            ms(t), float(at["roll_rad"][i]), float(at["pitch_rad"][i]), float(at["yaw_rad"][i]),
            float(at["p_rad_s"][i]), float(at["q_rad_s"][i]), float(at["r_rad_s"][i]))))
    dp = smp["depth"]
    temp_cdeg = int(round(a.water_temperature_c * 100))
    for i, t in enumerate(dp["t_ns"]):
        rows.append((int(t), 4, i, lambda t=int(t), i=i: mav.scaled_pressure2_encode(
            ms(t), float(dp["press_pa"][i]) / 100.0, 0.0, temp_cdeg)))
    st = smp["status"]
    cap_mah = result.mission.battery.capacity_ah * 1000
    d_idx = np.clip(np.searchsorted(dp["t_ns"], st["t_ns"], side="right") - 1, 0, dp["t_ns"].size - 1)
    a_idx = np.clip(np.searchsorted(at["t_ns"], st["t_ns"], side="right") - 1, 0, at["t_ns"].size - 1)
    for i, t in enumerate(st["t_ns"]):
        t = int(t)
        depth = float(dp["depth_m"][d_idx[i]])
        heading_deg = math.degrees(float(at["yaw_rad"][a_idx[i]])) % 360.0
        climb = float(st["climb_est_m_s"][i])
        climb_up = -climb if math.isfinite(climb) else 0.0
        remaining = int(max(0, min(100, round(100 * (1 - st["consumed_mah"][i] / cap_mah)))))
        rows.append((t, 5, i, lambda i=i, remaining=remaining: mav.sys_status_encode(
            0, 0, 0, 200, int(round(st["volt_v"][i] * 1000)), int(round(st["current_a"][i] * 100)), remaining,
            0, 0, 0, 0, 0, 0)))
        rows.append((t, 6, i, lambda t=t, depth=depth, heading_deg=heading_deg, climb_up=climb_up:
                     mav.global_position_int_encode(ms(t), 0, 0, int(round(-depth * 1000)),
                                                    int(round(-depth * 1000)), 0, 0,
                                                    int(round(-climb_up * 100)),
                                                    int(round(heading_deg * 100)) % 36000)))
        thr = float(st["throttle"][i])
        rows.append((t, 7, i, lambda depth=depth, heading_deg=heading_deg, climb_up=climb_up, thr=thr:
                     mav.vfr_hud_encode(0.0, 0.0, int(heading_deg) % 360, int(round(50 * (thr + 1))),
                                        -depth, climb_up)))
    sv = smp["servo"]
    for i, t in enumerate(sv["t_ns"]):
        ch = _servo_fields(sv["pwm_us"][i])
        rows.append((int(t), 8, i, lambda t=int(t), ch=ch: mav.servo_output_raw_encode(
            int((t - t0) // 1000) & 0xFFFFFFFF, 0, *ch)))
    rows.sort(key=lambda r: (r[0], r[1], r[2]))
    with atomic_open(path, "wb", what="sample log") as fh:
        for t_ns, _, _, build in rows:
            mav.send(build())
            fh.write(struct.pack(">Q", t_ns // 1000))
            fh.write(sink.buf)
    return path
