"""Reliability on damaged, hostile and absurd inputs (issue 17): cases tried per category,
and how each ended. Seeded: the same cases on every run.

    python benchmarks/reliability.py                 # print the table
    python benchmarks/reliability.py --write-readme  # also replace the README's table

Each case runs the CLI in-process (``cli.main.main``) and is judged against what issue 17
asks for: outputs never replace inputs, the project's own DataFlash samples get the tlog's
verdict, one bad timestamp or message is dropped and counted (never the whole log), impossible
configuration values are refused naming the key, odd paths get a one-line error (no hang, no
traceback), fleet report names are unique and links relative. "ok" = the expected outcome;
anything else is listed under "unexpected" with the case.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import re
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "tests"))

from _ingest_helpers import T0_NS, mares_signals, write_json_mcap  # noqa: E402

from cli.main import main  # noqa: E402

SEED = 17
README_BEGIN = "<!-- reliability-table:begin (benchmarks/reliability.py --write-readme) -->"
README_END = "<!-- reliability-table:end -->"


def run(argv, timeout_s: int = 120) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()

    def alarm(*_):
        raise TimeoutError(f"no answer within {timeout_s} s")

    old = signal.signal(signal.SIGALRM, alarm)
    signal.alarm(timeout_s)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            rc = main([str(a) for a in argv])
    except TimeoutError as exc:
        rc, err = -1, io.StringIO(str(exc))
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    return rc, out.getvalue(), err.getvalue()


def one_line(err: str) -> bool:
    return len(err.strip().splitlines()) == 1 and "Traceback" not in err and "internal error" not in err


class Table:
    def __init__(self):
        self.rows: dict[str, dict] = {}

    def add(self, category: str, case: str, ok: bool, detail: str = "") -> None:
        r = self.rows.setdefault(category, {"cases": 0, "ok": 0, "bad": [], "seconds": 0.0})
        r["cases"] += 1
        r["ok"] += bool(ok)
        if not ok:
            r["bad"].append(f"{case}: {detail}"[:160])


def _mcap(path: Path, depth_msgs=None, depth_times=None) -> Path:
    t50, t10, pitch, q, depth = mares_signals(20.0)
    ns50 = (T0_NS + np.round(t50 * 1e9)).astype(np.int64)
    ns10 = (T0_NS + np.round(t10 * 1e9)).astype(np.int64)
    dm = [(int(n), {"depth_m": float(d)}) for n, d in zip(ns10, depth)]
    for i, v in (depth_msgs or {}).items():
        dm[i] = (dm[i][0], v)
    for i, tt in (depth_times or {}).items():
        dm[i] = (tt, dm[i][1])
    topics = {
        "/mares/depth": ("mares.Depth", dm),
        "/mares/attitude": ("mares.Attitude", [
            (int(n), {"roll_rad": 0.01, "pitch_rad": float(p), "yaw_rad": 0.3, "pitch_rate_rad_s": float(r)})
            for n, p, r in zip(ns50, pitch, q)]),
        "/mares/thrusters": ("mares.Thrusters", [
            (int(n), {"stern_n": 2.0, "bow_n": -1.0, "port_n": 8.0, "stbd_n": 8.5}) for n in ns50]),
    }
    return write_json_mcap(path, topics)


def outputs_onto_inputs(tab: Table, d: Path) -> None:
    cat = "outputs onto inputs (-o / --trace = an input, a symlink or hard link to it)"
    log = d / "dive.tlog"
    shutil.copyfile(REPO / "sample_logs" / "healthy_dive.tlog", log)
    (d / "link.tlog").symlink_to(log)
    os.link(log, d / "hard.tlog")
    vehicle = d / "vehicle.toml"
    shutil.copyfile(REPO / "mares_logs" / "data" / "vehicle_mares.toml", vehicle)
    before = log.read_bytes(), vehicle.read_bytes()
    for cmd in ("report", "ingest", "view", "diagnose", "simulate", "fdi"):
        for target in ("dive.tlog", "link.tlog", "hard.tlog", "vehicle.toml"):
            opt = "--trace" if cmd == "fdi" else "-o"
            argv = [cmd, log, opt, d / target]
            if target == "vehicle.toml":
                argv += ["--vehicle" if cmd != "simulate" else "--vehicle", vehicle]
            rc, _, err = run(argv)
            ok = rc == 2 and "refusing" in err and one_line(err) and (log.read_bytes(), vehicle.read_bytes()) == before
            tab.add(cat, f"{cmd} {opt} {target}", ok, f"rc {rc} {err.strip()[:80]}")


def own_dataflash(tab: Table, d: Path) -> None:
    cat = "own DataFlash samples: fdi verdict = the tlog's"
    for mission in ("healthy_dive", "stern_dead_transit", "bow_fault_hover", "bow_gradual_loss",
                    "healthy_buoyancy_plus5n"):
        run(["sample", mission, "--formats", "bin,tlog", "-o", d, "--json"])
        got = {}
        for ext in ("bin", "tlog"):
            rc, out, err = run(["fdi", d / f"{mission}.{ext}", "--json"])
            got[ext] = json.loads(out)["verdict"] if rc == 0 else f"rc {rc}: {err.strip()[:80]}"
        tab.add(cat, mission, got["bin"] == got["tlog"], f"bin '{got['bin'][:60]}' vs tlog '{got['tlog'][:60]}'")


def bad_timestamps(tab: Table, d: Path, rng) -> None:
    cat = "one bad timestamp (flipped bit): ingest and fdi keep the log"
    for bit in (31, 35, 40, 45, 50, 55, 60, 62):
        i = int(rng.integers(5, 195))
        t = int(T0_NS + i * 10**8) ^ (1 << bit)
        p = _mcap(d / f"flip{bit}.mcap", depth_times={i: t})
        rc_i, out, _ = run(["info", p, "--json"])
        rc_f, fout, ferr = run(["fdi", p, "--json"])
        ok = rc_i == 0 and json.loads(out)["ingest_would"] == "succeed" and rc_f == 0 \
            and abs(json.loads(fout)["duration_s"] - 20.0) < 0.1
        tab.add(cat, f"MCAP depth message {i} bit {bit}", ok, f"info {rc_i}, fdi {rc_f} {ferr.strip()[:60]}")
    run(["sample", "healthy_dive", "--formats", "bin", "-o", d / "df", "--json"])
    src = (d / "df" / "healthy_dive.bin").read_bytes()
    for bit in (30, 33, 40, 50):
        b = bytearray(src)
        k, pos = int(rng.integers(100, 5000)), 0
        for _ in range(k):
            pos = b.find(b"\xa3\x95\x42", pos + 1)  # the k-th ATT record
        (t,) = struct.unpack_from("<Q", b, pos + 3)
        struct.pack_into("<Q", b, pos + 3, t ^ (1 << bit))
        p = d / f"flip{bit}.bin"
        p.write_bytes(b)
        rc, out, err = run(["fdi", p, "--json"])
        ok = rc == 0 and json.loads(out)["events"] == [] and json.loads(out)["undecidable_fraction"] < 0.15
        tab.add(cat, f"DataFlash ATT record {k} bit {bit}", ok, f"rc {rc} {(out or err)[:80]}")


def bad_messages(tab: Table, d: Path, rng) -> None:
    cat = "bad messages (text, 401-digit int, true, list, object, nesting): dropped, counted"
    nested = {"depth_m": 1.0}
    for _ in range(5000):
        nested = {"a": nested}
    kinds = {"text": {"depth_m": "abc"}, "huge int": {"depth_m": 10 ** 400}, "true": {"depth_m": True},
             "list": {"depth_m": [1.0, 2.0]}, "object": {"depth_m": {"x": 1.0}}, "nested": nested}
    old = sys.getrecursionlimit()
    for kind, msg in kinds.items():
        for n in (1, 12):
            idx = sorted(rng.choice(np.arange(5, 195), n, replace=False).tolist())
            sys.setrecursionlimit(20000)
            try:
                p = _mcap(d / "bad.mcap", depth_msgs={i: msg for i in idx})
            finally:
                sys.setrecursionlimit(old)
            rc, out, err = run(["ingest", p, "-o", d / "bad.parquet", "--json"])
            ok = rc == 0 and json.loads(out)["columns"]["depth_m"]["samples"] == 200 - n
            rc_f, _, ferr = run(["fdi", p])
            tab.add(cat, f"{kind} x{n}", ok and rc_f == 0, f"ingest {rc}, fdi {rc_f} {(err or ferr).strip()[:80]}")


def _sub(text: str, key: str, value: str) -> str:
    return re.sub(rf"(?m)^(\s*{re.escape(key)}\s*=\s*)[^#\n]*", rf"\g<1>{value}", text, count=1)


def impossible_config(tab: Table, d: Path) -> None:
    cat = "impossible configuration numbers: refused, key named"
    veh = (REPO / "mares_logs" / "data" / "vehicle_mares.toml").read_text()
    ana = (REPO / "mares_logs" / "data" / "analysis.toml").read_text()
    mp = (REPO / "mares_logs" / "ingest" / "presets" / "mares-tlog.toml").read_text()
    log = REPO / "sample_logs" / "healthy_dive.tlog"
    cases = [("--vehicle", veh, k, v) for k, v in (
        ("buoyancy_margin_n", "nan"), ("buoyancy_margin_n", "1e12"), ("g_m_s2", "inf"), ("g_m_s2", "98.1"),
        ("rho_kg_m3", "0.0"), ("mass_kg", "1e308"), ("mass_kg", "-3.0"), ("depth_position_m", "[nan, 0.0, 0.1]"),
        ("depth_sigma_m", "0.0"), ("time_constant_s", "nan"), ("max_surge_mps", "inf"),
        ("depth_rating_m", "-1.0"), ("Z_w_kg_s", "nan"), ("max_forward_n", "0.0"))]
    cases += [("--config", ana, k, v) for k, v in (
        ("max_step_s", "1e-9"), ("max_step_s", "1e400"), ("depth_sigma_m", "nan"), ("delta_threshold", "inf"),
        ("q_z_m2_s", "-1.0"), ("p0_gamma", "0.0"))]
    cases += [("--mapping", mp, k, v) for k, v in (
        ("formats", '["bogus"]'), ("fluid_density_kg_m3", "inf"), ("surface_pressure_pa", "-5.0"),
        ("surface_pressure_pa", "inf"))]
    for opt, text, key, value in cases:
        p = d / "cfg.toml"
        p.write_text(_sub(text, key, value))
        cmd = ["ingest", log, "-o", d / "x.parquet"] if opt == "--mapping" else ["fdi", log]
        rc, _, err = run(cmd + [opt, p])
        tab.add(cat, f"{opt} {key} = {value}", rc == 2 and key in err and one_line(err), f"rc {rc} {err.strip()[:80]}")


def odd_paths(tab: Table, d: Path) -> None:
    cat = "odd paths: FIFO, symlink loop, broken link, non-UTF-8 TOML, closed pipe"
    fifo = d / "fifo.tlog"
    os.mkfifo(fifo)
    (d / "la.tlog").symlink_to(d / "lb.tlog")
    (d / "lb.tlog").symlink_to(d / "la.tlog")
    (d / "gone.tlog").symlink_to(d / "nothing.tlog")
    bad = d / "bad.toml"
    bad.write_bytes(b'name = "\xff\xfe"\n')
    log = REPO / "sample_logs" / "healthy_dive.tlog"
    for cmd in ("info", "ingest", "fdi", "report"):
        for path, word in ((fifo, "FIFO"), (d / "la.tlog", "symlink loop"), (d / "gone.tlog", "broken symlink")):
            rc, _, err = run([cmd, path], timeout_s=20)
            tab.add(cat, f"{cmd} {path.name}", rc == 2 and word in err and one_line(err), f"rc {rc} {err.strip()[:80]}")
    for opt in ("--vehicle", "--config"):
        rc, _, err = run(["fdi", log, opt, bad])
        tab.add(cat, f"fdi {opt} non-UTF-8", rc == 2 and "invalid TOML" in err, f"rc {rc} {err.strip()[:80]}")
    for cmd in (["info", log, "--params"], ["fdi", log]):
        p = subprocess.Popen([sys.executable, "-m", "cli", *map(str, cmd)], cwd=REPO, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE)
        p.stdout.close()
        _, err = p.communicate(timeout=120)
        tab.add(cat, f"{cmd[0]} | closed pipe", p.returncode == 141 and not err.strip(), err.decode()[:80])


def fleet_names(tab: Table, d: Path) -> None:
    cat = "fleet: colliding and hostile log names"
    from mares_logs.report.fleet import _href, report_names

    sets = [["a/b.mcap", "a__b.mcap"], ["A.mcap", "a.mcap"], ["x/y/z.tlog", "x__y/z.tlog", "x/y__z.tlog"],
            ["javascript:alert(1).mcap", "data:text.mcap"], ["index.mcap", "index"], ["é t/ü.bin", "é_t__ü.bin"]]
    for names in sets:
        logs = [d / n for n in names]
        got = report_names(logs, d)
        unique = len({g.lower() for g in got}) == len(got) and "index.html" not in got
        safe = all(_href(g).startswith("./") and ":" not in _href(g) for g in got)
        tab.add(cat, " + ".join(names), unique and safe, f"{got}")


BOMB_PEAKS: dict[str, float] = {}


def bombs_and_chunk_damage(tab: Table, d: Path, rng) -> None:
    cat = "MCAP bombs (400 MiB zstd/lz4 chunks) and damaged chunks: bounded memory, intact data kept"
    from _ingest_helpers import write_mares_mcap
    from test_mcap_bombs import BOMB_BYTES, PEAK_LIMIT_MB, PROBE, _lz4, _patch_second_chunk, _zstd

    base = write_mares_mcap(d / "base.mcap", duration_s=20.0, chunk_size=4096)
    for comp in ("zstd", "lz4"):
        payload = _zstd(BOMB_BYTES) if comp == "zstd" else _lz4(BOMB_BYTES)
        for declared in (1000, BOMB_BYTES, 1 << 40):
            bomb = d / "bomb.mcap"
            _patch_second_chunk(base, bomb, payload, declared, comp)
            r = subprocess.run([sys.executable, "-c", PROBE, str(bomb)], capture_output=True, text=True,
                               timeout=300, cwd=REPO)
            got = json.loads(r.stdout) if r.returncode == 0 else {"peak_mb": -1, "depth": 0}
            BOMB_PEAKS[f"{comp} declaring {declared}"] = got["peak_mb"]
            tab.add(cat, f"{comp} declaring {declared} B", 0 < got["peak_mb"] < PEAK_LIMIT_MB and got["depth"] > 150,
                    f"peak {got['peak_mb']:.0f} MB, depth {got['depth']} {r.stderr.strip()[-80:]}")
    from mares_logs.ingest import open_log

    n_full = int(np.isfinite(open_log(base).frame.series("depth_m")[1]).sum())
    b0 = base.read_bytes()
    chunks = []
    pos = 8
    while pos + 9 <= len(b0):
        op, ln = struct.unpack_from("<BQ", b0, pos)
        if op == 0x0F:
            break
        if op == 0x06:
            chunks.append((pos, ln))
        pos += 9 + ln
    for _ in range(8):
        cpos, ln = chunks[int(rng.integers(0, len(chunks)))]
        b = bytearray(b0)
        off = cpos + 9 + 40 + int(rng.integers(8, max(9, ln - 48)))
        b[off] ^= 1 << int(rng.integers(0, 8))
        p = d / "flipped.mcap"
        p.write_bytes(bytes(b))
        rc, out, err = run(["ingest", p, "-o", d / "f.parquet", "--json"])
        n = json.loads(out)["columns"]["depth_m"]["samples"] if rc == 0 else 0
        tab.add(cat, f"bit flip in chunk at byte {cpos}", rc == 0 and n >= n_full - 20,
                f"rc {rc}, depth {n}/{n_full} {err.strip()[:60]}")


EXPLOSION_PEAKS: dict[str, float] = {}


def field_explosions(tab: Table, d: Path) -> None:
    cat = ("MCAP field explosions (nested arrays, 10^6 distinct keys, a 9 MB message): fields capped, "
           "memory bounded, the other channels whole")
    from test_mcap_bombs import EXPLOSION_PROBE, PEAK_LIMIT_MB, _explosion_mcap

    for kind, key in (("nested", "message_fields_capped"), ("wide", "fields_over_limit"),
                      ("big", "message_too_large")):
        path = _explosion_mcap(d / f"{kind}.mcap", kind)
        r = subprocess.run([sys.executable, "-c", EXPLOSION_PROBE, str(path)], capture_output=True, text=True,
                           timeout=300, cwd=REPO)
        got = json.loads(r.stdout) if r.returncode == 0 else {"peak_mb": -1, "depth": 0, "skipped": {}}
        EXPLOSION_PEAKS[f"{kind} ({path.stat().st_size / 1e6:.1f} MB file)"] = got["peak_mb"]
        tab.add(cat, kind, 0 < got["peak_mb"] < PEAK_LIMIT_MB and got["depth"] == 200 and got["skipped"].get(key),
                f"peak {got['peak_mb']:.0f} MB, depth {got['depth']}, skipped {got['skipped']} "
                f"{r.stderr.strip()[-80:]}")


TLOG_MEMORY: dict[str, float] = {}
TLOG_PROBE = """
import json, sys
from mares_logs.ingest import mavlink_bulk as mb
mb.load_dialect()
from mares_logs.ingest import open_log
from mares_logs.ingest.tlog import decode_tlog
from mares_logs.rss import peak_rss_mb as peak_mb, raw_table_bytes
start = peak_mb()
if sys.argv[2] == "decode":
    raw = decode_tlog(sys.argv[1])
    out = {"rows": raw.report.records_read, "skipped": raw.report.skipped,
           "tables_mb": raw_table_bytes(raw) / 2**20}
else:
    out = {"rows": len(open_log(sys.argv[1]).frame.data)}
out.update(start_mb=start, peak_mb=peak_mb())
print(json.dumps(out))
"""


def tlog_memory(tab: Table, d: Path) -> None:
    cat = ("tlog memory: a generated 400 MB tlog, fresh process (decode peak = its tables + one block's work; "
           "every packet counted)")
    from _mavlink_helpers import replicate_tlog
    from ingest_tlog import build_tlog
    from test_tlog_memory import ALLOWANCE_BYTES

    from mares_logs.ingest import open_log
    from mares_logs.ingest.tlog import decode_tlog

    base, big = d / "base.tlog", d / "big.tlog"
    build_tlog(base, 120.0)  # ArduSub-style: benchmarks/ingest_tlog.py's mix of messages and rates
    copies = replicate_tlog(base, big, 400e6, 120.0)
    one, frame_rows = decode_tlog(base).report, len(open_log(base).frame.data)
    size_mb = big.stat().st_size / 2**20
    got = {}
    for what in ("decode", "open_log"):
        r = subprocess.run([sys.executable, "-c", TLOG_PROBE, str(big), what], capture_output=True, text=True,
                           timeout=900, cwd=REPO)
        got[what] = json.loads(r.stdout) if r.returncode == 0 else {"error": r.stderr.strip()[-120:]}
    dec, ol = got["decode"], got["open_log"]
    TLOG_MEMORY.update(file_mb=size_mb, **{f"decode_{k}": v for k, v in dec.items() if k.endswith("_mb")},
                       open_log_peak_mb=ol.get("peak_mb", -1))
    used = dec.get("peak_mb", 1e9) - dec.get("start_mb", 0)
    allowance = ALLOWANCE_BYTES / 2**20
    tab.add(cat, "decode_tlog peak over its start < tables + 10 blocks (tests/test_tlog_memory.py)",
            used < dec.get("tables_mb", 0) + allowance,
            f"{used:.0f} MB over start, tables {dec.get('tables_mb', 0):.0f} MB {dec.get('error', '')}")
    tab.add(cat, "every packet decoded or counted", dec.get("rows") == copies * one.records_read
            and dec.get("skipped") == {k: copies * v for k, v in one.skipped.items()}, f"{dec}")
    tab.add(cat, "open_log: the whole frame", ol.get("rows") == copies * frame_rows,
            f"{ol.get('rows')} rows, expected {copies * frame_rows} {ol.get('error', '')}")


def endless_streams(tab: Table, d: Path) -> None:
    cat = "forced format on an endless stream or FIFO (--format X /dev/zero, a FIFO), a growing file"
    for cmd in (["info"], ["ingest"], ["fdi"], ["ingest", "--raw", "ATTITUDE"], ["report"]):
        for fmt in ("tlog", "mcap", "dataflash"):
            rc, _, err = run([*cmd, "--format", fmt, "/dev/zero", "-q"], timeout_s=30)
            tab.add(cat, f"{' '.join(cmd)} --format {fmt} /dev/zero",
                    rc == 2 and "character device" in err and one_line(err), f"rc {rc} {err.strip()[:80]}")
    fifo = d / "dive.tlog"
    os.mkfifo(fifo)
    for fmt in ("tlog", "mcap", "dataflash", "rosbag1", "ulog", "csv"):
        rc, _, err = run(["info", "--format", fmt, fifo, "-q"], timeout_s=30)
        tab.add(cat, f"info --format {fmt} FIFO", rc == 2 and "FIFO" in err and one_line(err),
                f"rc {rc} {err.strip()[:80]}")
    from mares_logs.ingest import mavlink_bulk as mb
    from mares_logs.ingest.tlog import decode_tlog

    src = REPO / "sample_logs" / "healthy_dive.tlog"
    grow = d / "growing.tlog"
    shutil.copyfile(src, grow)
    before = decode_tlog(grow).report.to_dict()
    real = mb.frame_block

    def appending(*a, **k):  # another writer appends between the reader's blocks
        with grow.open("ab") as fh:
            fh.write(src.read_bytes()[:10_000])
        return real(*a, **k)

    mb.frame_block = appending
    try:
        during = decode_tlog(grow, block_bytes=65536).report.to_dict()
    finally:
        mb.frame_block = real
    tab.add(cat, "a tlog growing while read: read up to its size when opened", during == before, f"{during}")


FUZZ: dict[str, float] = {}


def fuzz(tab: Table, d: Path) -> None:
    cat = ("fuzz: info + fdi on damaged MCAP / tlog / DataFlash, samples and real logs (cuts, flips, zeros, "
           "garbage, duplicated ranges): exit 0/1/2, one-line errors, damage reported, cuts keep the intact prefix")
    from concurrent.futures import ThreadPoolExecutor

    from _fuzz_helpers import PEAK_LIMIT_MB, REAL_LOGS, SLOW_SOURCES

    cases = 10
    sources = [s for s in SLOW_SOURCES if not s.startswith("real:") or REAL_LOGS.is_dir()]

    def worker(src: str) -> dict:
        r = subprocess.run([sys.executable, str(REPO / "tests" / "_fuzz_helpers.py"), src, str(SEED), str(cases)],
                           capture_output=True, text=True, timeout=1800, cwd=REPO)
        if r.returncode:
            return {"source": src, "failures": [r.stderr.strip()[-120:]], "bad_cases": list(range(cases)),
                    "peak_mb": -1}
        return json.loads(r.stdout.strip().splitlines()[-1])

    with ThreadPoolExecutor(max_workers=2) as ex:
        results = list(ex.map(worker, sources))
    for res in results:
        msgs = {int(f.split(" case ")[1].split()[0]): f for f in res["failures"] if " case " in f}
        for k in range(cases):
            ok = k not in res["bad_cases"] and 0 < res["peak_mb"] < PEAK_LIMIT_MB
            tab.add(cat, f"{res['source']} case {k}", ok, msgs.get(k, f"peak {res['peak_mb']:.0f} MB"))
        FUZZ[res["source"]] = res["peak_mb"]
    FUZZ["limit"] = PEAK_LIMIT_MB


def render(tab: Table, seconds: float, peak_mb: float) -> str:
    lines = ["| category | cases | as expected | unexpected |", "|---|---:|---:|---|"]
    for cat, r in tab.rows.items():
        bad = "; ".join(r["bad"][:3]) + (f" (+{len(r['bad']) - 3})" if len(r["bad"]) > 3 else "") or "none"
        lines.append(f"| {cat} | {r['cases']} | {r['ok']} | {bad} |")
    total = sum(r["cases"] for r in tab.rows.values())
    ok = sum(r["ok"] for r in tab.rows.values())
    lines.append(f"| **all** | **{total}** | **{ok}** | |")
    lines.append("")
    if BOMB_PEAKS:
        lines.append("Peak RSS decoding each bomb (fresh process, limit 300 MB): "
                     + ", ".join(f"{k} B: {v:.0f} MB" for k, v in BOMB_PEAKS.items()) + ".")
        lines.append("")
    if EXPLOSION_PEAKS:
        lines.append("Peak RSS decoding each field explosion (fresh process, limit 300 MB; before the caps, "
                     "files built like the first two took 548 MB and 1.25 GB, and one holding a single message "
                     "of 6.25 million nested numbers 2.6 GB): "
                     + ", ".join(f"{k}: {v:.0f} MB" for k, v in EXPLOSION_PEAKS.items()) + ".")
        lines.append("")
    if TLOG_MEMORY:
        m = TLOG_MEMORY
        lines.append(f"Peak RSS on the generated {m['file_mb']:.0f} MiB tlog (fresh process each): decode_tlog "
                     f"{m.get('decode_peak_mb', -1):.0f} MB ({m.get('decode_start_mb', -1):.0f} MB at start, "
                     f"{m.get('decode_tables_mb', -1):.0f} MB of decoded tables), open_log "
                     f"{m.get('open_log_peak_mb', -1):.0f} MB.")
        lines.append("")
    if FUZZ:
        peaks = [v for k, v in FUZZ.items() if k != "limit"]
        lines.append(f"Fuzz: one fresh process per source, peak RSS {min(peaks):.0f}-{max(peaks):.0f} MB "
                     f"(limit {FUZZ['limit']} MB); `pytest tests/test_fuzz_cli.py --slow` runs more cases and seeds.")
        lines.append("")
    lines.append(f"Seed {SEED}; {seconds:.0f} s on this machine; peak RSS of this script {peak_mb:.0f} MB. "
                 "Not covered yet: CSV / SQLite / Parquet inputs growing while read.")
    return "\n".join(lines)


def write_readme(table: str) -> None:
    readme = REPO / "README.md"
    text = readme.read_text(encoding="utf-8")
    block = f"{README_BEGIN}\n{table}\n{README_END}"
    if README_BEGIN in text:
        text = re.sub(re.escape(README_BEGIN) + r".*?" + re.escape(README_END), lambda _: block, text, flags=re.S)
    else:
        text = text.rstrip("\n") + "\n\n## Reliability\n\n" + block + "\n"
    from mares_logs.outputs import write_text

    write_text(readme, text)


def main_(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--write-readme", action="store_true", help="replace the table in README.md")
    args = ap.parse_args(argv)
    rng = np.random.default_rng(SEED)
    tab = Table()
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        for i, step in enumerate((outputs_onto_inputs, own_dataflash, bad_timestamps, bad_messages,
                                  impossible_config, odd_paths, fleet_names, bombs_and_chunk_damage,
                                  field_explosions, tlog_memory, endless_streams, fuzz)):
            sub = d / str(i)
            sub.mkdir()
            print(f"{step.__name__} ...", file=sys.stderr)
            if step in (bad_timestamps, bad_messages, bombs_and_chunk_damage):
                step(tab, sub, rng)
            else:
                step(tab, sub)
    from mares_logs.rss import peak_rss_mb

    peak_mb = peak_rss_mb()
    table = render(tab, time.perf_counter() - t0, peak_mb)
    print(table)
    if args.write_readme:
        write_readme(table)
    return 0 if all(r["ok"] == r["cases"] for r in tab.rows.values()) else 1


if __name__ == "__main__":
    raise SystemExit(main_())
