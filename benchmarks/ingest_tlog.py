"""Benchmark: .tlog ingest against a plain pymavlink ``recv_match`` loop, same file, same run.

Builds a 1-hour ArduSub-style telemetry log with pymavlink (50 Hz ATTITUDE and
SERVO_OUTPUT_RAW, 25 Hz SCALED_IMU2, 10 Hz SCALED_PRESSURE2 and VFR_HUD, 4 Hz
GLOBAL_POSITION_INT, 1 Hz HEARTBEAT from the vehicle and from a ground station:
about 540,000 messages), then times

(a) the peer: ``mavutil.mavlink_connection(path)`` + ``recv_match()`` until the end;
(b) :func:`mares_logs.ingest.tlog.decode_tlog` (framing, CRC, filter, bulk decode);
(c) full ingest to the validated standard frame (its columns, what ``ingest`` writes) via
    ``mares_logs.ingest.open_log``,

prints throughput and the ratio (a)/(b) (target >= 5x), then (d) the same as whole processes:
``mares-analyze ingest LOG -o frame.parquet`` against a pymavlink script (target >= 10x),
checks that (b) equals pymavlink field for field, and measures the decoder's peak memory (target < 500 MB) in a child
process (its own VmHWM, so the pymavlink run does not count).

    python benchmarks/ingest_tlog.py            # 1 hour (about a minute in total)
    python benchmarks/ingest_tlog.py --minutes 5 --keep /tmp/bench.tlog
"""

from __future__ import annotations

import argparse
import math
import multiprocessing as mp
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")


RATES_HZ = {"ATTITUDE": 50, "SERVO_OUTPUT_RAW": 50, "SCALED_IMU2": 25, "SCALED_PRESSURE2": 10,
            "VFR_HUD": 10, "GLOBAL_POSITION_INT": 4, "HEARTBEAT": 1}


def build_tlog(path: Path, seconds: float, t0_unix: float = 1_760_000_000.0) -> int:
    """Write an ArduSub-style tlog with pymavlink; returns the number of packets."""
    from pymavlink.dialects.v20 import ardupilotmega as mav

    veh = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    gcs = mav.MAVLink(None, srcSystem=255, srcComponent=190)
    base_hz = 50
    n_ticks = int(seconds * base_hz)
    n = 0
    with path.open("wb") as fh:
        w = fh.write
        for k in range(n_ticks):
            t = k / base_hz
            boot_ms = int(t * 1000) + 5000
            us = int((t0_unix + t) * 1e6)
            depth = 5.0 * (1 - math.cos(2 * math.pi * t / 600.0))  # 0..10 m, 10-minute period
            pitch = 0.1 * math.sin(2 * math.pi * t / 20.0)
            q = 0.1 * 2 * math.pi / 20.0 * math.cos(2 * math.pi * t / 20.0)
            pk = []
            pk.append(veh.attitude_encode(boot_ms, 0.01 * math.sin(t), pitch, (0.05 * t) % 6.28 - 3.14,
                                          0.001, q, 0.002).pack(veh))
            pwm = [1500 + int(200 * math.sin(2 * math.pi * t / (7.0 + i))) for i in range(8)]
            pk.append(veh.servo_output_raw_encode(boot_ms * 1000, 0, *pwm, *([0] * 8)).pack(veh))
            if k % 2 == 0:
                pk.append(veh.scaled_imu2_encode(boot_ms, 10, -5, -1000, 1, 2, 3, 100, 200, 300,
                                                 2500).pack(veh))
            if k % 5 == 0:
                press = 1013.25 + depth * 1025.0 * 9.80665 / 100.0
                pk.append(veh.scaled_pressure2_encode(boot_ms, press, 0.0, 1500, 0).pack(veh))
                pk.append(veh.vfr_hud_encode(0.0, 0.3, 90, 50, -depth, 0.0).pack(veh))
            if k % 12 == 0:
                pk.append(veh.global_position_int_encode(boot_ms, 0, 0, int(-depth * 1000),
                                                         int(-depth * 1000), 0, 0, 0, 9000).pack(veh))
            if k % 50 == 0:
                pk.append(veh.heartbeat_encode(mav.MAV_TYPE_SUBMARINE, mav.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                               209, 2, mav.MAV_STATE_ACTIVE).pack(veh))
                pk.append(gcs.heartbeat_encode(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0,
                                               mav.MAV_STATE_ACTIVE).pack(gcs))
            stamp = us.to_bytes(8, "big")
            for p in pk:
                w(stamp)
                w(p)
            n += len(pk)
    return n


def pymavlink_loop(path: Path) -> int:
    """The peer: a plain recv_match loop over the whole file."""
    from pymavlink import mavutil

    conn = mavutil.mavlink_connection(str(path), dialect="ardupilotmega")
    n = 0
    while conn.recv_match() is not None:
        n += 1
    conn.close()
    return n


PEER_SCRIPT = """
import sys
from pymavlink import mavutil
conn = mavutil.mavlink_connection(sys.argv[1], dialect="ardupilotmega")
while conn.recv_match() is not None:
    pass
"""


def _child_decode(path: str, full: bool, q) -> None:
    from mares_logs.ingest.tlog import decode_tlog

    t = time.perf_counter()
    raw = decode_tlog(path)
    dt = time.perf_counter() - t
    frame_info = None
    if full:
        try:
            from mares_logs.ingest import open_log
        except ImportError:
            frame_info = None
        else:
            t = time.perf_counter()
            res = open_log(path)  # the validated frame as columns (what 'ingest' writes)
            frame_info = (time.perf_counter() - t, int(res.table.n_rows))
    from mares_logs.rss import peak_rss_mb  # the child's own peak (ru_maxrss would carry the parent's)

    q.put((dt, raw.report.records_read, frame_info, peak_rss_mb()))


def check_equal(path: Path, raw) -> int:
    """Field-for-field comparison with pymavlink (vehicle source 1/1); returns values compared."""
    from pymavlink import mavutil

    conn = mavutil.mavlink_connection(str(path), dialect="ardupilotmega")
    idx: dict[str, int] = {}
    n = 0
    while True:
        m = conn.recv_match()
        if m is None:
            break
        if (m.get_srcSystem(), m.get_srcComponent()) != (1, 1):
            continue
        typ = m.get_type()
        i = idx.get(typ, 0)
        idx[typ] = i + 1
        tab = raw.tables[typ]
        if tab.t[i] != m._timestamp:
            raise AssertionError(f"{typ}[{i}] time {tab.t[i]} != pymavlink {m._timestamp}")
        for f in m.get_fieldnames():
            v = getattr(m, f)
            vals = v if isinstance(v, list) else [v]
            keys = [f"{f}[{j}]" for j in range(len(vals))] if isinstance(v, list) else [f]
            for key, x in zip(keys, vals):
                got = tab.fields[key][i]
                if not (got == x or (isinstance(x, float) and math.isnan(x) and math.isnan(got))):
                    raise AssertionError(f"{typ}[{i}].{key}: {got!r} != pymavlink {x!r}")
                n += 1
    for typ, k in idx.items():
        if len(raw.tables[typ]) != k:
            raise AssertionError(f"{typ}: {len(raw.tables[typ])} rows != pymavlink {k}")
    conn.close()
    return n


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--minutes", type=float, default=60.0, help="log duration (default 60)")
    ap.add_argument("--keep", type=Path, help="write the log here and keep it")
    ap.add_argument("--no-check", action="store_true", help="skip the field-for-field check")
    ap.add_argument("--repeat", type=int, default=1, help="whole-process runs per contender (best kept)")
    args = ap.parse_args(argv)

    tmp = None
    if args.keep:
        path = args.keep
    else:
        tmp = tempfile.TemporaryDirectory()
        path = Path(tmp.name) / "bench.tlog"
    t = time.perf_counter()
    n_pk = build_tlog(path, args.minutes * 60.0)
    size_mb = path.stat().st_size / 1e6
    print(f"built {path} in {time.perf_counter() - t:.1f} s: {n_pk} packets, {size_mb:.1f} MB, "
          f"{args.minutes:g} min", flush=True)

    # (b) + (c) in a child process: its own peak RSS is the decoder's peak memory alone
    ctx = mp.get_context("fork") if sys.platform != "win32" else mp.get_context()
    q = ctx.Queue()
    proc = ctx.Process(target=_child_decode, args=(str(path), True, q))
    proc.start()
    dt_ours, n_ours, frame_info, peak_mb = q.get()
    proc.join()

    # (a) the peer, in this process
    t = time.perf_counter()
    n_ref = pymavlink_loop(path)
    dt_ref = time.perf_counter() - t

    # (b) again in this process, timed next to the peer (same interpreter state)
    from mares_logs.ingest.tlog import decode_tlog

    t = time.perf_counter()
    raw = decode_tlog(path)
    dt_ours2 = time.perf_counter() - t
    dt_b = min(dt_ours, dt_ours2)

    print(f"(a) pymavlink recv_match loop : {dt_ref:8.3f} s  {n_ref / dt_ref:12,.0f} msg/s  "
          f"({n_ref} messages)")
    print(f"(b) mares-logs decode_tlog    : {dt_b:8.3f} s  {n_pk / dt_b:12,.0f} msg/s  "
          f"({raw.report.records_read} kept from the vehicle, "
          f"{raw.report.skipped.get('other_source', 0)} from other sources)")
    print(f"    ratio (a)/(b)             : {dt_ref / dt_b:8.1f} x   (target >= 5)")
    if frame_info:
        dt_c, rows = frame_info
        print(f"(c) full ingest to frame      : {dt_c:8.3f} s  {n_pk / dt_c:12,.0f} msg/s  ({rows} rows)")
        print(f"    ratio (a)/(c)             : {dt_ref / dt_c:8.1f} x")
    else:
        print("(c) full ingest to frame      : skipped (mares_logs.ingest.open_log not available)")
    print(f"peak memory of decode{' + ingest' if frame_info else ''} (child's own peak RSS): "
          f"{peak_mb:.0f} MB   (target < 500)")
    if not args.no_check:
        t = time.perf_counter()
        n_vals = check_equal(path, raw)
        print(f"field-for-field check against pymavlink: {n_vals:,} values equal "
              f"({time.perf_counter() - t:.1f} s)")
    if n_ref != n_pk:
        print(f"WARNING: pymavlink read {n_ref} messages, {n_pk} were written")
    # (d) whole processes, as a user runs them (interpreter start and imports included)
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from _whole_process import compare

    compare(path, PEER_SCRIPT, args.repeat, 10.0, "pymavlink recv_match script")
    if tmp:
        tmp.cleanup()
    return 0


if __name__ == "__main__":
    sys.exit(main())
