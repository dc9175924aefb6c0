"""Plausibility of the ArduSub real logs as decoded: units and signs of depth, pitch, pitch
rate and thrusters (the physics must agree across independent channels)."""

from __future__ import annotations

import numpy as np
import pytest

from mares_logs.ingest.dataflash import decode_dataflash
from mares_logs.ingest.tlog import decode_tlog

RHO_FRESH = 997.0
G = 9.80665


def _depth_from_pressure(tab, rho=RHO_FRESH, n0=10):
    p = tab.fields["press_abs"] * 100.0  # hPa -> Pa
    return (p - np.median(p[:n0])) / (rho * G)  # + down


def test_tlog_depth_pressure_agrees_with_relative_alt(real_logs):
    raw = decode_tlog(real_logs / "ardusub-badcrc.tlog")
    z = _depth_from_pressure(raw.tables["SCALED_PRESSURE2"])
    g = raw.tables["GLOBAL_POSITION_INT"]
    z_ekf = -g.fields["relative_alt"] * 1e-3  # mm, + up -> m, + down
    zi = np.interp(g.t, raw.tables["SCALED_PRESSURE2"].t, z)
    err = np.abs(zi - z_ekf)
    assert np.percentile(err, 95) < 0.03 and err.max() < 0.05  # within a few centimetres


def test_tlog_depth_bench_log_within_ekf_noise(real_logs):
    # ardusub-small is a bench log: relative_alt is the EKF's estimate, wandering +-0.3 m in
    # air while the Bar30 reads a near-constant pressure; agreement is only within that noise.
    raw = decode_tlog(real_logs / "ardusub-small.tlog")
    sp = raw.tables["SCALED_PRESSURE2"]
    z = _depth_from_pressure(sp)
    assert np.all(np.abs(z) < 0.05)  # the sensor saw < 5 cm of water column change
    g = raw.tables["GLOBAL_POSITION_INT"]
    err = np.interp(g.t, sp.t, z) + g.fields["relative_alt"] * 1e-3
    assert abs(np.median(err)) < 0.1 and np.percentile(np.abs(err), 95) < 0.35


@pytest.mark.parametrize("name", ["ardusub-small.tlog", "ardusub-badcrc.tlog"])
def test_tlog_pitch_rate_is_derivative_of_pitch(real_logs, name):
    a = decode_tlog(real_logs / name).tables["ATTITUDE"]
    t = a.fields["time_boot_ms"] * 1e-3  # the autopilot's clock (the tlog stamps jitter)
    t, idx = np.unique(t, return_index=True)
    pitch, q = a.fields["pitch"][idx], a.fields["pitchspeed"][idx]
    dpitch = np.gradient(pitch, t)
    assert np.corrcoef(dpitch, q)[0, 1] > 0.99
    assert np.sqrt(np.mean((dpitch - q) ** 2)) < 0.2 * np.sqrt(np.mean(q ** 2))


def test_tlog_thrusters_pwm_in_range_and_unused_zero(real_logs, vehicle):
    s = decode_tlog(real_logs / "ardusub-small.tlog").tables["SERVO_OUTPUT_RAW"]
    for i in range(1, 9):  # 8-thruster frame: 1100..1900 µs around 1500 neutral
        v = s.fields[f"servo{i}_raw"]
        assert 1100 <= v.min() and v.max() <= 1900
    for i in (9, 10):  # unused outputs read 0 (11+ drive lights and the camera mount here)
        assert s.fields[f"servo{i}_raw"].max() == 0
    f = vehicle.thrust_curve.force(s.fields["servo5_raw"].astype(float))
    lim = vehicle.vertical_pair.vertical_limit_n
    assert np.all(np.abs(f) <= lim)
    # + force (pushes down) exactly where the pulse is above neutral + dead band
    assert np.all((f > 0) == (s.fields["servo5_raw"] > 1525))


def test_dataflash_depth_baro_agrees_with_ctun_and_signs(real_logs):
    raw = decode_dataflash(real_logs / "ardusub-sea-guided.BIN")
    b, c = raw.tables["BARO[1]"], raw.tables["CTUN"]
    z_baro = -b.fields["Alt"]
    z_ctun = -c.fields["Alt"]
    assert 12.0 < z_baro.min() and z_baro.max() < 14.0  # + down, 12-14 m deep
    err = np.abs(np.interp(c.t, b.t, z_baro) - z_ctun)
    assert np.percentile(err, 95) < 0.03
    # the pressure agrees with the depth (sea water, sensor absolute)
    press = b.fields["Press"]
    assert np.corrcoef(press, z_baro)[0, 1] > 0.99


def test_dataflash_pitch_rate_is_derivative_of_pitch(real_logs):
    raw = decode_dataflash(real_logs / "ardusub-sea-guided.BIN")
    att, rate = raw.tables["ATT"], raw.tables["RATE"]
    pitch = np.deg2rad(att.fields["Pitch"])
    q = np.interp(att.t, rate.t, np.deg2rad(rate.fields["P"]))
    assert np.corrcoef(np.gradient(pitch, att.t), q)[0, 1] > 0.95
    rc = raw.tables["RCOU"]
    for ch in ("C5", "C6", "C7", "C8"):  # the four vertical thrusters of the Heavy frame
        assert 1100 <= rc.fields[ch].min() and rc.fields[ch].max() <= 1900
