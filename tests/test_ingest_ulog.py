"""PX4 ULog (issue 20): a ULog written in the test (tests/_ulog_writer.py, from the file-format
spec, independent of pyulog) carrying a simulated dive, read back with pyulog through the
px4-ulog preset to the simulated values; multi-instance topics apart; parameters and logged
messages into the frame's metadata and events; truncated files keep their intact part."""

from __future__ import annotations

import json

import numpy as np
import pytest
from _fdi_helpers import sim
from _ulog_writer import UlogWriter, quaternion_wxyz
from mares_analyze.main import main

from mares_logs.ingest import describe_log, open_log

F32 = 1e-6  # ULog fields are float32


@pytest.fixture(scope="module")
def dive():
    return sim(duration_s=30.0)


def _write(res, path):
    w = UlogWriter()
    w.format("vehicle_local_position", [("float", "x", 1), ("float", "y", 1), ("float", "z", 1),
                                        ("float", "vz", 1)])
    w.format("vehicle_attitude", [("float", "q", 4)])
    w.format("vehicle_angular_velocity", [("float", "xyz", 3)])
    w.format("actuator_outputs", [("uint32_t", "noutputs", 1), ("float", "output", 16)])
    w.add_info("char[14]", "sys_name", "PX4 UUV test ")
    w.add_param("int32_t", "SYS_AUTOSTART", 60002)
    w.add_param("float", "UUV_GAIN_X_P", 0.5)
    lp, att = w.subscribe("vehicle_local_position"), w.subscribe("vehicle_attitude")
    av = w.subscribe("vehicle_angular_velocity")
    out0, out1 = w.subscribe("actuator_outputs", 0), w.subscribe("actuator_outputs", 1)
    t0 = int(res.samples["depth"]["t_ns"][0])
    def us(t_ns):
        return (10_000_000 + (int(t_ns) - t0) // 1000)  # boot clock: 10 s after boot
    d, a, th = res.samples["depth"], res.samples["attitude"], res.samples["thrusters"]
    for t, z in zip(d["t_ns"], d["depth_m"]):
        w.data(lp, us(t), {"x": 0.0, "y": 0.0, "z": float(z), "vz": 0.0})
    q = quaternion_wxyz(a["roll_rad"], a["pitch_rad"], a["yaw_rad"])
    for i, t in enumerate(a["t_ns"]):
        w.data(att, us(t), {"q": q[i].tolist()})
        w.data(av, us(t), {"xyz": [0.0, float(a["pitch_rate_rad_s"][i]), 0.0]})
    pwm = 1500.0 + 10.0 * th["stern_n"]  # any monotone encoding: the preset keeps it as logged
    for i, t in enumerate(th["t_ns"]):
        w.data(out0, us(t), {"noutputs": 8, "output": [float(pwm[i])] * 8 + [0.0] * 8})
        if i % 4 == 0:
            w.data(out1, us(t), {"noutputs": 2, "output": [1000.0] * 16})
    w.log(us(t0) + 5, 6, "[commander] armed")
    w.log(us(t0 + 2 * 10**9), 3, "[uuv] leak detected")
    w.change_param(us(t0 + 3 * 10**9), "float", "UUV_GAIN_X_P", 0.8)
    return w.write(path), pwm


def test_ulog_round_trip_through_the_px4_preset(dive, tmp_path):
    p, pwm = _write(dive, tmp_path / "dive.ulg")
    res = open_log(p)
    assert res.format == "ulog" and res.preset_name == "px4-ulog"
    fr = res.frame
    d, a = dive.samples["depth"], dive.samples["attitude"]
    assert np.allclose(fr.series("depth_m")[1], d["depth_m"], atol=F32)
    assert np.allclose(fr.series("pitch_rad")[1], a["pitch_rad"], atol=F32)  # NED/FRD: + nose up
    assert np.allclose(fr.series("roll_rad")[1], a["roll_rad"], atol=F32)
    assert np.allclose(np.angle(np.exp(1j * (fr.series("yaw_rad")[1] - a["yaw_rad"]))), 0.0, atol=F32)
    assert np.allclose(fr.series("pitch_rate_rad_s")[1], a["pitch_rate_rad_s"], atol=F32)
    # instance 0 (the larger) gives the outputs, as logged; instance 1 stays a table of its own
    assert np.allclose(fr.series("thrust_m1_raw")[1], pwm, rtol=1e-6)
    t_depth = fr.series("depth_m")[0]
    assert t_depth[0] == 0.0 and t_depth[-1] == pytest.approx((d["t_ns"][-1] - d["t_ns"][0]) * 1e-9, abs=2e-6)
    assert fr.meta.extra["clock"] == "boot"
    # parameters (initial + the change, timed like the frame) and info into metadata
    params = fr.meta.extra["parameters"]
    assert params["values"]["SYS_AUTOSTART"] == 60002 and params["values"]["UUV_GAIN_X_P"] == 0.5
    ch = params["changes"]
    assert len(ch) == 1 and ch[0]["name"] == "UUV_GAIN_X_P" and ch[0]["new"] == pytest.approx(0.8)
    assert ch[0]["t_s"] == pytest.approx(3.0, abs=0.05)
    assert fr.meta.extra["ulog_info"]["sys_name"].startswith("PX4 UUV test")
    ev = fr.events
    msgs = ev[ev["kind"] == "message"]
    assert list(msgs["text"]) == ["[commander] armed", "[uuv] leak detected"]
    assert msgs["t_s"].iloc[1] == pytest.approx(2.0, abs=1e-5)


def test_ulog_instances_kept_apart_and_listed(dive, tmp_path):
    p, _ = _write(dive, tmp_path / "dive.ulg")
    info = describe_log(p)
    tabs = {t["name"]: t for t in info["tables"]}
    n = dive.samples["thrusters"]["t_ns"].size
    assert tabs["actuator_outputs[0]"]["count"] == n
    assert tabs["actuator_outputs[1]"]["count"] == (n + 3) // 4
    assert "vehicle_attitude" in tabs and "logged_messages" in tabs
    chans = {c["name"]: c for c in info["channels"]}
    assert chans["actuator_outputs[1]"]["schema"] == "actuator_outputs" and chans["actuator_outputs[1]"]["decodable"]
    assert info["parameters"]["count"] == 2


def test_truncated_ulog_keeps_the_intact_part(dive, tmp_path, capsys):
    p, _ = _write(dive, tmp_path / "whole.ulg")
    data = p.read_bytes()
    cut = tmp_path / "cut.ulg"
    cut.write_bytes(data[: int(len(data) * 0.6) + 5])
    res = open_log(cut)
    rep = res.raw_report
    assert rep.stopped_early and "truncated" in rep.stop_reason
    z = res.frame.series("depth_m")[1]
    n_all = dive.samples["depth"]["t_ns"].size
    assert 0.3 * n_all < z.size < 0.9 * n_all
    assert np.allclose(z, dive.samples["depth"]["depth_m"][: z.size], atol=F32)
    assert main(["info", str(cut), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)  # pyulog's own prints do not reach stdout
    assert out["partial"] is True


@pytest.mark.parametrize("content", [b"ULog\x01\x12\x35", b"ULog\x01\x12\x35\x01" + bytes(3)])
def test_broken_ulog_is_one_line(tmp_path, capsys, content):
    p = tmp_path / "bad.ulg"
    p.write_bytes(content)
    assert main(["ingest", str(p), "-o", str(tmp_path / "o.parquet")]) != 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "bad.ulg" in err[0]
