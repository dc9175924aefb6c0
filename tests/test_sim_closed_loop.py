"""Closed loop: plant equations, controller sign, sensors (lever arm), frame layout, determinism."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _sim_helpers import small_mission

from mares_logs.control import NormalController, Observation, Reference
from mares_logs.errors import ConfigError
from mares_logs.sim import SupervisorDecision, mission_from_dict, simulate
from mares_logs.sim.plant import Plant
from mares_logs.vehicle import VerticalModel, f_full


def test_plant_step_is_rk4_of_the_vehicle_model(model):
    """The compiled 6-DOF plant, restricted to MARES's vertical plane, takes the same RK4 step
    as the vertical-plane view of the model (lag at rest at the command, no waves, no surface)."""
    from mares_logs.numerics import rk4_step

    plant = Plant(model, waves=None, surface=False)
    rng = np.random.default_rng(0)
    for _ in range(20):
        x = rng.normal(size=5) * [2, 0.3, 0.8, 0.3, 0.3] + [5, 0, 0, 0, 0]
        f = rng.normal(size=4) * 10
        f[1] = f[0]  # equal horizontal forces: no yaw moment (MARES's controllers share surge equally)
        s = list(x) + list(f)
        out = plant.step(0.0, s, 0.02, tuple(f), (1.0, 0.0, 1.0, 0.0))
        ref = rk4_step(f_full, 0.0, x, 0.02, f, model)
        np.testing.assert_allclose(out[:5], ref, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(out[5:], f, atol=1e-12)  # at the command: lag at rest


def test_healthy_dive_tracks_its_reference():
    res = simulate(small_mission())
    tr = res.truth
    assert res.depth_rms_error_m(after_s=25.0) < 0.03
    assert abs(tr["z"].iloc[-1] - 2.5) < 0.05
    assert np.abs(tr["theta"]).max() < math.radians(3)


class _FlippedVertical(NormalController):
    """The controller with the sign of its vertical forces flipped (the bug the bound catches)."""

    def command(self, t, obs, ref):
        f = super().command(t, obs, ref)
        f[2:] *= -1
        return f


def test_a_flipped_controller_sign_fails_the_tracking_bound(vehicle):
    m = small_mission()
    res = simulate(m, controller=_FlippedVertical(VerticalModel.from_params(vehicle)))
    assert res.depth_rms_error_m(after_s=25.0) > 0.3  # the bound of the test above would fail


def test_depth_reading_has_the_nose_lever_arm_and_offset():
    m = small_mission(sensors={"depth_sigma_m": 0.0, "depth_offset_m": 0.25, "depth_x_m": 0.7,
                               "pitch_sigma_rad": 0.0},
                      reference={"t_s": [0.0, 10.0], "depth_m": [1.0, 1.5], "pitch_rad": [0.0, 0.15]})
    res = simulate(m)
    t, y = res.frame.series("depth_m")
    tr = res.truth.set_index(np.round(res.truth["t_s"], 6))
    z = tr.loc[np.round(t, 6), "z"].to_numpy()
    th = tr.loc[np.round(t, 6), "theta"].to_numpy()
    np.testing.assert_allclose(y, z - 0.7 * np.sin(th) + 0.25, atol=6e-5)  # 1e-4 m quantum
    assert np.abs(th[t > 15]).min() > 0.1  # pitched: the lever-arm term is really exercised


def test_frame_is_multi_rate_and_never_filled():
    res = simulate(small_mission(duration_s=10.0))
    fr = res.frame
    assert fr.native_rate_hz("depth_m") == pytest.approx(10.0)
    assert fr.native_rate_hz("pitch_rad") == pytest.approx(50.0)
    assert fr.native_rate_hz("thrust_bow_n") == pytest.approx(50.0)
    assert fr.data["depth_m"].notna().sum() == 101
    assert fr.data["pitch_rad"].notna().sum() == 501
    assert set(fr.series("mode")[1]) == {"normal"}
    assert fr.meta.start_time_unix_s == pytest.approx(1767225600.0)
    assert set(fr.series("surge_source")[1]) == {"estimated"}


def test_same_seed_same_frame_other_seed_other_noise():
    m = small_mission(duration_s=5.0)
    a, b = simulate(m), simulate(m)
    c = simulate(m.with_seed(99))
    assert a.frame.data.equals(b.frame.data)
    assert a.truth.equals(b.truth)
    assert not np.array_equal(a.frame.series("depth_m")[1], c.frame.series("depth_m")[1])


class _BowOnly:
    mode = "bow_only"

    def reset(self):
        pass

    def command(self, t, obs: Observation, ref: Reference):
        return np.array([0.0, 0.0, 0.0, 2.0])


class _SwitchAt:
    def __init__(self, t_switch):
        self.t_switch, self.seen = t_switch, []

    def step(self, inp):
        self.seen.append(inp)
        if inp.t_s >= self.t_switch and inp.mode == "normal":
            return SupervisorDecision(controller=_BowOnly(), surge_ref_mps=0.5, message="switching")
        return None


def test_supervisor_switches_controller_and_surge_and_logs_it():
    sup = _SwitchAt(4.0)
    res = simulate(small_mission(duration_s=6.0), supervisor=sup)
    ev = res.frame.events
    mc = ev[ev["kind"] == "mode_change"]
    assert list(mc["text"]) == ["normal", "bow_only"] and mc["t_s"].tolist() == pytest.approx([0.0, 4.0])
    assert "switching" in set(ev["text"])
    t, mode = res.frame.series("mode")
    assert mode[t < 4.0].tolist() == ["normal"] * int((t < 4.0).sum())
    assert "bow_only" in mode[t >= 4.0]
    t_th, bow = res.frame.series("thrust_bow_n")
    assert np.all(bow[t_th >= 4.0] == 2.0)
    t_r, u_ref = res.frame.series("surge_ref_mps")
    assert np.all(u_ref[t_r >= 4.0] == 0.5) and np.all(u_ref[t_r < 4.0] == 0.0)
    # the supervisor saw new depth samples at 10 Hz and the previous command
    assert sum(s.depth is not None for s in sup.seen) == 61
    assert len(sup.seen) == 301


def test_mission_errors_are_one_line_config_errors():
    with pytest.raises(ConfigError, match="unknown key"):
        mission_from_dict({"name": "x", "duration_s": 1.0, "reference": {"t_s": [0.0], "depth_m": [1.0]},
                           "typo": 1})
    with pytest.raises(ConfigError, match="gamma"):
        small_mission(faults=[{"thruster": "bow", "kind": "loss", "onset_s": 1.0, "gamma": 1.5}])
    with pytest.raises(ConfigError, match="whole number"):
        simulate(small_mission(duration_s=1.0, sensors={"depth_rate_hz": 7.0}))


def test_nominal_terms_match_the_vehicle_model(model):
    from mares_logs.control.nominal import NominalTerms
    from mares_logs.vehicle import generalized_force

    nom = NominalTerms(model)
    rng = np.random.default_rng(1)
    for _ in range(20):
        u, w, q, th = rng.normal(size=4) * [0.8, 0.3, 0.3, 0.3]
        ref = generalized_force(np.array([u, w, q]), th, np.zeros(4), model)
        np.testing.assert_allclose(nom.r(u, w, q, th), ref, rtol=1e-12, atol=1e-12)


def test_failsafe_aborts_when_a_reversed_thruster_flips_the_vehicle():
    res = simulate(small_mission(duration_s=20.0, faults=[{"thruster": "bow", "kind": "reversed",
                                                           "onset_s": 5.0, "gamma": 2.0}]))
    ev = res.frame.events
    abort = ev[ev["text"].str.startswith("abort")]
    assert len(abort) == 1 and abort["t_s"].iloc[0] > 5.0
    t_ab = abort["t_s"].iloc[0]
    t, stern = res.frame.series("thrust_stern_n")
    assert np.all(stern[t >= t_ab] == 0.0) and np.any(stern[t < t_ab] != 0.0)
    assert res.frame.series("mode")[1][-1] == "other"


def test_mission_vehicle_path_is_relative_to_the_mission_file(tmp_path):
    from mares_logs import config
    from mares_logs.sim import load_mission

    text = config.packaged_data("vehicle_mares.toml").read_text(encoding="utf-8")
    (tmp_path / "veh.toml").write_text(text.replace('name = "MARES', 'name = "Other MARES', 1),
                                       encoding="utf-8")
    (tmp_path / "m.toml").write_text('name = "m"\nduration_s = 1.0\nvehicle = "veh.toml"\n'
                                     '[reference]\nt_s = [0.0]\ndepth_m = [1.0]\n', encoding="utf-8")
    res = simulate(load_mission(tmp_path / "m.toml"))
    assert res.vehicle.name.startswith("Other MARES")
