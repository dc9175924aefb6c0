"""ArduSub-style tlog / DataFlash of simulated ROVs read back with pymavlink (and, once the
ArduSub ingest of issue 12 is merged, with the project's own ingest)."""

from __future__ import annotations

import collections
import json
from dataclasses import replace

import numpy as np
import pytest

from mares_logs.sim.ardusub.loop import simulate_rov
from mares_logs.sim.ardusub.mission import builtin_rov_missions, load_rov_mission
from mares_logs.sim.writers.ardusub_logs import write_rov_logs


def _run(name, duration_s=30.0):
    m = replace(load_rov_mission(builtin_rov_missions()[name]), duration_s=duration_s)
    return simulate_rov(m)


@pytest.fixture(scope="module", params=["heavy_healthy", "rov2_healthy"])
def written(request, tmp_path_factory):
    res = _run(request.param)
    return res, write_rov_logs(res, tmp_path_factory.mktemp(request.param))


def read_all(path):
    from pymavlink import mavutil

    c = mavutil.mavlink_connection(str(path), dialect="ardupilotmega")
    msgs = collections.defaultdict(list)
    while (m := c.recv_match()) is not None:
        msgs[m.get_type()].append(m)
    return msgs


def test_pymavlink_reads_both_logs_without_errors(written):
    _, paths = written
    for fmt in ("tlog", "bin"):
        msgs = read_all(paths[fmt])
        assert "BAD_DATA" not in msgs, fmt
        assert sum(len(v) for v in msgs.values()) > 1000


def test_tlog_per_motor_pwm_equals_the_simulated_commands(written):
    res, paths = written
    msgs = read_all(paths["tlog"])
    sv = msgs["SERVO_OUTPUT_RAW"]
    pwm = np.array([[getattr(m, f"servo{n}_raw") for n in range(1, res.frame_spec.n_motors + 1)] for m in sv])
    np.testing.assert_array_equal(pwm, res.samples["servo"]["pwm_us"])
    every = round(1 / (res.mission.sensors.servo_rate_hz * res.mission.control_dt_s))
    np.testing.assert_array_equal(pwm, res.truth["pwm"][::every])


def test_tlog_carries_frame_params_heartbeat_and_banner(written):
    res, paths = written
    msgs = read_all(paths["tlog"])
    params = {m.param_id: m.param_value for m in msgs["PARAM_VALUE"]}
    n = res.frame_spec.n_motors
    assert params["FRAME_CONFIG"] == res.frame_spec.config
    dirs = [params[f"MOT_{i}_DIRECTION"] for i in range(1, n + 1)]
    assert dirs == list(res.motors.direction) and set(dirs) == {-1.0, 1.0}
    assert [params[f"SERVO{i}_FUNCTION"] for i in range(1, n + 1)] == [32.0 + i for i in range(1, n + 1)]
    assert {"MOT_PWM_MIN", "MOT_PWM_MAX", "BARO_SPEC_GRAV", "BARO2_GND_PRESS"} <= set(params)
    hb = msgs["HEARTBEAT"]
    assert {m.type for m in hb} == {12} and hb[0].custom_mode == 2 and hb[0].base_mode & 128
    assert not hb[-1].base_mode & 128  # disarmed at the end
    texts = [m.text for m in msgs["STATUSTEXT"]]
    assert res.frame_spec.banner in texts
    volts = np.array([m.voltage_battery for m in msgs["SYS_STATUS"]]) / 1000
    np.testing.assert_allclose(volts, res.samples["status"]["volt_v"], atol=1e-3)


def test_dataflash_rcou_bat_baro_and_parm(written):
    res, paths = written
    msgs = read_all(paths["bin"])
    n = res.frame_spec.n_motors
    pwm = np.array([[getattr(m, f"C{i}") for i in range(1, n + 1)] for m in msgs["RCOU"]])
    np.testing.assert_array_equal(pwm, res.samples["servo"]["pwm_us"])
    parm = {m.Name: m.Value for m in msgs["PARM"]}
    assert parm["FRAME_CONFIG"] == res.frame_spec.config
    assert [parm[f"MOT_{i}_DIRECTION"] for i in range(1, n + 1)] == list(res.motors.direction)
    baro1 = [m for m in msgs["BARO"] if m.I == 1]
    np.testing.assert_allclose([-m.Alt for m in baro1], res.samples["depth"]["depth_m"], atol=1e-5)
    np.testing.assert_allclose([m.Volt for m in msgs["BAT"]], res.samples["status"]["volt_v"], atol=1e-4)
    assert [m.Message for m in msgs["MSG"]][:2] == [res.mission.ardusub.firmware, res.frame_spec.banner]
    assert msgs["MODE"][0].Mode == 2 and [m.Id for m in msgs["EV"]][0] == 10
    assert len(msgs["CTUN"]) == len(msgs["BAT"])


def test_truth_mcap_holds_faults_directions_and_forces(written):
    from mcap.reader import make_reader

    res, paths = written
    with open(paths["truth"], "rb") as fh:
        r = make_reader(fh)
        md = {m.name: m.metadata for m in r.iter_metadata()}
        forces = [json.loads(msg.data)["f_cmd_n"] for _, ch, msg in r.iter_messages()
                  if ch.topic == "/truth/thrusters"]
    gt = json.loads(md["mares.truth"]["json"])
    assert gt["mot_direction_logged"] == list(res.motors.direction)
    assert gt["mot_direction_true"] == list(res.direction_true)
    assert len(forces) == res.samples["servo"]["t_ns"].size and len(forces[0]) == res.frame_spec.n_motors


def _ingest_or_skip(path, vehicle):
    """The project's own ArduSub ingest (issue 12); a failure is a failure, not a skip."""
    from mares_logs.ingest.api import open_log

    frame = open_log(path, vehicle=vehicle).frame
    assert "thrust_m1_n" in frame.data.columns
    return frame


def _ingested_minus_truth(frame, res, i):
    f_log = frame.data[f"thrust_{res.motor_names[i]}_n"].to_numpy()
    t_log = frame.data["t_s"].to_numpy()
    ok = np.isfinite(f_log)
    return f_log[ok], np.interp(t_log[ok], res.truth["t_s"], res.truth["f_cmd"][:, i])


@pytest.mark.parametrize("fmt", ["tlog", "bin"])
def test_project_ingest_gives_per_motor_forces_equal_to_the_commands(written, fmt):
    """The ArduSub ingest of issue 12 (frame columns thrust_m1_n ...) gives back the commands."""
    res, paths = written
    frame = _ingest_or_skip(paths[fmt], res.vehicle)
    for i in range(res.frame_spec.n_motors):
        f_log, f_sim = _ingested_minus_truth(frame, res, i)
        # same T200 curve; the ingest uses the logged (10 Hz) battery voltage, the simulator the step's
        np.testing.assert_allclose(f_log, f_sim, atol=0.05, err_msg=res.motor_names[i])


def test_project_ingest_of_a_misset_direction_shows_the_intended_not_the_true_force(tmp_path):
    """The log's MOT_8_DIRECTION is wrong for the wiring: read with the log's parameters, motor m8's
    force is the one the autopilot intended, the opposite of what the thruster really gave."""
    m = replace(load_rov_mission(builtin_rov_missions()["heavy_misset_direction_m8"]), duration_s=20.0)
    res = simulate_rov(m)
    frame = _ingest_or_skip(write_rov_logs(res, tmp_path, formats=("bin",))["bin"], res.vehicle)
    f_log, f_sim = _ingested_minus_truth(frame, res, 7)
    big = np.abs(f_sim) > 2.0
    assert big.sum() > 20 and np.all(np.sign(f_log[big]) == -np.sign(f_sim[big]))


def test_submerged_start_logs_depth_relative_to_the_stored_surface_reference(tmp_path):
    m = load_rov_mission(builtin_rov_missions()["rov2_submerged_start"])
    m = replace(m, duration_s=10.0)
    res = simulate_rov(m)
    msgs = read_all(write_rov_logs(res, tmp_path, formats=("tlog",))["tlog"])
    rel = np.array([g.relative_alt for g in msgs["GLOBAL_POSITION_INT"]]) / 1000.0
    a = m.ardusub
    offset = (a.surface_pressure_pa - a.ground_pressure_pa) / 9800.0
    true0 = res.truth["sensor_depth_m"][0]
    assert rel[0] < -11.0  # not zero: the log starts at 12 m, referenced to the stored surface
    assert abs(-rel[0] - (true0 * 1000 * 9.81 / 9800 + offset)) < 0.05


def test_committed_rov_samples_open_with_pymavlink_and_carry_their_truth(repo):
    from mcap.reader import make_reader

    from mares_logs.sim.samples import ROV_SAMPLE_NAMES

    expected = {"rov2_healthy": [], "heavy_dead_m7": [("m7", "dead", 45.0)]}
    for name in ROV_SAMPLE_NAMES:
        for ext, must in ((".tlog", {"HEARTBEAT", "SERVO_OUTPUT_RAW", "PARAM_VALUE", "SCALED_PRESSURE2"}),
                          (".bin", {"RCOU", "PARM", "BARO", "BAT", "CTUN", "MODE", "EV"})):
            msgs = read_all(repo / "sample_logs" / f"{name}{ext}")
            assert "BAD_DATA" not in msgs and must <= set(msgs), (name, ext)
        with open(repo / "sample_logs" / f"{name}.truth.mcap", "rb") as fh:
            md = {m.name: m.metadata for m in make_reader(fh).iter_metadata()}
        gt = json.loads(md["mares.truth"]["json"])
        assert [(f["thruster"], f["kind"], f["onset_s"]) for f in gt["faults"]] == expected[name]


def test_sample_cli_writes_rov_logs_and_a_user_mission_file_is_recognised(tmp_path, capsys):
    from mares_analyze.main import main

    src = builtin_rov_missions()["rov2_submerged_start"].read_text().replace("duration_s = 90.0", "duration_s = 15.0")
    mission = tmp_path / "mine.toml"
    mission.write_text(src)
    assert main(["sample", str(mission), "-o", str(tmp_path / "out"), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["mission"] == "rov2_submerged_start" and s["vehicle"].startswith("BlueROV2")
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == [
        "rov2_submerged_start.bin", "rov2_submerged_start.tlog", "rov2_submerged_start.truth.mcap"]
    assert main(["sample", "heavy_healthy", "-o", str(tmp_path / "x"), "--formats", "mcap"]) == 2
    assert "unknown format" in capsys.readouterr().err


@pytest.mark.parametrize("fmt", ["tlog", "bin"])
def test_submerged_start_is_ingested_to_the_truth(tmp_path, fmt):
    """A log that starts at 12 m: the ingest takes the pressure reference from ArduSub's own
    depth, so the frame's depth is the true sensor depth (plus the stored reference's own
    error, which ArduSub's depth has too), not depth minus its first sample."""
    m = replace(load_rov_mission(builtin_rov_missions()["rov2_submerged_start"]), duration_s=20.0)
    res = simulate_rov(m)
    frame = _ingest_or_skip(write_rov_logs(res, tmp_path, formats=(fmt,))[fmt], res.vehicle)
    d = frame.data
    ok = d["depth_m"].notna().to_numpy()
    t, z = d["t_s"].to_numpy()[ok], d["depth_m"].to_numpy()[ok]
    a = m.ardusub
    offset = (a.surface_pressure_pa - a.ground_pressure_pa) / 9800.0  # ArduSub's stored-reference error
    truth = np.interp(t, res.truth["t_s"], res.truth["sensor_depth_m"])
    assert z[0] > 11.0
    assert np.median(np.abs(z - (truth * 9.81 / 9.8 + offset))) < 0.1


def test_low_battery_forces_follow_the_logged_voltage(tmp_path):
    """Battery sagging under load: per-motor forces from the T200 curve at the logged voltage
    equal the simulated ones within what 10 Hz voltage samples allow."""
    m = replace(load_rov_mission(builtin_rov_missions()["heavy_low_battery"]), duration_s=60.0)
    res = simulate_rov(m)
    frame = _ingest_or_skip(write_rov_logs(res, tmp_path, formats=("bin",))["bin"], res.vehicle)
    volts = frame.meta.extra["ardusub"]["thrust_curve"]
    assert volts  # the curve and voltage used are recorded
    for i in range(res.frame_spec.n_motors):
        f_log, f_sim = _ingested_minus_truth(frame, res, i)
        assert np.median(np.abs(f_log - f_sim)) < 0.05 and np.abs(f_log - f_sim).max() < 1.0, res.motor_names[i]
