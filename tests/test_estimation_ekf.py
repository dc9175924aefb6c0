"""The augmented EKF: consistency, γ behaviour, multi-rate handling, P, API agreement."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from _fdi_helpers import sim

from mares_logs.errors import MissingChannelError
from mares_logs.estimation import (
    AugmentedEKF,
    EkfConfig,
    is_spd,
    load_analysis_config,
    load_trace,
    nis_summary,
    run_ekf,
    trace_nis_summary,
)
from mares_logs.frame import Frame
from mares_logs.vehicle import VerticalModel


@pytest.fixture(scope="module")
def healthy(vehicle):
    s = sim()
    return s, run_ekf(s.frame, vehicle, load_analysis_config())


def test_nis_matches_dof_on_healthy_data(healthy):
    _, tr = healthy
    n = trace_nis_summary(tr, probability=0.999)
    assert n.dof_total > 4000
    assert n.lower <= n.ratio <= n.upper, n.to_dict()
    for name, v in n.per_measurement.items():
        assert 0.85 < v < 1.15, (name, v)


def test_gamma_stays_near_zero_when_healthy(healthy):
    _, tr = healthy
    late = tr.t > 10.0
    g, sd = tr.gamma[late], np.sqrt(tr.p_gamma[late][:, [0, 1], [0, 1]])
    assert np.median(np.abs(g)) < 0.2
    covered = np.abs(g) <= 1.96 * sd
    assert covered.mean() > 0.9


@pytest.mark.parametrize("thruster", ["stern", "bow"])
def test_dead_thruster_drives_its_gamma_to_one(vehicle, thruster):
    s = sim(fault=(thruster, "dead", 20.0))
    tr = run_ekf(s.frame, vehicle, load_analysis_config())
    i, j = (0, 1) if thruster == "stern" else (1, 0)
    win = (tr.t > 25.0) & (tr.t < 30.0)
    assert 0.7 < np.median(tr.gamma[win, i]) < 1.3
    assert abs(np.median(tr.gamma[win, j])) < 0.3


def test_reversed_thruster_gives_gamma_above_one(vehicle):
    s = sim(duration_s=30.0, fault=("bow", "reversed", 20.0, 2.0))
    tr = run_ekf(s.frame, vehicle, load_analysis_config())
    win = (tr.t > 21.0) & (tr.t < 23.0)
    assert np.median(tr.gamma[win, 1]) > 1.2
    assert abs(np.median(tr.gamma[win, 0])) < 0.5


def test_flipped_thruster_moment_sign_breaks_consistency(vehicle, model, healthy):
    s, good = healthy
    B = np.array(model.six.B)
    B[4, list(model.order[2:])] *= -1  # vertical thrusters' pitch moment with the wrong sign
    B.setflags(write=False)
    wrong = replace(model, six=replace(model.six, B=B))
    tr = run_ekf(s.frame, vehicle, load_analysis_config(), model=wrong)
    n, ok = trace_nis_summary(tr, probability=0.999), trace_nis_summary(good, probability=0.999)
    assert ok.consistent
    # the filter tries to explain the wrong moment with γ (both ≈ 2, "reversed"), which
    # then gets the heave wrong: the depth innovations blow up
    assert not n.consistent and n.ratio > n.upper, n.to_dict()
    assert n.per_measurement["depth_m"] > 2.0


def test_covariance_stays_spd_and_incremental_equals_offline(vehicle, healthy):
    s, tr = healthy
    df = s.frame.data
    k0 = int(tr.counts["rows_skipped_before_start"])
    ekf = AugmentedEKF(vehicle, load_analysis_config().ekf)
    ekf.x, ekf.P = tr.x[0].copy(), np.diag(tr.p_diag[0])
    ekf.lag = ekf.thruster_vector([df["thrust_stern_n"].ffill()[k0], df["thrust_bow_n"].ffill()[k0]])
    cs, cb = df["thrust_stern_n"].ffill().to_numpy(), df["thrust_bow_n"].ffill().to_numpy()
    u = df["surge_mps"].ffill().fillna(0).to_numpy()
    t = df["t_s"].to_numpy()
    cols = ["depth_m", "pitch_rad", "pitch_rate_rad_s"]
    for k in range(k0 + 1, k0 + 1500):
        ekf.predict(t[k] - t[k - 1], (cs[k - 1], cb[k - 1]), u[k - 1])
        ekf.update(t[k], {c: df[c].iat[k] for c in cols if not np.isnan(df[c].iat[k])})
        if k % 100 == 0:
            assert is_spd(ekf.P)
        np.testing.assert_allclose(ekf.x, tr.x[k - k0], rtol=0, atol=1e-10)
    assert np.all(tr.p_diag > 0)
    det = tr.p_gamma[:, 0, 0] * tr.p_gamma[:, 1, 1] - tr.p_gamma[:, 0, 1] ** 2
    assert np.all(det > 0)


def test_updates_only_where_a_measurement_is_present(vehicle, healthy):
    s, tr = healthy
    df = s.frame.data.iloc[int(tr.counts["rows_skipped_before_start"]):]
    present = df[["depth_m", "pitch_rad", "pitch_rate_rad_s"]].notna().to_numpy().copy()
    present[0] = False  # the initial row made x0, no update
    np.testing.assert_array_equal(~np.isnan(tr.innovation[:, :3]), present)
    np.testing.assert_array_equal(tr.nis_dof, present.sum(axis=1))
    assert tr.counts["updates_depth_m"] == present[:, 0].sum()
    # depth at 10 Hz, AHRS at 50 Hz: 4 of 5 AHRS steps have no depth update
    assert 0.15 < present[:, 0].mean() < 0.25


def test_missing_channels_is_a_one_line_error(vehicle, healthy):
    s, _ = healthy
    fr = Frame(s.frame.data.drop(columns=["thrust_bow_n", "pitch_rate_rad_s"]), s.frame.events,
               s.frame.meta).with_meta(source_path="dive42.mcap")
    with pytest.raises(MissingChannelError) as exc:
        run_ekf(fr, vehicle)
    msg = str(exc.value)
    assert "dive42.mcap" in msg and "thrust_bow_n" in msg and "pitch_rate_rad_s" in msg and "\n" not in msg


def test_surge_fallback_is_reported(vehicle, healthy):
    s, _ = healthy
    fr = Frame(s.frame.data.drop(columns=["surge_mps"]), s.frame.events, s.frame.meta)
    tr = run_ekf(fr, vehicle)
    assert tr.surge_source == "surge_ref_mps"
    assert any("surge_ref_mps" in w for w in tr.warnings)
    fr2 = Frame(s.frame.data.drop(columns=["surge_mps", "surge_ref_mps"]), s.frame.events, s.frame.meta)
    tr2 = run_ekf(fr2, vehicle)
    assert tr2.surge_source == "zero" and np.all(tr2.surge_mps == 0)


def test_depth_measurement_model_uses_the_lever_arm(vehicle):
    for x_s in (0.7, 0.3):
        ekf = AugmentedEKF(vehicle, EkfConfig(depth_lever_arm_m=x_s))
        ekf.reset(z=2.0, theta=0.2)
        r = ekf.update(0.0, {"depth_m": 1.9})
        # innovation y − h(s⁻) with h = z − x_s sin θ
        assert r.innovation[0] == pytest.approx(1.9 - (2.0 - x_s * np.sin(0.2)), abs=1e-12)
        assert r.dof == 1 and np.isnan(r.innovation[1:]).all()
    assert AugmentedEKF(vehicle).x_s == vehicle.sensors.depth_x_m


def test_trace_parquet_roundtrip(tmp_path, healthy):
    _, tr = healthy
    p = tr.save(tmp_path / "trace.parquet")
    back = load_trace(p)
    np.testing.assert_array_equal(back.x, tr.x)
    np.testing.assert_array_equal(back.p_gamma, tr.p_gamma)
    np.testing.assert_array_equal(back.nis_dof, tr.nis_dof)
    assert back.config_hash == tr.config_hash and back.state_names == tr.state_names
    assert {"innov_depth_m", "innov_var_pitch_rad", "nis", "var_gamma_bow"} <= set(tr.to_frame().columns)


def test_bias_states_are_optional(vehicle, healthy):
    s, _ = healthy
    tr = run_ekf(s.frame, vehicle, EkfConfig(use_bias_states=False))
    assert tr.x.shape[1] == 6 and "bias_heave_n" not in tr.state_names


def test_nis_summary_bounds():
    rng = np.random.default_rng(0)
    nis = rng.chisquare(3, size=5000)
    s = nis_summary(nis, np.full(5000, 3))
    assert s.consistent and abs(s.ratio - 1) < 0.03
    assert not nis_summary(2 * nis, np.full(5000, 3)).consistent


def test_model_override_is_used(vehicle, model):
    heavy = replace(model, six=replace(model.six, B_n=model.six.B_n - 20.0))
    a, b = AugmentedEKF(vehicle), AugmentedEKF(vehicle, model=heavy)
    for e in (a, b):
        e.reset(z=2.0)
        e.predict(1.0, (0.0, 0.0), 0.0)
    assert b.x[0] > a.x[0] + 0.05  # 20 N less buoyancy sinks faster
    assert isinstance(heavy, VerticalModel)
