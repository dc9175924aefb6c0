"""The tlog reader works block by block (issue 17): bounded memory on large files, and the
same result, skip counts included, whatever the block size and wherever damage falls
relative to the blocks' edges."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from _mavlink_helpers import replicate_tlog, write_mares_tlog, write_tlog

from mares_logs.errors import MaresError
from mares_logs.ingest import mavlink_bulk as mb
from mares_logs.ingest.tlog import BLOCK_BYTES, decode_tlog


def _damage(data: bytes, rng: np.random.Generator) -> bytes:
    """One to three of: byte flips, a cut, inserted garbage (some of it long runs of magic bytes
    and plausible timestamps, so resynchronisation searches cross block edges), zeroed and
    duplicated ranges."""
    b = bytearray(data)
    for _ in range(int(rng.integers(1, 4))):
        kind, at = int(rng.integers(0, 6)), int(rng.integers(0, len(b)))
        if kind == 0:
            for i in rng.integers(0, len(b), int(rng.integers(1, 40))):
                b[i] ^= int(rng.integers(1, 256))
        elif kind == 1:
            b = b[:at]
        elif kind == 2:
            b[at:at] = rng.integers(0, 256, int(rng.choice([7, 300, 9000])), dtype=np.uint8).tobytes()
        elif kind == 3:
            b[at:at + 5000] = bytes(min(5000, len(b) - at))
        elif kind == 4:
            b[at:at] = b[max(0, at - 6000):at]
        else:
            g = bytearray(rng.choice([0xFD, 0xFE, 0, 1], 6000).astype(np.uint8).tobytes())
            for j in range(0, len(g) - 9, 37):
                g[j:j + 8] = int(1.76e15 + j).to_bytes(8, "big")
            b[at:at] = g
    return bytes(b)


def _summary(path, **kw):
    """Everything a decode gives, comparable with ==: tables (order, dtypes, bytes), report,
    metadata, start time; or the error's message."""
    try:
        raw = decode_tlog(path, **kw)
    except MaresError as exc:
        return str(exc)
    tables = [(n, t.schema_name, t.t.tobytes(),
               [(f, a.dtype.str, a.tolist() if a.dtype == object else a.tobytes()) for f, a in t.fields.items()])
              for n, t in raw.tables.items()]
    return tables, raw.report.to_dict(), raw.metadata, raw.start_time_unix_s


def test_block_size_never_changes_the_result(tmp_path, real_logs, monkeypatch):
    """Damaged sample and real tlogs decode identically in 4 KiB blocks (damage and records cut
    at many block edges) and in one block; windows of few candidates (a block crowded with
    magic bytes) change nothing either."""
    monkeypatch.setattr(mb, "MAX_CANDIDATES", 2000)
    gen = tmp_path / "gen.tlog"
    write_tlog(gen, n=400)  # MAVLink 1 and 2, signed, strings, a ground station
    sources = [gen, real_logs / "ardusub-badcrc.tlog", real_logs / "blueos-bench.tlog"]
    rng = np.random.default_rng(17)
    cases = 0
    for src in sources:
        data = src.read_bytes()[:250_000]
        for k in range(5):
            p = tmp_path / f"{src.stem}-{k}.tlog"
            p.write_bytes(data if k == 0 else _damage(data, rng))
            whole = _summary(p, block_bytes=1 << 30)
            assert _summary(p, block_bytes=4096) == whole, p.name
            cases += not isinstance(whole, str)
    crowded = tmp_path / "crowded.tlog"
    crowded.write_bytes(gen.read_bytes()[:20_000] + b"\xfd" * 30_000 + gen.read_bytes()[20_000:])
    whole = _summary(crowded, block_bytes=1 << 30)
    assert _summary(crowded, block_bytes=4096) == whole
    assert whole[1]["skipped"]["garbage_bytes"] >= 29_000 or whole[1]["skipped"].get("unknown_msgid")
    assert cases >= 12


def test_frame_tlog_counts_damage_as_before(tmp_path):
    """The whole-buffer entry point: garbage, resynchronisations and a cut tail counted."""
    p = tmp_path / "g.tlog"
    write_tlog(p, n=100, signed=False, v1=False)
    data = p.read_bytes()
    clean = mb.frame_tlog(data, mb.load_dialect())
    cut = int(clean.starts[40]) - 8
    scan = mb.frame_tlog(data[:cut] + bytes(range(50)) + data[cut:-3], mb.load_dialect())
    # one resynchronisation after the garbage, one looking past the cut last record
    assert scan.garbage_bytes == 50 and scan.resyncs == 2 and scan.truncated_tail_bytes > 0
    assert scan.starts.size == clean.starts.size - 1


PROBE = """
import json, sys
from mares_logs.ingest import mavlink_bulk as mb
from mares_logs.ingest.tlog import decode_tlog
from mares_logs.rss import peak_rss_mb as peak_mb, raw_table_bytes
mb.load_dialect()
base = peak_mb() * 2**20
raw = decode_tlog(sys.argv[1])
peak = peak_mb() * 2**20
tables = raw_table_bytes(raw)
print(json.dumps({"base": base, "peak": peak, "tables": tables, "rows": raw.report.records_read,
                  "skipped": raw.report.skipped}))
"""

#: What decoding may use beyond the tables it returns: one block's work (the block's bytes,
#: ~100 bytes of candidate arrays and list per record, headers and payload rows: about 5x the
#: block) plus heap kept between blocks, with room for allocator differences. Measured: 73 MiB
#: over the tables with 16 MiB blocks (337 MiB over the start for this 190 MiB file, 264 MiB of
#: tables); the whole-file reader used 964 MiB (5x the file), far above tables + 160 MiB.
ALLOWANCE_BYTES = 10 * BLOCK_BYTES


@pytest.mark.skipif(sys.platform != "linux", reason="VmHWM, and realloc by remapping pages: Linux")
def test_peak_memory_of_a_200_mb_tlog_is_its_tables_plus_a_block(tmp_path):
    base = tmp_path / "base.tlog"
    write_mares_tlog(base, seconds=60.0)
    big = tmp_path / "big.tlog"
    copies = replicate_tlog(base, big, 200e6, 60.0)
    size = big.stat().st_size
    r = subprocess.run([sys.executable, "-c", PROBE, str(big)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    got = json.loads(r.stdout)
    used = got["peak"] - got["base"]
    # the tables are float64 (the RawTable contract), larger than the float32 wire form
    assert got["tables"] < 1.5 * size
    assert used < got["tables"] + ALLOWANCE_BYTES, (
        f"peak {used / 2**20:.0f} MiB over the start for a {size / 2**20:.0f} MiB file "
        f"({got['tables'] / 2**20:.0f} MiB of tables)")
    one = decode_tlog(base).report  # nothing lost: every copy's packets, every skip counted
    assert got["rows"] == copies * one.records_read
    assert got["skipped"] == {k: copies * v for k, v in one.skipped.items()}
