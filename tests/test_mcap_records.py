"""The MCAP chunk walk done with arrays (ingest/mcap_records.py) keeps the record-by-record
meaning: file order per channel, a message before its Channel record has no channel, a short
message record is malformed, a chunk's bad tail keeps what precedes it, and JSON batching does
not change the table."""

from __future__ import annotations

import json
import struct
import zlib

import numpy as np
import pytest

from mares_logs.ingest import mcap_decoder
from mares_logs.ingest.mcap_records import walk, walk_indexed


def _s(text: str) -> bytes:
    b = text.encode()
    return struct.pack("<I", len(b)) + b


def _rec(op: int, body: bytes) -> bytes:
    return struct.pack("<BQ", op, len(body)) + body


def _schema(sid: int) -> bytes:
    return _rec(0x03, struct.pack("<H", sid) + _s("Depth") + _s("jsonschema") + _s("{}"))


def _channel(cid: int, sid: int, topic: str) -> bytes:
    return _rec(0x04, struct.pack("<HH", cid, sid) + _s(topic) + _s("json") + struct.pack("<I", 0))


def _message(cid: int, t_ns: int, obj) -> bytes:
    return _rec(0x05, struct.pack("<HIQQ", cid, 0, t_ns, t_ns + 7) + json.dumps(obj).encode())


def _file(records: bytes) -> bytes:
    chunk = struct.pack("<QQQI", 0, 0, len(records), zlib.crc32(records)) + _s("") + \
        struct.pack("<Q", len(records)) + records
    return (b"\x89MCAP0\r\n" + _rec(0x01, _s("") + _s("test")) + _rec(0x06, chunk)
            + _rec(0x0F, struct.pack("<I", 0)) + _rec(0x02, struct.pack("<QQI", 0, 0, 0)) + b"\x89MCAP0\r\n")


def _decode(tmp_path, records: bytes, **opts):
    p = tmp_path / "t.mcap"
    p.write_bytes(_file(records))
    return mcap_decoder.DECODER.decode(p, opts)


def test_walk_finds_every_record_and_stops_at_a_bad_opcode():
    recs = _schema(1) + _channel(1, 1, "/a") + _message(1, 5, {"x": 1.0})
    table = mcap_decoder._KNOWN_OPS_TABLE
    got = walk(recs, table)
    assert got.intact and got.op.tolist() == [3, 4, 5]
    assert got.offset[1] == len(_schema(1)) and got.length[2] == len(_message(1, 5, {"x": 1.0})) - 9
    bad = walk(recs + b"\x00" + b"\x00" * 8 + _message(1, 6, {"x": 2.0}), table)  # opcode 0: not a record
    assert not bad.intact and bad.op.tolist() == [3, 4, 5]
    cut = walk(recs[:-3], table)  # the last record runs past the end
    assert not cut.intact and cut.op.tolist() == [3, 4]


def test_messages_keep_file_order_per_channel_and_times(tmp_path):
    recs = _schema(1) + _channel(1, 1, "/a") + _channel(2, 1, "/b")
    for i in range(20):
        recs += _message(1 + i % 2, 1000 + i, {"i": float(i)})
    raw = _decode(tmp_path, recs)
    assert raw.tables["/a"].fields["i"].tolist() == [float(i) for i in range(0, 20, 2)]
    assert raw.tables["/b"].fields["i"].tolist() == [float(i) for i in range(1, 20, 2)]
    assert np.allclose(raw.tables["/b"].t, (1000 + np.arange(1, 20, 2)) * 1e-9)
    pub = _decode(tmp_path, recs, time="publish_time")
    assert np.allclose(pub.tables["/a"].t, (1007 + np.arange(0, 20, 2)) * 1e-9)
    assert raw.report.records_read == 20 and not raw.report.skipped


def test_a_message_before_its_channel_record_has_no_channel(tmp_path):
    recs = _schema(1) + _message(1, 1, {"x": 0.0}) + _channel(1, 1, "/a") + _message(1, 2, {"x": 1.0})
    raw = _decode(tmp_path, recs)
    assert raw.tables["/a"].fields["x"].tolist() == [1.0]
    assert raw.report.skipped == {"message_unknown_channel": 1}
    assert raw.report.records_read == 2


def test_short_message_record_and_bad_tail_are_counted_and_the_rest_kept(tmp_path):
    short = _rec(0x05, struct.pack("<HI", 1, 0))  # 6 bytes: no room for the timestamps
    recs = _schema(1) + _channel(1, 1, "/a") + _message(1, 1, {"x": 1.0}) + short + _message(1, 2, {"x": 2.0})
    raw = _decode(tmp_path, recs + b"\x07\x01")  # a record header cut after two bytes
    assert raw.tables["/a"].fields["x"].tolist() == [1.0, 2.0]
    assert raw.report.skipped == {"record_malformed": 1, "chunk_malformed_tail": 1}


@pytest.mark.parametrize("batch", [1, 40, 1 << 20])
def test_json_batches_do_not_change_the_table(tmp_path, monkeypatch, batch):
    monkeypatch.setattr(mcap_decoder, "JSON_BATCH_BYTES", batch)
    recs = _schema(1) + _channel(1, 1, "/a")
    for i in range(50):
        recs += _message(1, i, {"i": float(i), "s": "ab" * (i % 5)})
    raw = _decode(tmp_path, recs)
    assert raw.tables["/a"].fields["i"].tolist() == [float(i) for i in range(50)]
    assert raw.tables["/a"].fields["s"].tolist() == ["ab" * (i % 5) for i in range(50)]


def test_too_large_and_unrequested_messages_are_counted_with_their_times(tmp_path):
    recs = _schema(1) + _channel(1, 1, "/a") + _channel(2, 1, "/b")
    recs += _message(1, 1, {"x": 1.0}) + _message(1, 2, {"x": "y" * 100}) + _message(2, 3, {"x": 3.0})
    raw = _decode(tmp_path, recs, max_message_bytes=50, topics=["/a"])
    assert raw.tables["/a"].fields["x"].tolist() == [1.0]
    assert raw.report.skipped == {"message_too_large": 1, "topic_not_requested": 1}
    counts = {c.name: (c.count, c.decoded) for c in raw.channels}
    assert counts == {"/a": (2, 1), "/b": (1, 0)}


def _index_of(recs: bytes) -> np.ndarray:
    got = walk(recs, mcap_decoder._KNOWN_OPS_TABLE)
    return got.offset[got.op == 0x05]


def test_walk_through_the_message_index_is_the_walk():
    recs = _schema(1) + _channel(1, 1, "/a")
    for i in range(30):
        recs += _message(1, i, {"x": float(i)})
        if i == 10:
            recs += _channel(2, 1, "/b")  # an unindexed record between two messages
    table = mcap_decoder._KNOWN_OPS_TABLE
    full = walk(recs, table)
    idx = _index_of(recs)
    fast = walk_indexed(recs, table, idx[::-1].copy())  # any order: per-channel lists are concatenated
    assert fast is not None
    for f in ("offset", "op", "length"):
        assert np.array_equal(getattr(fast, f), getattr(full, f))
    assert walk_indexed(recs, table, idx[1:]) is None  # a message the index does not list
    assert walk_indexed(recs, table, idx + 1) is None  # offsets that are not records
    assert walk_indexed(recs, table, np.r_[idx, idx[:1]]) is None  # a listed twice
    assert walk_indexed(recs + b"\x05\x01", table, idx) is None  # a bad tail: the walk says so


def _writer_file(path, chunk_size):
    from mcap.writer import Writer

    with open(path, "wb") as fh:
        w = Writer(fh, chunk_size=chunk_size)
        w.start()
        sid = w.register_schema("S", "jsonschema", b"{}")
        ch = [w.register_channel(f"/t{k}", "json", sid) for k in range(3)]
        for i in range(600):
            w.add_message(ch[i % 3], log_time=1000 * i, publish_time=1000 * i, data=json.dumps(
                {"i": float(i), "k": i % 3}).encode())
        w.finish()


def test_a_damaged_message_index_changes_nothing(tmp_path, monkeypatch):
    from mares_logs.ingest import mcap_records

    walks = []
    real_walk = mcap_records.walk
    monkeypatch.setattr(mcap_records, "walk", lambda *a: walks.append(1) or real_walk(*a))
    good = tmp_path / "good.mcap"
    _writer_file(good, 2048)
    data = bytearray(good.read_bytes())
    ref = mcap_decoder.DECODER.decode(good)
    assert walks == []  # every chunk framed through its index
    # every MessageIndex record (opcode 0x07) after the first chunk: offsets shifted by one
    pos, hits, chunks = 8, 0, 0
    while pos + 9 <= len(data):
        op, ln = struct.unpack_from("<BQ", data, pos)
        chunks += op == 0x06
        if op == 0x07 and ln >= 6 + 16:
            struct.pack_into("<Q", data, pos + 9 + 6 + 8, struct.unpack_from("<Q", data, pos + 9 + 6 + 8)[0] + 1)
            hits += 1
        if op in (0x0F, 0x02):
            break
        pos += 9 + ln
    assert hits >= 3
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    got = mcap_decoder.DECODER.decode(bad)
    assert len(walks) == chunks > 1  # each chunk (all have a damaged index) was walked instead
    assert got.report.to_dict() == ref.report.to_dict() and not ref.report.skipped
    for name, tb in ref.tables.items():
        assert np.array_equal(tb.t, got.tables[name].t)
        assert tb.fields["i"].tolist() == got.tables[name].fields["i"].tolist()
    assert sum(len(tb) for tb in ref.tables.values()) == 600
