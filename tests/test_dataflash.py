"""DataFlash .bin bulk decoder: equal to pymavlink's DFReader, instances, truncation, damage."""

from __future__ import annotations

import numpy as np
import pytest
from _mavlink_helpers import assert_dataflash_equal, dfreader_tables

from mares_logs.errors import ConfigError, LogFormatError
from mares_logs.ingest.dataflash import DECODER, decode_dataflash


@pytest.mark.parametrize("name", ["ardusub-bench.BIN", "arduplane-truncated.BIN", "ardusub-sea-guided.BIN"])
def test_real_dataflash_equals_dfreader(real_logs, name):
    path = real_logs / name
    ref = dfreader_tables(path)
    raw = decode_dataflash(path)
    assert assert_dataflash_equal(raw, ref) > 10_000
    # same number of records per type as DFReader (FMT included)
    for typ, cols in ref.items():
        first = next(iter(cols.values()))
        assert raw.metadata["record_counts"][typ] == len(first), typ
    assert raw.clock == "boot" and raw.format == "dataflash"


def test_truncated_file_keeps_intact_part(real_logs):
    raw = decode_dataflash(real_logs / "arduplane-truncated.BIN")
    rep = raw.report
    assert rep.stopped_early
    assert rep.stopped_at_byte == 65512  # the AHR2 record starting here is cut at 64 KiB
    assert "cut off" in rep.stop_reason and "AHR2" in rep.stop_reason
    assert len(raw.tables["ATT"]) > 0 and rep.records_read > 1500


def test_instances_units_and_time(real_logs):
    raw = decode_dataflash(real_logs / "ardusub-bench.BIN")
    baro = raw.tables["BARO"]
    b0, b1 = raw.tables["BARO[0]"], raw.tables["BARO[1]"]
    assert len(b0) + len(b1) == len(baro)
    assert set(b1.fields["I"].tolist()) == {1}
    assert raw.metadata["units"]["ATT"]["Pitch"] == "deg"  # from FMTU + UNIT
    assert raw.metadata["units"]["BARO"]["Alt"] == "m"
    att = raw.tables["ATT"]
    np.testing.assert_array_equal(att.t, att.fields["TimeUS"] * 1e-6)
    # the old-style (no FMTU) sea log still gets BARO[1] from the I column
    sea = decode_dataflash(real_logs / "ardusub-sea-guided.BIN")
    alt = sea.tables["BARO[1]"].fields["Alt"]
    assert 12.0 < -alt.max() and -alt.min() < 14.0  # README: depth 12.4-13.8 m


def test_garbage_in_the_middle_is_skipped_and_counted(tmp_path, real_logs):
    data = (real_logs / "ardusub-bench.BIN").read_bytes()
    ref = decode_dataflash(real_logs / "ardusub-bench.BIN")
    cut = data.find(b"\xa3\x95", 150_000)
    p = tmp_path / "garbage.bin"
    p.write_bytes(data[:cut] + b"\x00\x01\xa3\x95\xff" * 20 + data[cut:])
    raw = decode_dataflash(p)
    assert raw.report.skipped["garbage_bytes"] == 100
    assert raw.report.records_read == ref.report.records_read
    np.testing.assert_array_equal(raw.tables["ATT"].fields["Pitch"], ref.tables["ATT"].fields["Pitch"])


def test_not_dataflash(tmp_path, real_logs):
    p = tmp_path / "x.bin"
    p.write_bytes(b"\xa3\x95\x80" + bytes(86))  # an FMT record that declares nothing usable
    with pytest.raises(LogFormatError, match="x.bin"):
        decode_dataflash(p)
    with pytest.raises(ConfigError, match="unknown dataflash option"):
        DECODER.decode(real_logs / "ardusub-bench.BIN", {"dialect": "x"})
    head = (real_logs / "ardusub-bench.BIN").read_bytes()[:4096]
    assert DECODER.sniff(real_logs / "ardusub-bench.BIN", head)
    tlog = real_logs / "ardusub-small.tlog"
    assert not DECODER.sniff(tlog, tlog.read_bytes()[:4096])


def test_text_log_form_equals_dfreader_text(tmp_path, real_logs):
    from _mavlink_helpers import dfreader_text_tables, write_dataflash_text

    from mares_logs.ingest.registry import detect

    path = write_dataflash_text(real_logs / "ardusub-bench.BIN", tmp_path / "bench.log")
    assert detect(path).name == "dataflash"
    raw = DECODER.decode(path)
    assert raw.metadata["form"] == "text" and raw.format == "dataflash"
    ref = dfreader_text_tables(path)
    n = 0
    for typ, cols in ref.items():
        for c, vals in cols.items():
            got = raw.tables[typ].fields[c]
            assert len(got) == len(vals), (typ, c)
            if got.dtype == object:
                assert [str(x) for x in got] == [str(x) for x in vals], (typ, c)
            else:
                np.testing.assert_array_equal(got.astype(float), np.asarray(vals, float),
                                              err_msg=f"{typ}.{c}")
            n += len(vals)
    assert n > 50_000
    binary = decode_dataflash(real_logs / "ardusub-bench.BIN")
    np.testing.assert_allclose(raw.tables["BARO[1]"].fields["Alt"], binary.tables["BARO[1]"].fields["Alt"],
                               rtol=1e-6)
    np.testing.assert_array_equal(raw.tables["ATT"].t, binary.tables["ATT"].t)
    # damaged text: cut mid-line, a garbage line, a bad number -> counted, never fatal
    text = path.read_text().splitlines()
    text.insert(500, "ATT, 12, x, y")
    text.insert(800, "\x00\x01 garbage line")
    k = next(i for i in range(900, len(text)) if text[i].startswith("ATT, "))
    text[k] = "ATT, " + text[k][5:].replace(", ", ", junk, ", 1).rsplit(", ", 1)[0]
    bad = tmp_path / "bad.log"
    bad.write_text("\n".join(text)[:-7])
    r = DECODER.decode(bad)
    assert r.report.skipped["bad_line"] == 1 and r.report.skipped["bad_text_value"] == 1
    assert r.report.skipped["short_line"] >= 2  # the cut last line and "ATT, 12, x, y"
    assert np.isnan(r.tables["ATT"].fields["DesRoll"]).sum() == 1


def test_every_format_char_with_random_bodies_equals_dfreader(tmp_path):
    """One message type per group of format characters, random bodies: the numpy layouts and
    scalings equal DFReader's for every character ArduPilot defines."""
    import struct

    from _mavlink_helpers import assert_dataflash_equal, dfreader_tables

    from mares_logs.ingest.dataflash import FORMAT_CHARS

    rng = np.random.default_rng(1)
    groups = {"NUMS": "QbBhHiIqfdcCeELM", "TEXT": "QnNZ", "ARRY": "Qa", "HALF": "Qg"}
    out = bytearray(b"\xa3\x95\x80" + struct.pack("<BB4s16s64s", 128, 89, b"FMT", b"BBnNZ",
                                                   b"Type,Length,Name,Format,Columns"))
    bodies = {}
    for k, (name, fmt) in enumerate(groups.items()):
        cols = ["TimeUS"] + [f"F{i}" for i in range(1, len(fmt))]
        size = sum(np.dtype(FORMAT_CHARS[c][0]).itemsize * (32 if c == "a" else 1) for c in fmt)
        out += b"\xa3\x95\x80" + struct.pack("<BB4s16s64s", 200 + k, size + 3, name.encode(), fmt.encode(),
                                             ",".join(cols).encode())
        bodies[200 + k] = size
    for i in range(200):
        typ = 200 + i % len(groups)
        body = bytearray(rng.integers(0, 256, bodies[typ], dtype=np.uint8).tobytes())
        body[:8] = struct.pack("<Q", 1_000_000 + i * 1000)
        if typ == 201:  # text: printable ASCII with NUL padding
            body[8:] = bytes(rng.choice(list(b"abcXYZ019 _-"), len(body) - 8).tolist())
            body[-5:] = bytes(5)
        out += b"\xa3\x95" + bytes([typ]) + bytes(body)
    p = tmp_path / "chars.bin"
    p.write_bytes(bytes(out))
    ref = dfreader_tables(p)
    raw = decode_dataflash(p)
    assert set(groups) <= set(ref)
    assert assert_dataflash_equal(raw, ref) >= 200 * 5


def test_a_cut_inside_a_record_header_is_reported(tmp_path, repo):
    """A file ending one or two bytes into a record's 3-byte header was read as intact."""
    from mares_logs.ingest.dataflash import decode_dataflash

    data = (repo / "sample_logs" / "rov2_healthy.bin").read_bytes()
    at = data.find(b"\xa3\x95", len(data) // 2)
    full = decode_dataflash(repo / "sample_logs" / "rov2_healthy.bin").report
    for keep in (1, 2):
        p = tmp_path / f"cut{keep}.bin"
        p.write_bytes(data[:at + keep])
        rep = decode_dataflash(p).report
        assert rep.stopped_early and rep.stopped_at_byte == at, rep.to_dict()
        assert rep.records_read < full.records_read
    p.write_bytes(data[:at] + b"\x01")  # one stray byte that cannot start a record: garbage
    rep = decode_dataflash(p).report
    assert not rep.stopped_early and rep.skipped == {"garbage_bytes": 1}
