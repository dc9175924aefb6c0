"""Issue 17 item 6 (part): an MCAP chunk that decompresses to far more than it declares, or
declares an absurd size, is skipped with bounded memory; the intact chunks after it are read.
Peak RSS is measured in a fresh process."""

from __future__ import annotations

import io
import json
import struct
import subprocess
import sys
from pathlib import Path

import pytest
from _ingest_helpers import write_mares_mcap

PEAK_LIMIT_MB = 300
BOMB_BYTES = 400 << 20  # 400 MiB of zeros: ~13 KB of zstd, ~1.7 MB of lz4


def _zstd(n: int) -> bytes:
    import zstandard

    out = io.BytesIO()
    with zstandard.ZstdCompressor(write_content_size=True).stream_writer(out, size=n, closefd=False) as w:
        z = bytes(1 << 20)
        for _ in range(n >> 20):
            w.write(z)
    return out.getvalue()


def _lz4(n: int) -> bytes:
    import lz4.frame

    c = lz4.frame.LZ4FrameCompressor()
    z = bytes(1 << 20)
    return b"".join([c.begin(n), *(c.compress(z) for _ in range(n >> 20)), c.flush()])


def _patch_second_chunk(src: Path, dst: Path, data: bytes, usize: int, comp: str) -> None:
    """(The first chunk holds the schema and channel records: item 5 of the issue.)"""
    b = src.read_bytes()
    pos, seen = 8, 0
    while True:
        op, ln = struct.unpack_from("<BQ", b, pos)
        seen += op == 0x06
        if op == 0x06 and seen == 2:
            st, et = struct.unpack_from("<QQ", b, pos + 9)
            body = (struct.pack("<QQQI", st, et, usize, 0) + struct.pack("<I", len(comp)) + comp.encode()
                    + struct.pack("<Q", len(data)) + data)
            dst.write_bytes(b[:pos] + struct.pack("<BQ", 0x06, len(body)) + body + b[pos + 9 + ln:])
            return
        pos += 9 + ln


# VmHWM: this process's own peak (ru_maxrss of a child also carries the parent's, from fork)
PROBE = """
import json, re, sys
from mares_logs.ingest.mcap_decoder import DECODER
raw = DECODER.decode(__import__("pathlib").Path(sys.argv[1]))
hwm = int(re.search(r"VmHWM:\\s+(\\d+) kB", open("/proc/self/status").read()).group(1))
print(json.dumps({"peak_mb": hwm / 1024, "skipped": raw.report.skipped,
                  "depth": len(raw.tables["/mares/depth"])}))
"""


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    d = tmp_path_factory.mktemp("bombs")
    return write_mares_mcap(d / "base.mcap", duration_s=20.0, chunk_size=4096)


@pytest.mark.parametrize("comp, declared", [("zstd", 1000), ("zstd", BOMB_BYTES), ("lz4", 1000),
                                             ("lz4", BOMB_BYTES)])
def test_decompression_bomb_is_skipped_with_bounded_memory(base, tmp_path, comp, declared):
    bomb = tmp_path / f"bomb_{comp}.mcap"
    _patch_second_chunk(base, bomb, _zstd(BOMB_BYTES) if comp == "zstd" else _lz4(BOMB_BYTES), declared, comp)
    r = subprocess.run([sys.executable, "-c", PROBE, str(bomb)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    got = json.loads(r.stdout)
    assert got["peak_mb"] < PEAK_LIMIT_MB, got
    assert got["skipped"].get("chunk_too_large", 0) + got["skipped"].get("chunk_crc_mismatch", 0) == 1, got
    assert got["depth"] > 150  # the intact chunks after the bomb are read


# -- field explosions (issue 17 item 6): small files whose messages flatten into millions of fields.
# Measured before the caps, same probe: nested 2.3 MB message x3 -> 548 MB; 50 messages of 20 000
# distinct keys -> 1.25 GB and 17 s; one 9 MB message -> 2.6 GB.

def _explosion_mcap(path: Path, kind: str) -> Path:
    import numpy as np
    from mcap.writer import CompressionType, Writer

    rng = np.random.default_rng(1)

    def nested(depth: int, width: int) -> str:
        leaves = iter(rng.integers(0, 1000, width ** depth).astype(str).tolist())

        def walk(d: int) -> str:
            return next(leaves) if d == 0 else "[" + ",".join(walk(d - 1) for _ in range(width)) + "]"
        return walk(depth)

    with path.open("wb") as fh:
        w = Writer(fh, compression=CompressionType.ZSTD, chunk_size=1 << 20)
        w.start()
        sid = w.register_schema("d", "jsonschema", b"{}")
        depth_ch = w.register_channel("/mares/depth", "json", sid)
        bomb = w.register_channel("/bomb", "json", sid)
        for i in range(200):
            t = int(i * 1e8)
            w.add_message(depth_ch, log_time=t, publish_time=t, data=json.dumps({"depth_m": 1.0 + 0.01 * i}).encode())
        if kind == "nested":  # 810 000 numbers in a 4-deep array, three times
            msg = ('{"a":' + nested(4, 30) + "}").encode()
            for i in range(3):
                w.add_message(bomb, log_time=i, publish_time=i, data=msg)
        elif kind == "wide":  # a new set of 20 000 keys in every message
            for i in range(50):
                msg = json.dumps({f"k{i}_{j}": 0 for j in range(20000)}).encode()
                w.add_message(bomb, log_time=int(i * 1e8), publish_time=int(i * 1e8), data=msg)
        else:  # one 9 MB message
            msg = ('{"a":[' + ",".join(rng.integers(0, 1000, 2_400_000).astype(str).tolist()) + "]}").encode()
            w.add_message(bomb, log_time=0, publish_time=0, data=msg)
        w.finish()
    return path


EXPLOSION_PROBE = PROBE.replace('"depth": len(raw.tables["/mares/depth"])',
                                '"depth": len(raw.tables["/mares/depth"]), "notes": raw.report.notes, '
                                '"bomb_fields": len(raw.tables["/bomb"].fields) if "/bomb" in raw.tables else 0')


@pytest.mark.parametrize("kind, skip_key", [("nested", "message_fields_capped"), ("wide", "fields_over_limit"),
                                            ("big", "message_too_large")])
def test_field_explosion_is_capped_with_bounded_memory(tmp_path, kind, skip_key):
    path = _explosion_mcap(tmp_path / f"{kind}.mcap", kind)
    assert path.stat().st_size < 12 << 20
    r = subprocess.run([sys.executable, "-c", EXPLOSION_PROBE, str(path)], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    got = json.loads(r.stdout)
    assert got["peak_mb"] < PEAK_LIMIT_MB, got
    assert got["depth"] == 200  # the other channel is whole
    assert got["skipped"].get(skip_key, 0) > 0, got
    assert got["bomb_fields"] <= 4096
    assert any("max_fields" in n or "distinct fields" in n or "max_message_bytes" in n for n in got["notes"])
