"""ROS 1 .bag and ROS 2 .db3 bags (issue 20): written by rosbags with standard ROS message
types carrying a simulated dive, ingested back through the unchanged ros2-common preset to
the simulated values (ROS ENU/FLU -> NED/FRD signs); same tables and fields as the same
messages in an MCAP file; truncated and corrupted bags keep their intact part, counted."""

from __future__ import annotations

import json

import numpy as np
import pytest
from _fdi_helpers import sim
from mares_analyze.main import main

from mares_logs.errors import ConfigError
from mares_logs.ingest import describe_log, open_log
from mares_logs.ingest import transforms as tf
from mares_logs.ingest.damage import input_damage
from mares_logs.ingest.rosbag import DECODERS

P0, RHO, G = 101325.0, 1025.0, 9.81
PARAMS = {"surface_pressure_pa": P0, "fluid_density_kg_m3": RHO, "gravity_m_s2": G}


@pytest.fixture(scope="module")
def dive():
    return sim(duration_s=30.0)


def _ros_messages(res, T):
    """(topic, type, t_ns, message) of the dive as ROS messages: FluidPressure from the depth
    reading, Imu from the AHRS (ENU/FLU: roll, -pitch, pi/2 - yaw; angular y = -q)."""
    Header, Time = T["std_msgs/msg/Header"], T["builtin_interfaces/msg/Time"]
    fields = set(Header.__dataclass_fields__)

    def header(t_ns, i):
        kw = {"stamp": Time(sec=int(t_ns // 10**9), nanosec=int(t_ns % 10**9)), "frame_id": "base_link"}
        return Header(seq=i, **kw) if "seq" in fields else Header(**kw)

    out = []
    d = res.samples["depth"]
    for i, (t, z) in enumerate(zip(d["t_ns"], d["depth_m"])):
        out.append(("/bar30/pressure", "sensor_msgs/msg/FluidPressure", int(t), T["sensor_msgs/msg/FluidPressure"](
            header=header(t, i), fluid_pressure=P0 + RHO * G * float(z), variance=0.0)))
    a = res.samples["attitude"]
    x, y, z, w = tf.euler_to_quaternion(a["roll_rad"], -a["pitch_rad"], np.pi / 2 - a["yaw_rad"])
    Q, V = T["geometry_msgs/msg/Quaternion"], T["geometry_msgs/msg/Vector3"]
    for i, t in enumerate(a["t_ns"]):
        out.append(("/imu/data", "sensor_msgs/msg/Imu", int(t), T["sensor_msgs/msg/Imu"](
            header=header(t, i), orientation=Q(x=float(x[i]), y=float(y[i]), z=float(z[i]), w=float(w[i])),
            orientation_covariance=np.zeros(9), angular_velocity=V(x=0.0, y=-float(a["pitch_rate_rad_s"][i]), z=0.0),
            angular_velocity_covariance=np.zeros(9), linear_acceleration=V(x=0.0, y=0.0, z=9.8),
            linear_acceleration_covariance=np.zeros(9))))
    out.sort(key=lambda m: m[2])
    return out


def write_ros1(res, path, compression=None, chunk_bytes=1 << 20):
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS1_NOETIC)
    w = Writer(path)
    if compression:
        w.set_compression(getattr(Writer.CompressionFormat, compression))
    w.chunk_threshold = chunk_bytes
    w.open()
    conns = {}
    for topic, typ, t, msg in _ros_messages(res, ts.types):
        if topic not in conns:
            conns[topic] = w.add_connection(topic, typ, typestore=ts)
        w.write(conns[topic], t, ts.serialize_ros1(msg, typ))
    w.close()
    return path


def write_ros2(res, folder, version=9):
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    with Writer(folder, version=version) as w:
        conns = {}
        for topic, typ, t, msg in _ros_messages(res, ts.types):
            if topic not in conns:
                conns[topic] = w.add_connection(topic, typ, typestore=ts)
            w.write(conns[topic], t, ts.serialize_cdr(msg, typ))
    return folder


def _check_dive(fr, res, n=None):
    """The frame carries the dive: depth, pitch (+ nose up), roll, yaw, q (+ nose going up)."""
    d, a = res.samples["depth"], res.samples["attitude"]
    t, z = fr.series("depth_m")
    k = z.size if n is None else n
    assert k > 10
    assert np.allclose(z, d["depth_m"][:k], atol=1e-9)
    t0 = d["t_ns"][0] * 1e-9
    assert fr.meta.start_time_unix_s == pytest.approx(t0)
    m = fr.series("pitch_rad")[1].size
    assert np.allclose(fr.series("pitch_rad")[1], a["pitch_rad"][:m], atol=1e-9)
    assert np.allclose(fr.series("roll_rad")[1], a["roll_rad"][:m], atol=1e-9)
    dyaw = np.angle(np.exp(1j * (fr.series("yaw_rad")[1] - a["yaw_rad"][:m])))
    assert np.allclose(dyaw, 0.0, atol=1e-9)
    assert np.allclose(fr.series("pitch_rate_rad_s")[1], a["pitch_rate_rad_s"][:m], atol=1e-12)
    assert np.ptp(fr.series("pitch_rad")[1]) > 1e-3  # the dive pitches: a sign error would show


@pytest.mark.parametrize("compression", [None, "BZ2", "LZ4"])
def test_ros1_bag_round_trip_through_the_ros2_preset(dive, tmp_path, compression):
    p = write_ros1(dive, tmp_path / "dive.bag", compression)
    res = open_log(p, params=PARAMS)
    assert res.format == "rosbag1" and res.preset_name == "ros2-common"
    _check_dive(res.frame, dive)
    assert not res.raw_report.stopped_early and not res.raw_report.skipped


@pytest.mark.parametrize("version", [8, 9])
def test_ros2_db3_round_trip(dive, tmp_path, version):
    folder = write_ros2(dive, tmp_path / "dive_bag", version)
    db3 = next(folder.glob("*.db3"))
    for p in (folder, db3):  # the bag folder or its .db3 file
        res = open_log(p, params=PARAMS)
        assert res.format == "rosbag2" and res.preset_name == "ros2-common"
        _check_dive(res.frame, dive)


def test_bag_tables_and_fields_are_those_of_the_same_messages_in_mcap(dive, tmp_path):
    """Same topic, schema and field names as mcap_ros2 gives for ROS 2 messages (a ROS 1
    header adds header.seq), so mappings written for MCAP work on bags."""
    from mcap_ros2.writer import Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    msgs = _ros_messages(dive, ts.types)[:40]
    mc = tmp_path / "same.mcap"
    with mc.open("wb") as fh:
        w = Writer(fh)
        defs = {}
        for topic, typ, t, msg in msgs:
            if typ not in defs:
                defs[typ] = w.register_msgdef(typ, ts.generate_msgdef(typ, ros_version=2)[0])
            w.write_message(topic, defs[typ], json.loads(json.dumps(_as_dict(msg))), log_time=t)
        w.finish()
    bag1 = write_ros1(dive, tmp_path / "same.bag")
    bag2 = write_ros2(dive, tmp_path / "same_bag")
    want = {t["name"]: (t["schema"], t["field_names"]) for t in describe_log(mc, max_fields=999)["tables"]}
    for bag in (bag1, bag2):
        got = {t["name"]: (t["schema"], [f for f in t["field_names"] if f != "header.seq"])
               for t in describe_log(bag, max_fields=999)["tables"]}
        assert got == want


def _as_dict(msg):
    if hasattr(msg, "__dataclass_fields__"):
        return {k: _as_dict(getattr(msg, k)) for k in msg.__dataclass_fields__ if not k.startswith("__")}
    if isinstance(msg, np.ndarray):
        return msg.tolist()
    return msg


def test_truncated_ros1_bag_keeps_the_messages_before_the_cut(dive, tmp_path):
    whole = write_ros1(dive, tmp_path / "whole.bag", chunk_bytes=20_000).read_bytes()
    p = tmp_path / "cut.bag"
    p.write_bytes(whole[: len(whole) // 2])
    res = open_log(p, params=PARAMS)
    rep = res.raw_report
    assert rep.stopped_early and 0 < rep.stopped_at_byte < len(whole) // 2
    n = res.frame.series("depth_m")[1].size
    assert 0.3 < n / dive.samples["depth"]["t_ns"].size < 0.7
    _check_dive(res.frame, dive, n)  # the kept samples are the first ones, exact
    assert any("reading stopped" in w for w in input_damage(res.frame.meta.ingest_report))


def test_corrupted_bz2_chunk_is_skipped_and_reading_goes_on(dive, tmp_path):
    good = write_ros1(dive, tmp_path / "good.bag", "BZ2", chunk_bytes=20_000)
    data = bytearray(good.read_bytes())
    # the third chunk's compressed payload: the second "BZh" stream after the first two
    starts = [i for i in range(len(data) - 3) if data[i:i + 3] == b"BZh"]
    assert len(starts) > 5
    data[starts[2] + 40:starts[2] + 80] = bytes(40)
    p = tmp_path / "bad.bag"
    p.write_bytes(bytes(data))
    res = open_log(p, params=PARAMS)
    rep = res.raw_report
    assert rep.skipped.get("chunk_decompress_failed") == 1 and not rep.stopped_early
    n_all = dive.samples["depth"]["t_ns"].size
    t = res.frame.series("depth_m")[0]
    assert 0.5 * n_all < t.size < n_all  # one chunk lost, the chunks after it kept
    assert t[-1] == pytest.approx((dive.samples["depth"]["t_ns"][-1] - dive.samples["depth"]["t_ns"][0]) * 1e-9)


def test_truncated_db3_keeps_the_rows_before_the_cut(dive, tmp_path):
    folder = write_ros2(dive, tmp_path / "bag")
    db3 = next(folder.glob("*.db3"))
    data = db3.read_bytes()
    p = tmp_path / "cut.db3"
    p.write_bytes(data[: len(data) // 2])
    res = open_log(p, params=PARAMS)
    assert res.raw_report.stopped_early and "damaged SQLite" in res.raw_report.stop_reason
    n = res.frame.series("depth_m")[1].size
    assert 0 < n < dive.samples["depth"]["t_ns"].size
    _check_dive(res.frame, dive, n)


def test_bag_with_a_type_it_cannot_decode_lists_it(tmp_path, capsys):
    """A ROS 2 bag of a custom type whose definition it does not store: listed by info, counted,
    not decoded; a standard type without a stored definition is decoded from rosbags' types."""
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    ts = get_typestore(Stores.EMPTY)
    ts.register(get_types_from_msg("float64 x\n", "acme_msgs/msg/Thing"))
    folder = tmp_path / "custom"
    with Writer(folder, version=8) as w:
        c = w.add_connection("/acme/thing", "acme_msgs/msg/Thing", typestore=ts)
        for i in range(7):
            w.write(c, 10**9 * (i + 1), ts.serialize_cdr(ts.types["acme_msgs/msg/Thing"](x=float(i)),
                                                          "acme_msgs/msg/Thing"))
    import sqlite3

    with sqlite3.connect(next(folder.glob("*.db3"))) as con:  # as rosbag2 before Iron: no definitions
        con.execute("DELETE FROM message_definitions")
    d = describe_log(folder)
    ch = {c["name"]: c for c in d["channels"]}["/acme/thing"]
    assert ch["count"] == 7 and ch["decoded"] == 0 and not ch["decodable"]
    assert "no definition" in ch["why_not"] and ch["schema"] == "acme_msgs/msg/Thing"
    assert d["decode"]["skipped"]["undecodable_type"] == 7
    assert main(["ingest", str(folder), "-o", str(tmp_path / "x.parquet")]) != 0
    err = capsys.readouterr().err
    assert "no message could be decoded" in err and "Traceback" not in err


@pytest.mark.parametrize("content", [b"#ROSBAG V2.0\n", b"#ROSBAG V2.0\n\xff\xff\xff\xff", b"SQLite format 3\x00xx"])
def test_garbage_bags_fail_with_one_line(tmp_path, capsys, content):
    p = tmp_path / ("x.db3" if content.startswith(b"SQLite") else "x.bag")
    p.write_bytes(content)
    assert main(["ingest", str(p), "-o", str(tmp_path / "x.parquet")]) != 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(p) in err[0] and "Traceback" not in err[0]


def test_decoder_options_are_checked(tmp_path):
    for d in DECODERS:
        with pytest.raises(ConfigError, match="unknown .* decoder option 'bogus'"):
            d.decode(tmp_path / "none", {"bogus": 1})


def test_header_time_option(dive, tmp_path):
    p = write_ros1(dive, tmp_path / "h.bag")
    raw = DECODERS[0].decode(p, {"time": "header"})
    t = raw.tables["/bar30/pressure"].t
    assert np.allclose(t, dive.samples["depth"]["t_ns"] * 1e-9, atol=1e-6)
    with pytest.raises(ConfigError, match="time must be"):
        DECODERS[0].decode(p, {"time": "publish_time"})


@pytest.mark.parametrize("fmt", ["ros1", "ros2"])
def test_message_size_and_field_caps_as_in_mcap(dive, tmp_path, fmt):
    """max_message_bytes / max_fields bound what a hostile bag costs, counted as MCAP counts
    them: the too-large messages are listed with their times, the other topics kept whole."""
    if fmt == "ros1":
        p, dec = write_ros1(dive, tmp_path / "c.bag"), DECODERS[0]
    else:
        p, dec = next(write_ros2(dive, tmp_path / "c_bag").glob("*.db3")), DECODERS[1]
    whole = dec.decode(p)
    n_imu = len(whole.tables["/imu/data"])
    raw = dec.decode(p, {"max_message_bytes": 200})  # an Imu is ~300 bytes, a FluidPressure ~50
    assert "/imu/data" not in raw.tables and raw.report.skipped["message_too_large"] == n_imu
    assert any("/imu/data" in n and "max_message_bytes" in n for n in raw.report.notes)
    imu = next(c for c in raw.channels if c.name == "/imu/data")
    assert (imu.count, imu.decoded) == (n_imu, 0)
    depth, depth_whole = raw.tables["/bar30/pressure"], whole.tables["/bar30/pressure"]
    assert np.array_equal(depth.t, depth_whole.t)
    assert np.array_equal(depth.fields["fluid_pressure"], depth_whole.fields["fluid_pressure"])
    capped = dec.decode(p, {"max_fields": 3})
    assert capped.report.skipped["message_fields_capped"] == n_imu + len(depth_whole)
    assert all(len(tb.fields) <= 3 for tb in capped.tables.values())
    with pytest.raises(ConfigError, match="max_message_bytes must be a positive integer"):
        dec.decode(p, {"max_message_bytes": 0})
