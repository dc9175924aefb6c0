"""Issue 17 items 4 and 7: one bad timestamp or one bad message does not reject a log.

A bad timestamp is dropped and counted by the robust time-base check (frame/assemble.py,
``time_outliers``); a non-numeric, too large, nested or true/false value in a numeric
field is dropped and counted by the MCAP decoder."""

from __future__ import annotations

import json
import struct
import sys
from pathlib import Path

import numpy as np
import pytest
from _ingest_helpers import T0_NS, mares_signals, write_json_mcap

from mares_logs.frame.assemble import Signal, assemble, time_outliers
from mares_logs.ingest import describe_log, open_log


def test_time_outliers_drop_stray_samples_and_keep_real_gaps():
    t = np.concatenate([np.arange(0, 50, 0.1), np.arange(150, 200, 0.1)])  # a real 100 s gap
    bad = t.copy()
    bad[0] = 1e6  # first sample
    bad[200] = -3e5
    bad[300] = bad[301] = 8600.0  # two in a row
    bad[-1] = 2 ** 40 * 1e-6
    m = time_outliers(bad)
    assert sorted(np.flatnonzero(m)) == [0, 200, 300, 301, t.size - 1]
    assert time_outliers(t) is None  # the gap is not an outlier
    frame, rep = assemble([Signal("depth_m", bad, np.ones(t.size)),
                           Signal("pitch_rad", t, np.zeros(t.size))], check=True)
    assert rep.totals()["outlier_times"] == 5
    assert frame.t[-1] == pytest.approx(199.9)


def _outliers_by_definition(t: np.ndarray) -> np.ndarray:
    """The rule of frame/assemble.py written out sample by sample (reflected edges)."""
    k = 3
    d = np.abs(np.diff(t))
    tol = max(5.0, 50.0 * float(np.median(d[d > 0])))
    pad = np.pad(t, k, mode="reflect")
    return np.array([abs(t[i] - np.median(pad[i:i + 2 * k + 1])) > tol for i in range(t.size)])


@pytest.mark.parametrize("seed", range(6))
def test_time_outliers_shortcut_for_increasing_time_is_the_rule(seed):
    """Time that never goes back takes a shortcut (only the edges can be outliers): the same
    answer as the rule itself, including a first or last sample far from the others."""
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.exponential(0.1, 400))
    if seed % 3 == 1:
        t[0] -= 1000.0  # a first sample long before the rest: still increasing
    if seed % 3 == 2:
        t[-2:] += 5000.0  # the last two long after
    t[150:] += 60.0 * (seed % 2)  # a real gap inside
    want = _outliers_by_definition(t)
    got = time_outliers(t)
    assert np.array_equal(np.zeros(t.size, bool) if got is None else got, want)
    assert want.any() == (seed % 3 != 0)


def _mcap(path, depth_msgs=None, depth_times=None):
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


@pytest.mark.parametrize("bit", [50, 55, 62])  # +13 days (inside the t_s bounds), +1 year, near 1970
def test_one_flipped_time_bit_is_dropped_and_counted(tmp_path, bit):
    t = int(T0_NS + 5 * 10**9) ^ (1 << bit)
    if bit == 62:
        t = 12345
    p = _mcap(tmp_path / "flip.mcap", depth_times={50: t})
    res = open_log(p)
    fr = res.frame
    assert fr.duration_s == pytest.approx(20.0, abs=0.05)
    assert fr.meta.ingest_report["time_totals"]["outlier_times"] == 1
    assert np.isfinite(fr.series("depth_m")[1]).sum() == 199
    info = describe_log(p)
    assert info["ingest_would"] == "succeed"
    assert info["duration_s"] == pytest.approx(20.0, abs=0.05)  # info says what ingest does
    assert {t["name"]: t["time_outliers"] for t in info["tables"]}["/mares/depth"] == 1


def test_flipped_time_bit_in_a_dataflash_log_does_not_change_the_verdict(tmp_path, capsys):
    from cli.main import main

    assert main(["sample", "healthy_dive", "--formats", "bin", "-o", str(tmp_path), "--json"]) == 0
    b = bytearray((tmp_path / "healthy_dive.bin").read_bytes())
    i, n = 0, 0
    while n < 500:  # the 500th ATT record
        i = b.find(b"\xa3\x95\x42", i + 1)
        n += 1
    (t,) = struct.unpack_from("<Q", b, i + 3)
    for bit, name in ((40, "flip40.bin"), (33, "flip33.bin")):  # +12.7 days, +2.4 hours
        struct.pack_into("<Q", b, i + 3, t ^ (1 << bit))
        (tmp_path / name).write_bytes(b)
        capsys.readouterr()
        assert main(["fdi", str(tmp_path / name), "--json"]) == 0
        d = json.loads(capsys.readouterr().out)
        assert d["events"] == [] and d["undecidable_fraction"] < 0.15, d["verdict"]
        assert d["duration_s"] == pytest.approx(120.0, abs=0.1)


NESTED = {"depth_m": 1.0}
for _ in range(5000):
    NESTED = {"a": NESTED}


@pytest.mark.parametrize("bad, dropped", [
    ({i * 10 + 3: {"depth_m": "abc"} for i in range(12)}, 12),  # text
    ({50: {"depth_m": 10 ** 400}}, 1),  # a 401-digit integer
    ({50: {"depth_m": True}, 60: {"depth_m": False}}, 2),  # JSON true is not depth 1.0
    ({50: {"depth_m": [1.0, 2.0]}, 60: {"depth_m": {"x": 1.0}}}, 2),  # lists, objects
    ({50: NESTED}, 1),  # nested deeper than Python's recursion limit
])
def test_one_bad_message_is_dropped_not_the_log(tmp_path, bad, dropped):
    old = sys.getrecursionlimit()
    sys.setrecursionlimit(20000)  # only to write the nested message
    try:
        p = _mcap(tmp_path / "bad.mcap", depth_msgs=bad)
    finally:
        sys.setrecursionlimit(old)
    res = open_log(p)
    _, z = res.frame.series("depth_m")
    assert np.isfinite(z).sum() == 200 - dropped
    assert not np.any(np.isclose(z, 1.0)) and not np.any(z == 0.0)
    skipped = res.raw_report.skipped
    assert skipped.get("non_numeric_value", 0) + skipped.get("message_decode_error", 0) == dropped
    assert describe_log(p)["ingest_would"] == "succeed"


def test_fdi_says_when_its_input_was_damaged(tmp_path, capsys):
    """Issue 17 item 10: fdi printed no warning on damaged files where info reported damage."""
    from cli.main import main

    p = _mcap(tmp_path / "flip.mcap", depth_times={50: int(T0_NS + 5 * 10**9) ^ (1 << 50)},
              depth_msgs={60: {"depth_m": "abc"}})
    assert main(["fdi", str(p), "--json"]) == 0
    w = json.loads(capsys.readouterr().out)["warnings"]
    assert any("bad timestamp" in x and "depth_m" in x for x in w), w
    assert any("non_numeric_value 1" in x for x in w), w
    clean = _mcap(tmp_path / "clean.mcap")
    assert main(["fdi", str(clean), "--json"]) == 0
    assert not any("damaged" in x for x in json.loads(capsys.readouterr().out)["warnings"])


def test_fdi_ingests_with_the_given_vehicle(monkeypatch, capsys):
    """Issue 17 item 10: 'fdi --vehicle' ignored the vehicle's thrust curve at ingest."""
    import mares_logs.ingest as ingest
    from cli.main import main
    from mares_logs.vehicle.params import resolve_vehicle_path

    seen = {}
    real = ingest.load_input

    def spy(path, **kw):
        seen.update(kw)
        return real(path, **kw)

    monkeypatch.setattr(ingest, "load_input", spy)
    log = Path(__file__).resolve().parents[1] / "sample_logs" / "healthy_dive.tlog"
    assert main(["fdi", str(log), "--vehicle", "mares", "--json"]) == 0
    v = seen["vehicle"]  # a VehicleParams, or the name/path the ingest resolves itself
    assert (v.source if hasattr(v, "source") else str(resolve_vehicle_path(v))) == str(resolve_vehicle_path("mares"))


def _records(b: bytes):
    """(offset, opcode, length) of the top-level MCAP records after the magic."""
    pos = 8
    while pos + 9 <= len(b):
        op, ln = struct.unpack_from("<BQ", b, pos)
        yield pos, op, ln
        if op == 0x0F:  # DataEnd
            return
        pos += 9 + ln


def test_damage_in_the_first_chunk_keeps_every_later_chunk(tmp_path):
    """Issue 17 item 5: channels were only read from inside chunks, so one bad byte in the
    first chunk lost every later intact chunk; the summary section has them too."""
    from _ingest_helpers import write_mares_mcap

    p = write_mares_mcap(tmp_path / "ok.mcap", duration_s=20.0, chunk_size=4096)
    b = bytearray(p.read_bytes())
    first = next(pos for pos, op, _ in _records(bytes(b)) if op == 0x06)
    b[first + 9 + 40 + 20] ^= 0xFF  # inside the first chunk's compressed records
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(b))
    full, got = open_log(p).frame, open_log(bad)
    assert got.raw_report.skipped.get("chunk_crc_mismatch", 0) + got.raw_report.skipped.get(
        "chunk_decompress_failed", 0) == 1
    n_full = np.isfinite(full.series("depth_m")[1]).sum()
    n_got = np.isfinite(got.frame.series("depth_m")[1]).sum()
    assert n_got >= n_full - 20, (n_got, n_full)  # only the first chunk's messages lost


def test_a_malformed_top_level_schema_record_is_skipped_not_the_rest(tmp_path):
    from mcap.writer import Writer

    p = tmp_path / "flat.mcap"
    with p.open("wb") as fh:
        w = Writer(fh, use_chunking=False)
        w.start(profile="", library="test")
        sid = w.register_schema(name="mares.Depth", encoding="jsonschema", data=b"{}")
        cid = w.register_channel(topic="/mares/depth", message_encoding="json", schema_id=sid)
        for i in range(100):
            w.add_message(cid, log_time=T0_NS + i * 10**8, publish_time=T0_NS + i * 10**8,
                          data=json.dumps({"depth_m": 1.0 + 0.01 * i}).encode())
        w.finish()
    b = bytearray(p.read_bytes())
    pos = next(pos for pos, op, _ in _records(bytes(b)) if op == 0x03)
    struct.pack_into("<I", b, pos + 9 + 2, 0xFFFFFF)  # schema name length past the record
    p.write_bytes(bytes(b))
    from mares_logs.ingest.mcap_decoder import DECODER

    raw = DECODER.decode(p)
    assert raw.report.skipped.get("record_malformed") == 1 and not raw.report.stopped_early
    assert len(raw.tables["/mares/depth"]) == 100
