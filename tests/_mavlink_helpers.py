"""Reference decoding with pymavlink itself (the peer our bulk decoders must equal)."""

from __future__ import annotations

import os
from collections import defaultdict
from pathlib import Path

import numpy as np


def pymavlink_tlog(path: Path, dialect: str = "ardupilotmega", source: tuple[int, int] | None = (1, 1)):
    """{type: {"_t": [...], field: [...]}} from a plain pymavlink ``recv_match`` loop, arrays
    flattened as ``name[i]``; BAD_DATA / UNKNOWN_* counted under "_bad"/"_unknown"."""
    os.environ["MAVLINK20"] = "1"
    from pymavlink import mavutil

    conn = mavutil.mavlink_connection(str(path), dialect=dialect)
    out: dict[str, dict[str, list]] = defaultdict(lambda: defaultdict(list))
    counts = {"_bad": 0, "_unknown": 0}
    while True:
        m = conn.recv_match()
        if m is None:
            break
        typ = m.get_type()
        if typ == "BAD_DATA":
            counts["_bad"] += 1
            continue
        if typ.startswith("UNKNOWN"):
            counts["_unknown"] += 1
            continue
        if source is not None and (m.get_srcSystem(), m.get_srcComponent()) != source:
            continue
        d = out[typ]
        d["_t"].append(m._timestamp)  # "_t": MANUAL_CONTROL has a field named t
        for f in m.get_fieldnames():
            v = getattr(m, f)
            if isinstance(v, list):
                for i, x in enumerate(v):
                    d[f"{f}[{i}]"].append(x)
            else:
                d[f].append(v)
    conn.close()
    return out, counts


def assert_tables_equal(raw, ref) -> int:
    """Every message type and field pymavlink produced equals the bulk decoder's; returns the
    number of values compared."""
    n = 0
    assert set(ref) <= set(raw.tables), sorted(set(ref) - set(raw.tables))
    for typ, cols in ref.items():
        tab = raw.tables[typ]
        assert len(tab) == len(cols["_t"]), (typ, len(tab), len(cols["_t"]))
        np.testing.assert_array_equal(tab.t, np.asarray(cols["_t"], dtype=np.float64), err_msg=typ)
        for f, vals in cols.items():
            if f == "_t":
                continue
            got = tab.fields[f]
            if got.dtype == object:
                assert got.tolist() == vals, (typ, f)
            else:
                # assert_array_equal treats NaN == NaN (pymavlink keeps NaN floats as NaN)
                np.testing.assert_array_equal(got, np.asarray(vals, dtype=got.dtype), err_msg=f"{typ}.{f}")
            n += len(vals)
    return n


def dfreader_tables(path: Path):
    """{type: {field: [...]}} from pymavlink's DFReader (``recv_match`` loop), 'a' arrays
    flattened as ``name[i]``."""
    from pymavlink import DFReader

    r = DFReader.DFReader_binary(str(path))
    out: dict[str, dict[str, list]] = defaultdict(lambda: defaultdict(list))
    while True:
        m = r.recv_match()
        if m is None:
            break
        typ = m.get_type()
        d = out[typ]
        for f in m.fmt.columns:
            v = getattr(m, f)
            if not isinstance(v, str | int | float):
                for i, x in enumerate(v):
                    d[f"{f}[{i}]"].append(x)
            else:
                d[f].append(v)
    return out


def assert_dataflash_equal(raw, ref, skip=("FMT",)) -> int:
    n = 0
    for typ, cols in ref.items():
        if typ in skip:
            continue
        tab = raw.tables[typ]
        for f, vals in cols.items():
            got = tab.fields[f]
            assert len(got) == len(vals), (typ, f, len(got), len(vals))
            if got.dtype == object:
                assert got.tolist() == vals, (typ, f)
            else:
                np.testing.assert_array_equal(got, np.asarray(vals, dtype=got.dtype), err_msg=f"{typ}.{f}")
            n += len(vals)
    return n


def write_tlog(path: Path, n: int = 200, v1: bool = True, signed: bool = True,
               t0_unix: float = 1_700_000_000.0) -> dict[str, int]:
    """A small tlog written with pymavlink: MAVLink 2 (trailing-zero truncated), MAVLink 1
    and signed packets, arrays and strings, a ground station's heartbeats. Returns counts of
    the packet flavours written."""
    import math

    from pymavlink.dialects.v20 import ardupilotmega as mav

    veh = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    sveh = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    if signed:
        sveh.signing.secret_key = bytes(range(32))
        sveh.signing.sign_outgoing = True
        sveh.signing.timestamp = 1
    gcs = mav.MAVLink(None, srcSystem=255, srcComponent=190)
    info = {"v1": 0, "signed": 0, "truncated": 0, "packets": 0}
    with path.open("wb") as fh:
        for k in range(n):
            t = k * 0.02
            stamp = int((t0_unix + t) * 1e6).to_bytes(8, "big")
            msgs = [(veh, veh.attitude_encode(k * 20, 0.1 * math.sin(t), 0.2 * math.cos(t), -1.0 + k * 1e-3,
                                              0.01, -0.02, float("nan") if k == 7 else 0.03), False)]
            pwm = [1500 + (k * 7 + i * 13) % 400 for i in range(8)]
            msgs.append((veh, veh.servo_output_raw_encode(k, 0, *pwm, *([0] * 8)), False))
            if k % 5 == 0:
                sp2 = veh.scaled_pressure2_encode(k * 20, 1013.25 + k * 0.1, 0.0, 1500 - k, 0)
                msgs.append((veh, sp2, v1))
            if k % 10 == 0:
                hb = veh.heartbeat_encode(mav.MAV_TYPE_SUBMARINE, mav.MAV_AUTOPILOT_ARDUPILOTMEGA, 209, 2,
                                          mav.MAV_STATE_ACTIVE)
                msgs.append((veh, hb, False))
                msgs.append((gcs, gcs.heartbeat_encode(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0,
                                                       mav.MAV_STATE_ACTIVE), False))
                msgs.append((veh, veh.statustext_encode(6, f"event {k} ok".encode()), False))
                msgs.append((veh, veh.named_value_float_encode(k * 20, b"z_d", 2.5 + k), False))
            if k % 25 == 0:
                arr = [float(i) * 0.5 for i in range(58)]
                msgs.append((veh, veh.debug_float_array_encode(k, b"dbg", 3, arr), False))
            if signed and k % 7 == 0:
                msgs.append((sveh, sveh.vfr_hud_encode(0.5, 0.4, 90, 50, -1.0, 0.1), False))
            for conn, m, force1 in msgs:
                buf = m.pack(conn, force_mavlink1=force1)
                info["packets"] += 1
                if force1:
                    info["v1"] += 1
                elif buf[2] & 1:
                    info["signed"] += 1
                elif buf[1] < m.unpacker.size:
                    info["truncated"] += 1
                fh.write(stamp + bytes(buf))
    return info


def write_mares_tlog(path: Path, seconds: float = 20.0, rho: float = 1025.0, g: float = 9.81,
                     t0_unix: float = 1_760_000_000.0) -> dict[str, np.ndarray]:
    """A tlog in this project's own layout (notes/mapping-spec.md), with known truth:
    depth z(t) = 2 + 0.5 t [m], pitch 0.05 sin t, stern_only (101) after half time."""
    import math

    from pymavlink.dialects.v20 import ardupilotmega as mav

    veh = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    gcs = mav.MAVLink(None, srcSystem=255, srcComponent=190)
    truth = {"t": [], "z": [], "pwm_stern": []}
    with path.open("wb") as fh:
        for k in range(int(seconds * 50)):
            t = k / 50.0
            stamp = int((t0_unix + t) * 1e6).to_bytes(8, "big")
            out = [veh.attitude_encode(k * 20, 0.0, 0.05 * math.sin(t), 0.1, 0.0, 0.05 * math.cos(t), 0.0)]
            pwm = [1600, 1600, 1500 + (k % 300), 1500 - (k % 300)]
            out.append(veh.servo_output_raw_encode(k * 20000, 0, *pwm, *([0] * 12)))
            if k % 5 == 0:
                z = 2.0 + 0.5 * t
                out.append(veh.scaled_pressure2_encode(k * 20, 1013.25 + z * rho * g / 100.0, 0.0, 1500, 0))
                out.append(veh.vfr_hud_encode(0.0, 1.0, 0, 50, -z, 0.0))
                for name, v in ((b"z_d", 5.0), (b"theta_d", 0.0), (b"u_d", 1.0)):
                    out.append(veh.named_value_float_encode(k * 20, name, v))
                truth["t"].append(t0_unix + t)
                truth["z"].append(z)
            if k % 50 == 0:
                mode = 2 if t < seconds / 2 else 101
                out.append(veh.heartbeat_encode(mav.MAV_TYPE_SUBMARINE, mav.MAV_AUTOPILOT_ARDUPILOTMEGA, 209,
                                                mode, mav.MAV_STATE_ACTIVE))
            if k == 10:
                out.append(veh.statustext_encode(4, b"bow thruster fault injected"))
            data = b"".join(stamp + bytes(m.pack(veh)) for m in out)
            if k % 50 == 0:
                hb = gcs.heartbeat_encode(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0)
                data += stamp + bytes(hb.pack(gcs))
            fh.write(data)
    return {k: np.asarray(v) for k, v in truth.items()}


def write_dataflash_text(bin_path: Path, out: Path) -> Path:
    """The text (.log) form of a .bin log, one ``NAME, v1, v2, ...`` line per record, written
    from pymavlink's DFReader (as ArduPilot's text logs and mavlogdump print them)."""
    from pymavlink import DFReader

    r = DFReader.DFReader_binary(str(bin_path))
    with out.open("w") as fh:
        while True:
            m = r.recv_match()
            if m is None:
                break
            vals = [str(getattr(m, c)) for c in m.fmt.columns]
            fh.write(m.get_type() + ", " + ", ".join(vals) + "\n")
    return out


def dfreader_text_tables(path: Path):
    from pymavlink import DFReader

    r = DFReader.DFReader_text(str(path))
    out: dict[str, dict[str, list]] = defaultdict(lambda: defaultdict(list))
    while True:
        m = r.recv_match()
        if m is None:
            break
        for c in m.fmt.columns:
            out[m.get_type()][c].append(getattr(m, c))
    return out


def record_offsets(data: bytes) -> np.ndarray:
    """Where each ``[8-byte time][packet]`` record of a clean tlog starts (a plain walk over the
    declared lengths: independent of the decoder under test)."""
    pos, p, n = [], 0, len(data)
    while p + 9 < n:
        m = p + 8
        length = data[m + 1] + (8 if data[m] == 0xFE else 12 + (13 if data[m + 2] & 1 else 0))
        pos.append(p)
        p = m + length
    return np.asarray(pos, dtype=np.int64)


def replicate_tlog(src: Path, dst: Path, target_bytes: int, period_s: float) -> int:
    """Write the clean tlog ``src`` into ``dst`` again and again until ``dst`` holds about
    ``target_bytes``, copy k's timestamps shifted by k * ``period_s``: a log of hundreds of MB
    built in a second (numpy rewrites the 8-byte times), for memory tests. Returns the number
    of copies."""
    data = src.read_bytes()
    arr = np.frombuffer(data, dtype=np.uint8)
    idx = record_offsets(data)[:, None] + np.arange(8)
    us = arr[idx].copy().view(">u8").reshape(-1).astype(np.int64)
    out = arr.copy()
    copies = max(1, int(target_bytes) // len(data))
    with dst.open("wb") as fh:
        for k in range(copies):
            out[idx] = (us + int(round(k * period_s * 1e6))).astype(">u8").view(np.uint8).reshape(-1, 8)
            fh.write(out.tobytes())
    return copies
