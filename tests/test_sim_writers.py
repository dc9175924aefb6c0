"""Written logs open with the formats' own readers (mcap, pymavlink) and round-trip the values."""

from __future__ import annotations

import json
import struct

import numpy as np
import pandas as pd
import pytest
from _sim_helpers import small_mission
from mcap.reader import make_reader
from pymavlink import mavutil

from mares_logs.ingest.api import open_log
from mares_logs.sim import simulate
from mares_logs.sim.writers import write_logs
from mares_logs.sim.writers.messages import MESSAGES, schema_path
from mares_logs.sim.writers.tlog import CUSTOM_MODE, pressure_hpa

FAULTS = [{"thruster": "bow", "kind": "reversed", "onset_s": 5.0, "gamma": 2.0}]


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    res = simulate(small_mission(duration_s=12.0, faults=FAULTS))
    out = tmp_path_factory.mktemp("logs")
    return res, write_logs(res, out)


def test_committed_mcap_schemas_match_the_declaration():
    for m in MESSAGES:
        p = schema_path(m)
        assert p.exists(), "run: python -m mares_logs.sim.writers.messages --write"
        assert p.read_bytes() == m.schema_bytes(), f"{p.name} drifted; regenerate it"


def _read_mcap(path):
    topics: dict[str, list] = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        for schema, channel, msg in reader.iter_messages():
            assert schema.encoding == "jsonschema" and channel.message_encoding == "json"
            body = json.loads(msg.data)
            assert set(body) == set(json.loads(schema.data)["required"])
            topics.setdefault(channel.topic, []).append((msg.log_time, body))
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    return summary, topics, metadata


def test_mcap_reads_back_with_mcap_reader_and_rebuilds_the_same_frame(written):
    res, paths = written
    summary, topics, metadata = _read_mcap(paths["mcap"])
    assert summary.statistics.message_count == sum(len(v) for v in topics.values())
    assert set(topics) == {m.topic for m in MESSAGES}
    # the project's ingest (mares-mcap preset) gives back exactly the simulator's frame
    frame = open_log(paths["mcap"]).frame
    pd.testing.assert_frame_equal(frame.data, res.frame.data, check_exact=True)
    pd.testing.assert_frame_equal(frame.events, res.frame.events, check_exact=True, check_dtype=False)
    assert frame.meta.start_time_unix_s == res.frame.meta.start_time_unix_s
    # ground truth only in metadata, and it is the simulator's
    truth = json.loads(metadata["mares.truth"]["json"])
    assert truth["faults"][0]["thruster"] == "bow" and truth["faults"][0]["gamma"] == 2.0
    assert json.loads(metadata["mares.mission"]["json"])["name"] == "test_dive"
    assert not any("gamma" in json.dumps(b) for v in topics.values() for _, b in v)


def test_tlog_reads_back_with_pymavlink_and_round_trips(written):
    res, paths = written
    conn = mavutil.mavlink_connection(str(paths["tlog"]))
    got: dict[str, list] = {}
    while True:
        m = conn.recv_match()
        if m is None:
            break
        assert m.get_type() != "BAD_DATA", m
        got.setdefault(m.get_type(), []).append((conn.timestamp, m))
    s = res.samples
    assert len(got["ATTITUDE"]) == s["attitude"]["t_ns"].size
    pitch = np.array([m.pitch for _, m in got["ATTITUDE"]])
    np.testing.assert_allclose(pitch, s["attitude"]["pitch_rad"], atol=1e-6)  # float32
    t_att = np.array([t for t, _ in got["ATTITUDE"]])
    np.testing.assert_allclose(t_att, s["attitude"]["t_ns"] / 1e9, atol=1e-6)
    vp = res.vehicle
    p = np.array([m.press_abs for _, m in got["SCALED_PRESSURE2"]])
    depth = (p - 1013.25) * 100 / (vp.rigid_body.rho_kg_m3 * vp.rigid_body.g_m_s2)
    np.testing.assert_allclose(depth, s["depth"]["depth_m"], atol=2e-5)
    np.testing.assert_allclose(p, pressure_hpa(s["depth"]["depth_m"], vp.rigid_body.rho_kg_m3,
                                                vp.rigid_body.g_m_s2), atol=1e-3)
    bow_pwm = np.array([m.servo4_raw for _, m in got["SERVO_OUTPUT_RAW"]])
    bow = vp.thrust_curve.force(bow_pwm)
    f = s["thrusters"]["bow_n"]
    live = np.abs(f) > 0.1
    np.testing.assert_allclose(bow[live], f[live], atol=0.03)  # 1 µs of the curve = 0.04 N
    hb = got["HEARTBEAT"]
    assert [m.custom_mode for _, m in hb] == [CUSTOM_MODE[x] for x in s["mode"]["mode"]]
    assert hb[0][1].custom_mode == CUSTOM_MODE["normal"]
    assert all(m.type == 12 and m.autopilot == 3 for _, m in hb)  # SUBMARINE, ARDUPILOTMEGA
    texts = [m.text for _, m in got["STATUSTEXT"]]
    assert texts[0].startswith("mission test_dive")
    names = {m.name for _, m in got["NAMED_VALUE_FLOAT"]}
    assert names == {"z_d", "theta_d", "u_d"}


def test_tlog_packets_carry_the_ground_station_timestamp(written):
    res, paths = written
    raw = paths["tlog"].read_bytes()
    t_us = struct.unpack(">Q", raw[:8])[0]
    assert t_us == int(res.mission.start_time_unix_s * 1e6)
    assert raw[8] == 0xFD  # MAVLink 2 start byte right after the timestamp


def test_same_seed_gives_byte_identical_files(tmp_path):
    m = small_mission(duration_s=3.0, faults=FAULTS)
    a = write_logs(simulate(m), tmp_path / "a")
    b = write_logs(simulate(m), tmp_path / "b")
    c = write_logs(simulate(m.with_seed(7)), tmp_path / "c")
    for fmt in ("mcap", "tlog"):
        assert a[fmt].read_bytes() == b[fmt].read_bytes()
        assert a[fmt].read_bytes() != c[fmt].read_bytes()


def test_tlog_ingests_with_the_mares_tlog_preset_close_to_the_frame(written):
    res, paths = written
    got = open_log(paths["tlog"])
    assert got.preset_name == "mares-tlog"
    fr = got.frame
    for col, atol in (("depth_m", 2e-5), ("pitch_rad", 1e-6), ("pitch_rate_rad_s", 1e-6),
                      ("depth_ref_m", 1e-6)):
        t1, v1 = fr.series(col)
        t2, v2 = res.frame.series(col)
        np.testing.assert_allclose(t1, t2, atol=1e-6)
        np.testing.assert_allclose(v1, v2, atol=atol, err_msg=col)
    _, bow = fr.series("thrust_bow_n")
    _, bow_sim = res.frame.series("thrust_bow_n")
    live = np.abs(bow_sim) > 0.1
    np.testing.assert_allclose(bow[live], bow_sim[live], atol=0.03)
    assert list(fr.series("mode")[1]) == list(res.frame.series("mode")[1])


def test_dataflash_reads_back_with_dfreader_and_the_ardusub_preset(written, tmp_path):
    from pymavlink import DFReader

    res, _ = written
    path = write_logs(res, tmp_path, ["bin"])["bin"]
    reader = DFReader.DFReader_binary(str(path))
    counts: dict[str, int] = {}
    att = []
    while True:
        m = reader.recv_msg()
        if m is None:
            break
        counts[m.get_type()] = counts.get(m.get_type(), 0) + 1
        if m.get_type() == "ATT":
            att.append(m.Pitch)
    s = res.samples
    assert "BAD_DATA" not in counts
    assert counts["ATT"] == s["attitude"]["t_ns"].size and counts["RCOU"] == s["thrusters"]["t_ns"].size
    np.testing.assert_allclose(np.radians(att), s["attitude"]["pitch_rad"], atol=1e-4)  # centi-degrees
    got = open_log(path)
    assert got.preset_name == "mares-dataflash"  # by the writer's banner, not read as ArduSub motors
    for col, atol in (("depth_m", 1e-6), ("depth_ref_m", 1e-6), ("pitch_rate_rad_s", 1e-6),
                      ("surge_ref_mps", 1e-6)):
        np.testing.assert_allclose(got.frame.series(col)[1], res.frame.series(col)[1], atol=atol)
    assert set(got.frame.series("surge_source")[1]) == {"commanded"}
    # thrust: bow on C5, stern on C7, through the vehicle's curve with the writer's own sign
    for th in ("bow", "stern", "port", "stbd"):
        _, f = got.frame.series(f"thrust_{th}_n")
        _, f_sim = res.frame.series(f"thrust_{th}_n")
        live = np.abs(f_sim) > 0.1
        assert live.sum() > 100, th
        np.testing.assert_allclose(f[live], f_sim[live], atol=0.03, err_msg=th)
    assert list(got.frame.series("mode")[1]) == [m for i, m in enumerate(s["mode"]["mode"])
                                                 if i == 0 or m != s["mode"]["mode"][i - 1]]


@pytest.mark.parametrize("mission, faulty", [("healthy_dive", None), ("stern_dead_transit", "stern"),
                                             ("bow_fault_hover", "bow")])
def test_dataflash_samples_get_the_same_fdi_verdict_as_the_tlog(tmp_path, capsys, mission, faulty):
    """Issue 17 item 1: 'sample healthy_dive --formats bin' then 'fdi' said FAULT on the bow."""
    from cli.main import main

    assert main(["sample", mission, "--formats", "bin,tlog", "-o", str(tmp_path), "--json"]) == 0
    capsys.readouterr()
    got = {}
    for ext in ("bin", "tlog"):
        assert main(["fdi", str(tmp_path / f"{mission}.{ext}"), "--json"]) == 0
        got[ext] = json.loads(capsys.readouterr().out)
    for ext, d in got.items():
        thrusters = sorted({e["thruster"] for e in d["events"]})
        assert thrusters == ([faulty] if faulty else []), (ext, d["verdict"])
        assert d["surge_source"] == got["tlog"]["surge_source"] != "zero", ext
    assert got["bin"]["verdict"] == got["tlog"]["verdict"]
