"""MCAP ingest throughput vs mcap's plain ``iter_messages`` + ``json.loads``, same run.

Builds a 1-hour log in this project's own MCAP layout (JSON messages, zstd chunks):
/mares/attitude and /mares/thrusters at 50 Hz, /mares/depth at 20 Hz, /mares/surge,
/mares/reference and /mares/mode at 10 Hz: 150 messages/s, 540,000 messages. Then, in
this process, alternately:

* peer: ``mcap.reader.make_reader(f).iter_messages()`` with ``json.loads(message.data)``
  (the loop a user would write; it decodes and does nothing else);
* ours: ``mares_logs.ingest.open_log`` (decode + mapping + frame assembly: the whole
  ingest, producing a validated frame), and the decoder alone.

Prints best-of-N wall times, messages/s and the ratio ours/peer (> 1 means faster),
the same as whole processes (``mares-analyze ingest LOG -o frame.parquet`` against the peer
loop as a script; target >= 3x), and the peak memory of one ingest (tracemalloc, a separate untimed pass; numpy buffers
are traced) and the process's peak RSS.

    python benchmarks/ingest_mcap.py [--minutes 60] [--repeat 3] [--keep FILE]
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np

RATES_HZ = {"/mares/attitude": 50, "/mares/thrusters": 50, "/mares/depth": 20,
            "/mares/surge": 10, "/mares/reference": 10, "/mares/mode": 10}


def build_log(path: Path, minutes: float, seed: int = 1) -> int:
    """Write the synthetic log; returns the number of messages."""
    from mcap.writer import CompressionType, Writer

    rng = np.random.default_rng(seed)
    schemas = {
        "/mares/attitude": ("mares.Attitude", ["roll_rad", "pitch_rad", "yaw_rad", "pitch_rate_rad_s"]),
        "/mares/thrusters": ("mares.Thrusters", ["stern_n", "bow_n", "port_n", "stbd_n"]),
        "/mares/depth": ("mares.Depth", ["depth_m"]),
        "/mares/surge": ("mares.Surge", ["surge_mps", "source"]),
        "/mares/reference": ("mares.Reference", ["depth_m", "pitch_rad", "surge_mps"]),
        "/mares/mode": ("mares.Mode", ["mode"]),
    }
    t0_ns = 1_760_000_000 * 10**9
    duration_s = minutes * 60.0
    n = 0
    with path.open("wb") as fh:
        w = Writer(fh, compression=CompressionType.ZSTD, chunk_size=1 << 20)
        w.start(profile="", library="mares-logs benchmark")
        chans = {}
        for topic, (name, fields) in schemas.items():
            props = {f: ({"type": "string"} if f in ("source", "mode") else {"type": "number"})
                     for f in fields}
            sid = w.register_schema(name=name, encoding="jsonschema",
                                    data=json.dumps({"type": "object", "properties": props}).encode())
            chans[topic] = w.register_channel(topic=topic, message_encoding="json", schema_id=sid)
        # merge all topics' sample times into one time-ordered stream
        events = []
        for topic, hz in RATES_HZ.items():
            k = int(duration_s * hz)
            events.append((np.arange(k) * (10**9 // hz), np.full(k, list(RATES_HZ).index(topic))))
        ts = np.concatenate([e[0] for e in events])
        which = np.concatenate([e[1] for e in events])
        order = np.argsort(ts, kind="stable")
        topics = list(RATES_HZ)
        noise = rng.normal(size=(order.size, 4)).round(6)
        for i, j in enumerate(order):
            topic = topics[which[j]]
            t_ns = int(ts[j])
            s = t_ns * 1e-9
            r = noise[i]
            if topic == "/mares/attitude":
                msg = {"roll_rad": 0.01 * r[0], "pitch_rad": 0.1 * np.sin(0.05 * s) + 0.003 * r[1],
                       "yaw_rad": 0.5, "pitch_rate_rad_s": 0.005 * np.cos(0.05 * s) + 0.001 * r[2]}
            elif topic == "/mares/thrusters":
                msg = {"stern_n": 2.0 + r[0], "bow_n": 1.5 + r[1], "port_n": 10.0 + r[2],
                       "stbd_n": 10.0 + r[3]}
            elif topic == "/mares/depth":
                msg = {"depth_m": 5.0 + 2.0 * np.sin(0.01 * s) + 0.02 * r[0]}
            elif topic == "/mares/surge":
                msg = {"surge_mps": 1.0 + 0.01 * r[0], "source": "commanded"}
            elif topic == "/mares/reference":
                msg = {"depth_m": 5.0, "pitch_rad": 0.0, "surge_mps": 1.0}
            else:
                msg = {"mode": "normal"}
            w.add_message(chans[topic], log_time=t0_ns + t_ns, publish_time=t0_ns + t_ns,
                          data=json.dumps({k: float(v) if not isinstance(v, str) else v
                                           for k, v in msg.items()}).encode())
            n += 1
        w.finish()
    return n


def peer_loop(path: Path) -> int:
    from mcap.reader import make_reader

    n = 0
    with path.open("rb") as fh:
        for _schema, _channel, message in make_reader(fh).iter_messages():
            json.loads(message.data)
            n += 1
    return n


PEER_SCRIPT = """
import json, sys
from mcap.reader import make_reader
with open(sys.argv[1], "rb") as fh:
    for _schema, _channel, message in make_reader(fh).iter_messages():
        json.loads(message.data)
"""


def ours_ingest(path: Path) -> int:
    from mares_logs.ingest import open_log

    res = open_log(path)
    return res.raw_report.records_read


def ours_decode(path: Path) -> int:
    from mares_logs.ingest.mcap_decoder import DECODER

    return DECODER.decode(path).report.records_read


def best_time(fn, path: Path, repeat: int) -> tuple[float, int]:
    best, n = float("inf"), 0
    for _ in range(repeat):
        t = time.perf_counter()
        n = fn(path)
        best = min(best, time.perf_counter() - t)
    return best, n


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--minutes", type=float, default=60.0, help="log length (default 60)")
    ap.add_argument("--repeat", type=int, default=3, help="timed runs per contender (best is kept)")
    ap.add_argument("--keep", metavar="FILE", help="write/reuse the log at FILE instead of a temp file")
    args = ap.parse_args(argv)
    tmp = None
    if args.keep:
        path = Path(args.keep)
    else:
        tmp = tempfile.TemporaryDirectory()
        path = Path(tmp.name) / "bench.mcap"
    if not path.exists():
        t = time.perf_counter()
        n = build_log(path, args.minutes)
        print(f"built {path} ({n} messages, {path.stat().st_size / 1e6:.1f} MB) in "
              f"{time.perf_counter() - t:.1f} s", file=sys.stderr)
    # alternate contenders so drift in machine load hits both
    times = {"peer": float("inf"), "ingest": float("inf"), "decode": float("inf")}
    counts = {}
    for _ in range(args.repeat):
        for name, fn in (("peer", peer_loop), ("ingest", ours_ingest), ("decode", ours_decode)):
            dt, n = best_time(fn, path, 1)
            times[name] = min(times[name], dt)
            counts[name] = n
    if len(set(counts.values())) != 1:
        print(f"message counts differ: {counts}", file=sys.stderr)
        return 1
    n = counts["peer"]
    tracemalloc.start()
    ours_ingest(path)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    rss_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    # peak RSS of one ingest alone (fresh interpreter: imports + decode + frame). VmHWM, not
    # ru_maxrss: on Linux ru_maxrss survives exec, so a child would report this process's peak
    code = ("import sys; from mares_logs.ingest import open_log; from mares_logs.rss import peak_rss_mb; "
            "open_log(sys.argv[1]); print(peak_rss_mb())")
    alone = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True, text=True)
    alone_mb = float(alone.stdout.strip() or "nan")
    print(f"MCAP benchmark: {n} messages, {path.stat().st_size / 1e6:.1f} MB, best of {args.repeat}")
    print(f"  peer  iter_messages + json.loads : {times['peer']:7.2f} s  {n / times['peer']:10.0f} msg/s")
    print(f"  ours  open_log (decode+map+frame): {times['ingest']:7.2f} s  {n / times['ingest']:10.0f} msg/s"
          f"  ratio {times['peer'] / times['ingest']:.2f}x")
    print(f"  ours  decoder alone              : {times['decode']:7.2f} s  {n / times['decode']:10.0f} msg/s"
          f"  ratio {times['peer'] / times['decode']:.2f}x")
    print(f"  peak memory of one ingest: {peak / 1e6:.0f} MB traced (tracemalloc), "
          f"{alone_mb:.0f} MB peak RSS "
          f"of a fresh process doing only the ingest; this benchmark process's peak RSS {rss_mb:.0f} MB")
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from _whole_process import compare

    compare(path, PEER_SCRIPT, args.repeat, 3.0, "mcap iter_messages + json.loads script")
    if tmp is not None:
        tmp.cleanup()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
