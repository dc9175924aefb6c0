"""MAVLink telemetry (.tlog) writer in the ArduSub style (notes/mapping-spec.md, "mares-tlog").

MAVLink 2 packets of the ``ardupilotmega`` dialect from system 1, component 1, each preceded
by the 8-byte big-endian Unix time in microseconds that ground stations (QGroundControl,
MAVProxy) write in .tlog files:

* HEARTBEAT, 1 Hz and on every mode change: type SUBMARINE, autopilot ARDUPILOTMEGA,
  custom_mode 2 = normal (ALT_HOLD), 101 = stern_only, 102 = bow_only;
* ATTITUDE at the AHRS rate: roll, pitch, yaw [rad], pitchspeed = q [rad/s] (float32);
* SCALED_PRESSURE2 at the depth rate: press_abs [hPa] = 1013.25 + ρ g y_z / 100 (ρ, g from
  the vehicle file), temperature 15 °C;
* SERVO_OUTPUT_RAW at the control rate: servo1 port, servo2 stbd, servo3 stern, servo4 bow
  [µs] = round(curve⁻¹(f_cmd));
* VFR_HUD at the reference rate: groundspeed = airspeed = surge reference u_d (commanded),
  alt = −depth reading, heading [deg];
* NAMED_VALUE_FLOAT "z_d", "theta_d", "u_d" at the reference rate;
* STATUSTEXT for every event (text cut to 50 bytes), severity INFO.

PWM goes through the vehicle file's thrust curve (``thrust_curve``: piecewise linear, dead
band around 1500 µs), rounded to whole microseconds, so the tlog's forces are quantised to
~0.04 N and forces inside the dead band read back as 0.
"""

from __future__ import annotations

import math
import struct
from pathlib import Path

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from ...outputs import atomic_open
from ..closed_loop import SimResult

SURFACE_PRESSURE_HPA = 1013.25
TEMPERATURE_CDEG = 1500
CUSTOM_MODE = {"normal": 2, "stern_only": 101, "bow_only": 102, "other": 0}
SYSTEM_ID, COMPONENT_ID = 1, 1


class _Sink:
    """File-like object for pymavlink: collects the last packed buffer."""

    def __init__(self):
        self.buf = b""

    def write(self, b: bytes) -> None:
        self.buf = bytes(b)


def pressure_hpa(depth_m: np.ndarray | float, rho: float, g: float) -> np.ndarray:
    return SURFACE_PRESSURE_HPA + rho * g * np.asarray(depth_m) / 100.0


def write_tlog(result: SimResult, path: str | Path) -> Path:
    path = Path(path)
    vp = result.vehicle
    rho, g = vp.rigid_body.rho_kg_m3, vp.rigid_body.g_m_s2
    curve = vp.thrust_curve
    smp = result.samples
    t_start = int(smp["thrusters"]["t_ns"][0])
    rows: list[tuple[int, int, int, object]] = []  # (t_ns, message order, seq, builder)
    sink = _Sink()
    mav = mavlink.MAVLink(sink, srcSystem=SYSTEM_ID, srcComponent=COMPONENT_ID)

    def boot_ms(t_ns: int) -> int:
        return int((t_ns - t_start) // 1_000_000)

    md = smp["mode"]
    for i, (t, mode) in enumerate(zip(md["t_ns"], md["mode"])):
        rows.append((int(t), 0, i, lambda mode=mode: mav.heartbeat_encode(
            mavlink.MAV_TYPE_SUBMARINE, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA,
            mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mavlink.MAV_MODE_FLAG_SAFETY_ARMED,
            CUSTOM_MODE[str(mode)], mavlink.MAV_STATE_ACTIVE)))
    at = smp["attitude"]
    for i, t in enumerate(at["t_ns"]):
        rows.append((int(t), 1, i, lambda t=int(t), i=i: mav.attitude_encode(
            boot_ms(t), float(at["roll_rad"][i]), float(at["pitch_rad"][i]), float(at["yaw_rad"][i]),
            0.0, float(at["pitch_rate_rad_s"][i]), 0.0)))
    dp = smp["depth"]
    p_hpa = pressure_hpa(dp["depth_m"], rho, g)
    for i, t in enumerate(dp["t_ns"]):
        rows.append((int(t), 2, i, lambda t=int(t), i=i: mav.scaled_pressure2_encode(
            boot_ms(t), float(p_hpa[i]), 0.0, TEMPERATURE_CDEG)))
    th = smp["thrusters"]
    pwm = {k: np.rint(curve.pwm(th[f"{k}_n"])).astype(int) for k in ("port", "stbd", "stern", "bow")}
    for i, t in enumerate(th["t_ns"]):
        rows.append((int(t), 3, i, lambda t=int(t), i=i: mav.servo_output_raw_encode(
            int((t - t_start) // 1000) & 0xFFFFFFFF, 0, int(pwm["port"][i]), int(pwm["stbd"][i]),
            int(pwm["stern"][i]), int(pwm["bow"][i]), 0, 0, 0, 0)))
    rf = smp["reference"]
    depth_at = dict(zip(dp["t_ns"].tolist(), dp["depth_m"].tolist()))
    yaw_at = dict(zip(at["t_ns"].tolist(), at["yaw_rad"].tolist()))
    for i, t in enumerate(rf["t_ns"]):
        t = int(t)
        d = depth_at.get(t, math.nan)
        heading = int(round(math.degrees(yaw_at.get(t, 0.0)))) % 360
        rows.append((t, 4, i, lambda i=i, d=d, heading=heading: mav.vfr_hud_encode(
            float(rf["surge_mps"][i]), float(rf["surge_mps"][i]), heading, 0,
            -d if math.isfinite(d) else 0.0, 0.0)))
        for j, (name, key) in enumerate((("z_d", "depth_m"), ("theta_d", "pitch_rad"), ("u_d", "surge_mps"))):
            rows.append((t, 5 + j, i, lambda t=t, i=i, name=name, key=key: mav.named_value_float_encode(
                boot_ms(t), name.encode(), float(rf[key][i]))))
    for i, (t, _kind, text) in enumerate(result.events):
        rows.append((int(t), 8, i, lambda text=text: mav.statustext_encode(
            mavlink.MAV_SEVERITY_INFO, text.encode("utf-8")[:50])))
    rows.sort(key=lambda r: (r[0], r[1], r[2]))
    with atomic_open(path, "wb", what="sample log") as fh:
        for t_ns, _, _, build in rows:
            mav.send(build())
            fh.write(struct.pack(">Q", t_ns // 1000))
            fh.write(sink.buf)
    return path
