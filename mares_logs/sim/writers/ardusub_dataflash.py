"""ArduPilot DataFlash (.bin) of a simulated ArduSub ROV, with the records real ArduSub logs have.

Formats as in ArduSub 4.x logs (ardusub-sea-guided.BIN / ardusub-bench.BIN, bluerov2.md §2.3,
§5, §6.3); TimeUS = µs since the start of the log:

* FMT / FMTU (BARO.I and BAT.Inst marked as instance columns);
* PARM (TimeUS, Name, Value, Default) parameter dump at the start and each later change;
* MSG: firmware line, "Frame: VECTORED[_6DOF]" banner, failsafe messages;
* MODE (TimeUS, Mode, ModeNum, Rsn) at the start and each change (Rsn 1 pilot, 4 battery failsafe);
* EV (10 ARMED, 163/164 SURFACED/NOT_SURFACED, 11 DISARMED), ERR (Subsys 6 battery failsafe);
* ATT (degrees, DesRoll/DesPitch/DesYaw from the controller) and RATE (deg/s) at the AHRS rate;
* RCOU C1..C14 at the servo rate: motor n on Cn (SERVOn_FUNCTION 33 + n − 1), unused 0;
* BARO instance 0 (board air baro, logged only) and instance 1 (Bar30: Alt = −ArduSub depth
  [m, + up] w.r.t. BARO2_GND_PRESS, Press [Pa]) at the depth rate;
* BAT (Volt, Curr, CurrTot mAh, EnrgTot Wh, RemPct) and CTUN (ThI, ThO, ThH, DAlt, Alt, BAlt,
  DCRt, CRt; m and cm/s, + up) at the status rate.
"""

from __future__ import annotations

import math
import struct
from pathlib import Path

import numpy as np

from ...outputs import atomic_open
from ..ardusub.loop import RovResult
from .dataflash import _STRUCT, HEAD

#: (type id, name, format, columns) in the order records of equal time are written.
TYPES = (
    (128, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns"),
    (64, "FMTU", "QBNN", "TimeUS,FmtType,UnitIds,MultIds"),
    (65, "PARM", "QNff", "TimeUS,Name,Value,Default"),
    (66, "MSG", "QZ", "TimeUS,Message"),
    (67, "MODE", "QMBB", "TimeUS,Mode,ModeNum,Rsn"),
    (68, "EV", "QB", "TimeUS,Id"),
    (69, "ERR", "QBB", "TimeUS,Subsys,ECode"),
    (70, "ATT", "QffffffB", "TimeUS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw,AEKF"),
    (71, "RATE", "Qffffffffffff", "TimeUS,RDes,R,ROut,PDes,P,POut,YDes,Y,YOut,ADes,A,AOut"),
    (72, "BARO", "QBfffcfIffB", "TimeUS,I,Alt,AltAMSL,Press,Temp,CRt,SMS,Offset,GndTemp,Health"),
    (73, "BAT", "QBfffffcfBBB", "TimeUS,Inst,Volt,VoltR,Curr,CurrTot,EnrgTot,Temp,Res,RemPct,H,SH"),
    (74, "CTUN", "Qffffffffffhh", "TimeUS,ThI,ABst,ThO,ThH,DAlt,Alt,BAlt,DSAlt,SAlt,TAlt,DCRt,CRt"),
    (75, "RCOU", "QHHHHHHHHHHHHHH", "TimeUS,C1,C2,C3,C4,C5,C6,C7,C8,C9,C10,C11,C12,C13,C14"),
)
_BY_NAME = {name: (tid, fmt, cols) for tid, name, fmt, cols in TYPES}
_ORDER = {name: i for i, (_, name, _, _) in enumerate(TYPES)}
_PACKERS = {name: struct.Struct("<" + "".join(_STRUCT[c] for c in fmt)) for _, name, fmt, _ in TYPES}
_SCALED = {"c": 100.0, "C": 100.0, "e": 100.0, "E": 100.0}
AIR_BARO_TEMP_C = 35.0  # inside the electronics tube (real logs: 44-47 °C on the bench)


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


def _fmt(tid: int, name: str, fmt: str, cols: str) -> bytes:
    return HEAD + bytes([128]) + struct.pack("<BB4s16s64s", tid, 3 + _PACKERS[name].size, name.encode(),
                                             fmt.encode(), cols.encode())


def _nan0(x: float) -> float:
    return x if math.isfinite(x) else 0.0


def write_ardusub_dataflash(result: RovResult, path: str | Path) -> Path:
    path = Path(path)
    smp = result.samples
    t0 = int(smp["servo"]["t_ns"][0])
    m = result.mission
    rows: list[tuple[int, int, int, bytes]] = []

    def us(t) -> int:
        return int((int(t) - t0) // 1000)

    def add(t, name, i, *values):
        rows.append((int(t), _ORDER[name], i, _record(name, us(t), *values)))

    for i, (name, value) in enumerate(result.params.items()):
        add(t0, "PARM", i, name.encode()[:16], float(value), float(value))
    for i, (t, name, value) in enumerate(result.param_changes):
        add(t, "PARM", len(result.params) + i, name.encode()[:16], float(value), float(value))
    for i, (t, _sev, text) in enumerate(result.messages):
        add(t, "MSG", i, text.encode()[:64])
    for i, (t, mode, reason) in enumerate(result.modes):
        add(t, "MODE", i, int(mode), int(mode), int(reason))
    for i, (t, ev) in enumerate(result.ev):
        add(t, "EV", i, int(ev))
    for i, (t, sub, code) in enumerate(result.errors):
        add(t, "ERR", i, int(sub), int(code))

    at, st = smp["ahrs"], smp["status"]
    s_idx = np.clip(np.searchsorted(st["t_ns"], at["t_ns"], side="right") - 1, 0, st["t_ns"].size - 1)
    for i, t in enumerate(at["t_ns"]):
        j = s_idx[i]
        add(t, "ATT", i, math.degrees(st["des_roll_rad"][j]), math.degrees(at["roll_rad"][i]),
            math.degrees(st["des_pitch_rad"][j]), math.degrees(at["pitch_rad"][i]),
            math.degrees(_nan0(st["des_yaw_rad"][j])) % 360.0, math.degrees(at["yaw_rad"][i]) % 360.0, 3)
        p, q, r = (math.degrees(at[k][i]) for k in ("p_rad_s", "q_rad_s", "r_rad_s"))
        add(t, "RATE", i, 0.0, p, 0.0, 0.0, q, 0.0, 0.0, r, 0.0, 0.0, 0.0, 0.0)
    dp = smp["depth"]
    air_gnd = m.ardusub.air_baro_ground_pressure_pa
    for i, t in enumerate(dp["t_ns"]):
        # instance 0: the board's air barometer in the sealed tube (constant pressure here)
        add(t, "BARO", 2 * i, 0, 0.0, 0.0, air_gnd, AIR_BARO_TEMP_C, 0.0, us(t) // 1000, 0.0,
            AIR_BARO_TEMP_C, 1)
        alt = -float(dp["depth_m"][i])
        crt = 0.0 if i == 0 else \
            (alt + float(dp["depth_m"][i - 1])) / ((int(t) - int(dp["t_ns"][i - 1])) * 1e-9)
        add(t, "BARO", 2 * i + 1, 1, alt, alt, float(dp["press_pa"][i]), m.ardusub.water_temperature_c, crt,
            us(t) // 1000, 0.0, m.ardusub.water_temperature_c, 1)
    cap = m.battery.capacity_ah * 1000
    d_idx = np.clip(np.searchsorted(dp["t_ns"], st["t_ns"], side="right") - 1, 0, dp["t_ns"].size - 1)
    energy_wh = 0.0
    prev_t = None
    for i, t in enumerate(st["t_ns"]):
        v, c = float(st["volt_v"][i]), float(st["current_a"][i])
        if prev_t is not None:
            energy_wh += v * c * (int(t) - prev_t) * 1e-9 / 3600.0
        prev_t = int(t)
        used = float(st["consumed_mah"][i])
        rem = int(max(0, min(100, round(100 * (1 - used / cap)))))
        add(t, "BAT", i, 0, v, v + c * m.battery.resistance_ohm, c, used, energy_wh, 0.0,
            m.battery.resistance_ohm, rem, 1, 0)
        thr = float(st["throttle"][i])
        baro_alt = -float(dp["depth_m"][d_idx[i]])
        add(t, "CTUN", i, 0.5 * (thr + 1.0), 0.0, 0.5 * (thr + 1.0), 0.5,
            -_nan0(float(st["target_depth_m"][i])), -_nan0(float(st["depth_est_m"][i])), baro_alt, 0.0, 0.0,
            0.0, int(round(-_nan0(float(st["climb_target_m_s"][i])) * 100)),
            int(round(-_nan0(float(st["climb_est_m_s"][i])) * 100)))
    sv = smp["servo"]
    for i, t in enumerate(sv["t_ns"]):
        ch = [0] * 14
        for n, p in enumerate(sv["pwm_us"][i][:14]):
            ch[n] = int(p)
        add(t, "RCOU", i, *ch)
    rows.sort(key=lambda r: (r[0], r[1], r[2]))
    with atomic_open(path, "wb", what="sample log") as fh:
        for tid, name, fmt, cols in TYPES:
            fh.write(_fmt(tid, name, fmt, cols))
        for name, inst in (("BARO", "I"), ("BAT", "Inst")):
            cols = _BY_NAME[name][2].split(",")
            fh.write(_record("FMTU", 0, _BY_NAME[name][0], "".join("#" if c == inst else "-" for c in cols),
                             "-" * len(cols)))
        for _, _, _, rec in rows:
            fh.write(rec)
    return path
