"""Seeded damage of whole logs, and what ``info`` and ``fdi`` must make of it (issue 17's fuzz
suite: tests/test_fuzz_cli.py runs it, benchmarks/reliability.py counts it).

Each case damages one source file in one way (a cut at a random offset, byte flips, a zeroed
range, inserted garbage, a duplicated range), then runs ``info --json`` and ``fdi --json`` in
this process through the CLI's ``main`` and checks that

* the exit code is 0, 1 or 2, an error is one line (never a traceback or "internal error"),
  nothing hangs (a SIGALRM guard per command);
* damage is never silent: where the damage must have cost bytes (a cut inside a record,
  garbage or zeros in the data), ``info --json`` says so (``partial`` or a damage skip), and
  whenever ``info`` reports damage, ``fdi --json``'s warnings say "input damaged";
* a cut keeps exactly the intact prefix: the cut file's frame equals the frame of the same
  file cut at the end of its last complete record (found by a walk of the format's framing that
  does not use the decoders), every signal's sample times are the first ones of the undamaged
  file's signal, and the decoder counted exactly the complete records (tlog, DataFlash).

Run as a script (``python tests/_fuzz_helpers.py SOURCE SEED CASES``) it fuzzes one source and
prints one JSON line with the failures and its own peak RSS, so a test can bound memory per
source in a fresh process.
"""

from __future__ import annotations

import contextlib
import io
import json
import struct
import sys
import tempfile
from pathlib import Path

import numpy as np
from _ingest_helpers import time_limit  # tests/ is on the path (pytest, or run as a script)

from mares_logs.rss import peak_rss_mb

REPO = Path(__file__).resolve().parents[1]
REAL_LOGS = REPO.parent / "shared" / "real_logs"
KINDS = ("cut", "flips", "zeros", "garbage", "duplicate")
#: Peak RSS of one source's worker: the CLI with fdi's imports (numpy, scipy, pandas, pyarrow)
#: takes 180-290 MB before any log; the largest source is 3.4 MB, so 600 MB still flags any
#: case costing ~100x its file (the tlog reader used 5x, an MCAP chunk bomb 1.3 GB).
PEAK_LIMIT_MB = 600
CASE_TIMEOUT_S = 120  # a hang guard only: every command here answers in a few seconds
#: info skip reasons that are choices or dialect limits, not damage (as mares_logs.ingest.damage)
NOT_DAMAGE = frozenset({"topic_not_requested", "other_source", "attachment_not_read", "unknown_msgid"})

#: (source file, cases in the default run); the slow run takes every source, more cases each
FAST_SOURCES = ("sample_logs/healthy_dive.tlog", "sample_logs/healthy_dive.mcap", "sample_logs/rov2_healthy.bin",
                "real:ardusub-small.tlog", "real:ardusub-badcrc.tlog", "real:ardusub-bench.BIN",
                "real:keelson-crlf-corrupted.mcap", "real:ros2-talker.mcap")
SLOW_SOURCES = FAST_SOURCES + ("sample_logs/stern_dead_transit.mcap", "sample_logs/bow_fault_hover.tlog",
                               "sample_logs/heavy_dead_m7.bin", "real:blueos-bench.tlog",
                               "real:ardusub-sea-guided.BIN", "real:arduplane-truncated.BIN",
                               "real:keelson-ais.mcap", "real:ros2-cdr-test.mcap")


def source_path(name: str) -> Path:
    return REAL_LOGS / name[5:] if name.startswith("real:") else REPO / name


def fmt_of(path: Path) -> str:
    return {".tlog": "tlog", ".mcap": "mcap", ".bin": "dataflash"}[path.suffix.lower()]


# -- record framing walks, independent of the decoders under test ---------------------------
def tlog_record_ends(data: bytes) -> list[int] | None:
    """End offset of every ``[time][packet]`` record, or None if the file is not one clean chain."""
    ends, p, n = [], 0, len(data)
    while p + 9 <= n:
        m = p + 8
        if data[m] not in (0xFE, 0xFD) or m + 2 >= n:
            return None
        p = m + data[m + 1] + (8 if data[m] == 0xFE else 12 + (13 if data[m + 2] & 1 else 0))
        if p > n:
            return None
        ends.append(p)
    return ends if p == n else None


def dataflash_record_ends(data: bytes) -> list[int] | None:
    """End offset of every ``A3 95 type body`` record (lengths from the FMT records met on the way)."""
    lens = {0x80: 89}
    ends, p, n = [], 0, len(data)
    while p + 3 <= n:
        if data[p] != 0xA3 or data[p + 1] != 0x95 or data[p + 2] not in lens:
            return None
        typ, L = data[p + 2], lens[data[p + 2]]
        if p + L > n:
            return None
        if typ == 0x80:
            lens[data[p + 3]] = data[p + 4]
        p += L
        ends.append(p)
    return ends if p == n else None


def mcap_record_ends(data: bytes) -> tuple[list[int], int] | None:
    """(end offset of every top-level record of the data section, end of its DataEnd record)."""
    ends, p, n = [], 8, len(data)
    while p + 9 <= n:
        op, ln = struct.unpack_from("<BQ", data, p)
        p += 9 + ln
        if p > n:
            return None
        ends.append(p)
        if op == 0x0F:  # DataEnd: the summary section follows
            return ends, p
    return None


def intact_end(fmt: str, data: bytes, cut: int) -> int | None:
    """Where the last record complete before ``cut`` ends (None: no clean walk of this file)."""
    if fmt == "mcap":
        walk = mcap_record_ends(data)
        ends = walk[0] if walk else None
    else:
        ends = (tlog_record_ends if fmt == "tlog" else dataflash_record_ends)(data)
    if ends is None:
        return None
    k = int(np.searchsorted(np.asarray(ends), cut, side="right"))
    return ends[k - 1] if k else 0


# -- damage ---------------------------------------------------------------------------------
def damage(kind: str, data: bytes, rng: np.random.Generator, lo: int = 0) -> tuple[bytes, dict]:
    """``data`` damaged one way; ``lo``: the first byte damage may touch (keep a format's magic).
    Returns the bytes and where the damage is (``at``, ``length``)."""
    n = len(data)
    at = int(rng.integers(lo, n))
    b = bytearray(data)
    if kind == "cut":
        at = int(rng.integers(max(lo, n // 20), n))  # keep the first records: a cut log, not an empty one
        return bytes(b[:at]), {"at": at, "length": n - at}
    if kind == "flips":
        pos = rng.integers(lo, n, int(rng.integers(1, 12)))
        for i in pos:
            b[i] ^= int(rng.integers(1, 256))
        return bytes(b), {"at": int(pos.min()), "length": int(pos.max() - pos.min() + 1)}
    if kind == "zeros":
        ln = int(rng.choice([16, 512, 8192]))
        b[at:at + ln] = bytes(min(ln, n - at))
        return bytes(b), {"at": at, "length": min(ln, n - at)}
    if kind == "garbage":
        ln = int(rng.choice([9, 300, 5000]))
        b[at:at] = rng.integers(0, 256, ln, dtype=np.uint8).tobytes()
        return bytes(b), {"at": at, "length": ln}
    if kind == "duplicate":
        ln = int(rng.choice([50, 2000, 20000]))
        a = max(lo, at - ln)
        b[at:at] = b[a:at]
        return bytes(b), {"at": at, "length": at - a}
    raise ValueError(kind)


def must_cost_bytes(fmt: str, data: bytes, kind: str, where: dict) -> bool:
    """Does this damage necessarily cost bytes a decoder must report? A cut inside a record (or,
    for MCAP, anywhere before the summary section); 300+ bytes of garbage in the data (no record
    can absorb them: a tlog's or DataFlash log's chain breaks, an MCAP record's length no longer
    fits); 300+ zeros in a tlog or DataFlash log (they erase record headers). Zeros inside an
    MCAP record keep its framing and, without a CRC, may go unnoticed (as a flipped value in a
    DataFlash record does): not required."""
    if kind == "cut":
        if fmt == "mcap":
            walk = mcap_record_ends(data)
            return walk is not None and where["at"] < walk[1]
        end = intact_end(fmt, data, where["at"])
        return end is not None and end != where["at"]
    if where["length"] >= 300 and (kind == "garbage" or (kind == "zeros" and fmt != "mcap")):
        if fmt == "mcap":  # starting before the DataEnd record (9 + 4 bytes)
            walk = mcap_record_ends(data)
            return walk is not None and where["at"] < walk[1] - 13
        return True
    return False


# -- running the CLI ------------------------------------------------------------------------
def run_cli(argv: list[str]) -> tuple[int, str, str]:
    """(exit code, stdout, stderr) of ``mares-analyze ARGV`` in this process; a hang or an
    exception escaping ``main`` (a bug: main catches everything) is code -1."""
    from cli.main import main

    out, err = io.StringIO(), io.StringIO()
    try:
        with time_limit(CASE_TIMEOUT_S), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            rc = main([str(a) for a in argv])
    except BaseException as exc:  # noqa: BLE001 - the point is to catch whatever escapes
        return -1, out.getvalue(), f"{err.getvalue()}ESCAPED {exc.__class__.__name__}: {exc}"
    return rc, out.getvalue(), err.getvalue()


def answer_problems(cmd: str, rc: int, out: str, err: str) -> tuple[list[str], dict | None]:
    """Problems with one command's answer, and its JSON when it succeeded."""
    bad = []
    if rc not in (0, 1, 2):
        bad.append(f"{cmd}: exit {rc} ({err.strip()[-200:]})")
    if "Traceback" in err or "internal error" in err or "ESCAPED" in err:
        bad.append(f"{cmd}: {err.strip()[-200:]}")
    if rc in (1, 2):
        lines = err.strip().splitlines()
        if len(lines) != 1 or not lines[0].startswith("mares-analyze: error:"):
            bad.append(f"{cmd}: exit {rc} without a one-line error: {err.strip()[:200]!r}")
    doc = None
    if rc == 0:
        try:
            doc = json.loads(out)
        except ValueError:
            bad.append(f"{cmd}: exit 0 but stdout is not JSON: {out[:120]!r}")
    return bad, doc


def info_damaged(doc: dict) -> bool:
    dec = doc.get("decode") or {}
    return bool(doc.get("partial") or dec.get("stopped_early")
                or any(v and k not in NOT_DAMAGE for k, v in (dec.get("skipped") or {}).items()))


def _open(path: Path):
    from mares_logs.errors import MaresError
    from mares_logs.ingest import open_log

    try:
        return open_log(path)
    except MaresError:
        return None


def _series_equal(a: tuple[np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray]) -> bool:
    (ta, va), (tb, vb) = a, b
    if ta.shape != tb.shape or not np.array_equal(ta, tb):
        return False
    if va.dtype.kind in "fc" and vb.dtype.kind in "fc":
        return bool(np.array_equal(va, vb, equal_nan=True))
    return bool(np.array_equal(va.astype(object), vb.astype(object)))


def _is_prefix(part, whole) -> bool:
    k = part[0].size
    return k <= whole[0].size and _series_equal(part, (whole[0][:k], whole[1][:k]))


def prefix_problems(fmt: str, data: bytes, cut: int, damaged: Path, full, info_doc: dict | None,
                    tmp: Path) -> list[str]:
    """A cut file keeps exactly its intact prefix (see the module docstring): its rows are the
    undamaged file's first rows, and equal (times and values) those of the file cut at the end
    of its last complete record."""
    end = intact_end(fmt, data, cut)
    if end is None:
        return []  # the undamaged file is not one clean chain (it has its own damage)
    clean = tmp / f"intact{damaged.suffix}"
    clean.write_bytes(data[:end])
    got, ref = _open(damaged), _open(clean)
    bad = []
    if ref is not None and got is None:
        return [f"cut at {cut}: ingest fails, the same file cut at the last complete record ({end}) ingests"]
    if got is None:
        return []
    cols = sorted(set(got.frame.data.columns) | (set(ref.frame.data.columns) if ref is not None else set()))
    for c in cols:
        if c == "t_s":
            continue
        s = got.frame.series(c)
        # the rows kept (their times) are the undamaged file's first rows; values may differ where
        # a mapping uses a whole-log statistic (ArduSub's surface pressure: a median over the log)
        if full is not None and not _is_prefix((s[0], s[0]), (full.frame.series(c)[0],) * 2):
            bad.append(f"cut at {cut}: the times of {c} are not the undamaged file's first ones")
        if ref is not None:
            r = ref.frame.series(c)
            same = _is_prefix(r, s) if fmt == "mcap" else _series_equal(s, r)  # MCAP: a cut chunk's
            # complete messages may be kept as well
            if not same:
                bad.append(f"cut at {cut}: {c} has {s[0].size} samples, the intact prefix {r[0].size}")
    if info_doc is not None and fmt != "mcap":  # the decoder counted every complete record
        ends = tlog_record_ends(data) if fmt == "tlog" else dataflash_record_ends(data)
        n_intact = int(np.searchsorted(np.asarray(ends), cut, side="right"))
        dec = info_doc["decode"]
        n = dec["records_read"]  # DataFlash: every framed record; a tlog's skipped packets are framed too
        if fmt == "tlog":
            n += sum(v for k, v in dec["skipped"].items() if k != "garbage_bytes")
        if n != n_intact:
            bad.append(f"cut at {cut}: {n} records decoded or counted, {n_intact} complete records before the cut")
    return bad


def fuzz_source(name: str, seed: int, cases: int, kinds=KINDS) -> dict:
    """Run ``cases`` seeded damage cases of one source file; a summary dict (failures listed)."""
    src = source_path(name)
    fmt = fmt_of(src)
    data = src.read_bytes()
    rng = np.random.default_rng([seed, sum(name.encode())])
    lo = 8 if fmt == "mcap" else 0
    failures: list[str] = []
    bad_cases: list[int] = []
    outcomes: dict[str, int] = {}
    with tempfile.TemporaryDirectory(prefix="mares-fuzz-") as tmp:
        tmp = Path(tmp)
        full = _open(src)
        for k in range(cases):
            kind = kinds[k % len(kinds)]
            bad_bytes, where = damage(kind, data, rng, lo)
            p = tmp / f"case{k}{src.suffix}"
            p.write_bytes(bad_bytes)
            tag = f"{name} case {k} {kind} at {where['at']} (+{where['length']})"
            rc_i, out, err = run_cli(["info", p, "--json", "-q"])
            bad, info_doc = answer_problems("info", rc_i, out, err)
            rc_f, out, err = run_cli(["fdi", p, "--json", "-q"])
            fbad, fdi_doc = answer_problems("fdi", rc_f, out, err)
            bad += fbad
            if info_doc is not None:
                damaged = info_damaged(info_doc)
                if must_cost_bytes(fmt, data, kind, where) and not damaged:
                    bad.append("info --json does not report the damage")
                if damaged and fdi_doc is not None and not any("input damaged" in w for w in fdi_doc["warnings"]):
                    bad.append(f"info reports damage, fdi --json warnings do not: {fdi_doc['warnings']}")
            if kind == "cut":
                bad += prefix_problems(fmt, data, where["at"], p, full, info_doc, tmp)
            key = f"info {rc_i} / fdi {rc_f}"
            outcomes[key] = outcomes.get(key, 0) + 1
            failures += [f"{tag}: {b}" for b in bad]
            if bad:
                bad_cases.append(k)
    return {"source": name, "cases": cases, "failures": failures, "bad_cases": bad_cases, "outcomes": outcomes,
            "peak_mb": peak_rss_mb()}


if __name__ == "__main__":
    sys.path.insert(0, str(REPO))
    print(json.dumps(fuzz_source(sys.argv[1], int(sys.argv[2]), int(sys.argv[3]))))
