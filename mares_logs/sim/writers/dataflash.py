"""ArduPilot DataFlash (.bin) writer, ArduSub layout, MARES channels (reads with the
``mares-dataflash`` preset, detected by the banner below).

A DataFlash log is a stream of records ``0xA3 0x95 <type> <body>``; FMT records (type 128)
declare each type's name, record length, format characters and column names before it is
used. Written types (names and columns as ArduSub logs them; only the columns listed):

* FMT, FMTU (marks BARO.I as the instance column, unit ``#``);
* MODE (TimeUS, Mode, ModeNum, Rsn) at the first report and every change: 2 = normal
  (ALT_HOLD), 101 = stern_only, 102 = bow_only, 0 = other;
* ATT (TimeUS, DesRoll, Roll, DesPitch, Pitch, DesYaw, Yaw, ErrRP, ErrYaw, AEKF) at the
  AHRS rate, centi-degrees (0.01° resolution), DesPitch = θ_d;
* RATE (TimeUS, RDes, R, ROut, PDes, P, POut, YDes, Y, YOut, ADes, A, AOut) at the AHRS rate,
  P = q [deg/s];
* RCOU (TimeUS, C1..C14) at the control rate [µs] through the vehicle's thrust curve:
  C1 port, C2 stbd, C5 bow, C7 stern (BlueROV2 Heavy vertical-motor slots), others 0;
* BARO instance 1 (TimeUS, I, Alt, AltAMSL, Press, Temp, CRt, SMS, Offset, GndTemp, Health)
  at the depth rate: Alt = −depth reading [m, + up], Press [Pa] = 101325 + ρ g depth;
* CTUN (TimeUS, DAlt, Alt, CRt) at the reference rate: DAlt = −z_d, Alt = −depth reading;
* MSG (TimeUS, Message): first the banner :data:`BANNER` at TimeUS 0 (it names this layout:
  the MARES channels carry no ArduSub MOT_/SERVO parameters, so the ArduSub preset would
  misread them), then one for each event.

* MREF (TimeUS, USpd) at the reference rate: the commanded surge speed u_d [m/s] (the surge
  speed has no ArduSub DataFlash message; this is the writer's own type, like the tlog's
  VFR_HUD.groundspeed = u_d).

TimeUS is microseconds since the start of the log (boot).
"""

from __future__ import annotations

import math
import struct
from pathlib import Path

import numpy as np

from ...outputs import atomic_open
from ..closed_loop import SimResult
from .tlog import CUSTOM_MODE, SURFACE_PRESSURE_HPA

HEAD = b"\xa3\x95"
#: first MSG of every log this writer makes; the ``mares-dataflash`` preset is matched by it
BANNER = "mares-logs MARES sim: C1 port, C2 stbd, C5 bow, C7 stern"
_STRUCT = {"b": "b", "B": "B", "h": "h", "H": "H", "i": "i", "I": "I", "q": "q", "Q": "Q", "f": "f",
           "d": "d", "n": "4s", "N": "16s", "Z": "64s", "c": "h", "C": "H", "e": "i", "E": "I", "M": "B"}
_SCALED = {"c": 100.0, "C": 100.0, "e": 100.0, "E": 100.0}

# (type id, name, format, columns), in the order records of equal time are written
TYPES = (
    (128, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns"),
    (64, "FMTU", "QBNN", "TimeUS,FmtType,UnitIds,MultIds"),
    (65, "MODE", "QMBB", "TimeUS,Mode,ModeNum,Rsn"),
    (66, "ATT", "QccccCCCCB", "TimeUS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw,ErrRP,ErrYaw,AEKF"),
    (67, "RATE", "Qffffffffffff", "TimeUS,RDes,R,ROut,PDes,P,POut,YDes,Y,YOut,ADes,A,AOut"),
    (68, "RCOU", "QHHHHHHHHHHHHHH", "TimeUS,C1,C2,C3,C4,C5,C6,C7,C8,C9,C10,C11,C12,C13,C14"),
    (69, "BARO", "QBfffcfIffB", "TimeUS,I,Alt,AltAMSL,Press,Temp,CRt,SMS,Offset,GndTemp,Health"),
    (70, "CTUN", "Qfff", "TimeUS,DAlt,Alt,CRt"),
    (71, "MSG", "QZ", "TimeUS,Message"),
    (72, "MREF", "Qf", "TimeUS,USpd"),
)
_BY_NAME = {name: (tid, fmt, cols) for tid, name, fmt, cols in TYPES}
_ORDER = {name: i for i, (_, name, _, _) in enumerate(TYPES)}


def _packer(fmt: str) -> struct.Struct:
    return struct.Struct("<" + "".join(_STRUCT[c] for c in fmt))


_PACKERS = {name: _packer(fmt) for _, name, fmt, _ in TYPES}


def _record(name: str, *values) -> bytes:
    tid, fmt, _ = _BY_NAME[name]
    vals = []
    for ch, v in zip(fmt, values):
        if ch in _SCALED:
            v = int(round(v * _SCALED[ch]))
        elif ch in "nNZ":
            v = v.encode("utf-8") if isinstance(v, str) else v
        vals.append(v)
    return HEAD + bytes([tid]) + _PACKERS[name].pack(*vals)


def _fmt_record(tid: int, name: str, fmt: str, cols: str) -> bytes:
    length = 3 + _PACKERS[name].size
    return HEAD + bytes([128]) + struct.pack("<BB4s16s64s", tid, length, name.encode(), fmt.encode(),
                                             cols.encode())


def write_dataflash(result: SimResult, path: str | Path) -> Path:
    path = Path(path)
    vp = result.vehicle
    rho, g = vp.rigid_body.rho_kg_m3, vp.rigid_body.g_m_s2
    curve = result.vehicle.thrust_curve
    smp = result.samples
    t_start = int(smp["thrusters"]["t_ns"][0])

    def us(t_ns) -> int:
        return int((int(t_ns) - t_start) // 1000)

    rows: list[tuple[int, int, int, bytes]] = []

    def add(t_ns, name, i, rec):
        rows.append((int(t_ns), _ORDER[name], i, rec))

    md = smp["mode"]
    prev = None
    for i, (t, mode) in enumerate(zip(md["t_ns"], md["mode"])):
        if mode != prev:
            n = CUSTOM_MODE[str(mode)]
            add(t, "MODE", i, _record("MODE", us(t), n, n, 0))
            prev = mode
    rf = smp["reference"]
    at = smp["attitude"]
    ref_t = rf["t_ns"]
    j_ref = np.clip(np.searchsorted(ref_t, at["t_ns"], side="right") - 1, 0, ref_t.size - 1)
    for i, t in enumerate(at["t_ns"]):
        yaw = math.degrees(float(at["yaw_rad"][i])) % 360.0
        add(t, "ATT", i, _record("ATT", us(t), 0.0, math.degrees(float(at["roll_rad"][i])),
                                 math.degrees(float(rf["pitch_rad"][j_ref[i]])),
                                 math.degrees(float(at["pitch_rad"][i])), yaw, yaw, 0.0, 0.0, 0))
        add(t, "RATE", i, _record("RATE", us(t), 0.0, 0.0, 0.0, 0.0,
                                  math.degrees(float(at["pitch_rate_rad_s"][i])), 0.0, 0.0, 0.0, 0.0,
                                  0.0, 0.0, 0.0))
    th = smp["thrusters"]
    pwm = {k: np.rint(curve.pwm(th[f"{k}_n"])).astype(int) for k in ("port", "stbd", "stern", "bow")}
    for i, t in enumerate(th["t_ns"]):
        ch = [int(pwm["port"][i]), int(pwm["stbd"][i]), 0, 0, int(pwm["bow"][i]), 0, int(pwm["stern"][i])]
        add(t, "RCOU", i, _record("RCOU", us(t), *ch, *([0] * 7)))
    dp = smp["depth"]
    for i, t in enumerate(dp["t_ns"]):
        d = float(dp["depth_m"][i])
        press = SURFACE_PRESSURE_HPA * 100.0 + rho * g * d
        add(t, "BARO", i, _record("BARO", us(t), 1, -d, -d, press, 15.0, 0.0, us(t) // 1000, 0.0, 15.0, 1))
    depth_at = dict(zip(dp["t_ns"].tolist(), dp["depth_m"].tolist()))
    for i, t in enumerate(ref_t):
        d = depth_at.get(int(t), math.nan)
        add(t, "CTUN", i, _record("CTUN", us(t), -float(rf["depth_m"][i]), -d, 0.0))
        add(t, "MREF", i, _record("MREF", us(t), float(rf["surge_mps"][i])))
    rows.append((t_start - 1, _ORDER["MSG"], -1, _record("MSG", 0, BANNER.encode("utf-8"))))
    for i, (t, _kind, text) in enumerate(result.events):
        add(t, "MSG", i, _record("MSG", us(t), text.encode("utf-8")[:64]))
    rows.sort(key=lambda r: (r[0], r[1], r[2]))
    with atomic_open(path, "wb", what="sample log") as fh:
        for tid, name, fmt, cols in TYPES:
            fh.write(_fmt_record(tid, name, fmt, cols))
        baro_cols = _BY_NAME["BARO"][2].split(",")
        units = "".join("#" if c == "I" else "-" for c in baro_cols)
        fh.write(_record("FMTU", 0, _BY_NAME["BARO"][0], units, "-" * len(baro_cols)))
        for _, _, _, rec in rows:
            fh.write(rec)
    return path
