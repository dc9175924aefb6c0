"""Vehicle calibration on a healthy dive (mares_logs.analysis.calibrate, docs/calibration.md).

The simulated vehicle differs from the shipped file the way a real one would (buoyancy +3 N,
damping × 1.3, added mass × 0.8); the calibration sees only the log and the shipped file."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from mares_logs.analysis.calibrate import calibrate_vehicle, load_calibrate_config
from mares_logs.analysis.calibrate.data import CalibData, _windows
from mares_logs.analysis.calibrate.fit import EquationError, groups
from mares_logs.analysis.calibrate.params import apply, candidates
from mares_logs.estimation import load_analysis_config
from mares_logs.estimation.fdi_n import run_fdi_n
from mares_logs.ingest import load_input
from mares_logs.sim.ardusub.mission import builtin_rov_missions, load_rov_mission
from mares_logs.sim.ardusub.samples import generate_rov_sample
from mares_logs.sim.mission import PlantErrors
from mares_logs.vehicle import SixDofModel, load_vehicle
from mares_logs.vehicle import _kernels6 as K6

PLANT = PlantErrors(buoyancy_delta_n=3.0, damping_scale=1.3, added_mass_scale=0.8)


def _log(tmp, name: str, seed: int, plant=PLANT):
    m = replace(load_rov_mission(builtin_rov_missions()[name]), plant=plant)
    out = generate_rov_sample(m, tmp, formats=("bin",), seed=seed)
    fr = load_input(out.paths["bin"])
    return getattr(fr, "frame", fr), out.paths["bin"]


@pytest.fixture(scope="module")
def heavy_logs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("calib")
    cal, cal_path = _log(tmp, "heavy_calibration", 3)
    test, test_path = _log(tmp, "heavy_healthy", 4)
    return cal, cal_path, test, test_path


@pytest.fixture(scope="module")
def heavy_calibration(heavy_logs):
    cal, *_ = heavy_logs
    return calibrate_vehicle(cal, load_vehicle("bluerov2_heavy"), load_analysis_config())


def test_equation_error_vanishes_on_the_models_own_trajectory():
    """M Δν = ∫τ dt holds on a noise-free trajectory of the 6-DOF model at its own values and
    not at wrong ones: the residual's signs, units and coupling terms are the model's."""
    vp = load_vehicle("bluerov2_heavy")
    six = SixDofModel.from_params(vp)
    P = K6.pack(six)
    dt, n = 0.01, 3000
    t = np.arange(n) * dt
    N = len(vp.thrusters)
    rng = np.random.default_rng(1)
    period, phase = rng.uniform(3, 9, N), rng.uniform(0, 6, N)

    def f_at(tt):  # smooth, different commands per thruster [N]
        return 6 * np.sin(2 * np.pi * tt / period + phase)

    f = np.array([f_at(tt) for tt in t])
    x = np.zeros(12)
    x[2] = 3.0
    X = np.empty((n, 12))
    zero = np.zeros(6)

    def deriv(xx, tt):
        out = np.empty(12)
        K6.full_derivative(xx, f_at(tt), zero, 1.0, P, out)
        return out

    for k in range(n):  # RK4, forces at the stage times
        X[k] = x
        k1 = deriv(x, t[k])
        k2 = deriv(x + 0.5 * dt * k1, t[k] + 0.5 * dt)
        k3 = deriv(x + 0.5 * dt * k2, t[k] + 0.5 * dt)
        k4 = deriv(x + dt * k3, t[k] + dt)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    used = np.ones(n, bool)
    data = CalibData(t, X[:, :6].copy(), X[:, 6:].copy(), f, used, _windows(used, 100), (2, 3, 4, 5), "model",
                     (0.0, t[-1]))
    cfg = load_calibrate_config()
    params = candidates(vp, data.dofs, cfg)
    prob = EquationError(data, vp, params)
    nominal = [p.nominal for p in params]
    r_true = prob.residuals(nominal)
    scale = np.sqrt(np.mean((prob.dnu @ six.M.T)[:, prob.dofs] ** 2, axis=0))
    assert np.all(np.sqrt(np.mean(r_true ** 2, axis=0)) < 1e-3 * scale)
    wrong = list(nominal)
    wrong[[p.name for p in params].index("buoyancy_margin_n")] += 2.0  # N
    r_wrong = prob.residuals(wrong)
    # heave: 2 N more buoyancy pushes up (−z body) by 2 cosθ cosφ [N] (Fossen 4.6); r = MΔν − ∫τ grows by
    # its integral over each 1-s window
    cc = np.cos(X[:, 3]) * np.cos(X[:, 4])
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (cc[1:] + cc[:-1]) * dt)])
    a, b = data.windows.T
    assert np.allclose(r_wrong[:, 0] - r_true[:, 0], 2.0 * (cum[b] - cum[a]), rtol=1e-6, atol=1e-9)


def test_groups_join_roll_and_pitch_through_the_righting_arm():
    vp = load_vehicle("bluerov2_heavy")
    params = candidates(vp, (2, 3, 4, 5), load_calibrate_config())
    gs = groups(params, (2, 3, 4, 5))
    cols = sorted(tuple(c) for c, _m in gs)
    assert cols == [(0,), (1, 2), (3,)]
    rp = next(m for c, m in gs if tuple(c) == (1, 2))
    assert "r_B_z_m" in [params[k].name for k in rp]


def test_apply_adds_absent_derivatives_with_the_files_units():
    vp = load_vehicle("bluerov2_heavy")
    assert vp.damping.get("K_p") == 0.0 and "K_p_kg_m2_s" not in vp.damping.as_dict()
    params = candidates(vp, (3,), load_calibrate_config())
    values = [(-0.7 if p.name == "K_p" else p.nominal) for p in params]
    out = apply(vp, params, values)
    assert out.damping.K_p_kg_m2_s == -0.7
    assert out.damping.get("K_pp") == vp.damping.get("K_pp")


def test_calibration_recovers_the_buoyancy_and_heave_damping(heavy_calibration):
    cal = heavy_calibration
    assert cal.status == "ok" and cal.dofs == ("heave", "roll", "pitch", "yaw")
    b = cal.parameters["buoyancy_margin_n"]
    truth = load_vehicle("bluerov2_heavy").rigid_body.buoyancy_margin_n + PLANT.buoyancy_delta_n
    assert b.status == "estimated" and b.ci95[0] - 0.3 <= truth <= b.ci95[1] + 0.3
    assert b.significant  # the file's −1 N is outside the interval
    # heave damping force at 0.3 m/s: linear and quadratic are barely separable, their sum is not
    vp = load_vehicle("bluerov2_heavy")
    w = 0.3

    def force(zw, zww):
        return zw * w + zww * w * w

    got = force(cal.parameters["Z_w"].value, cal.parameters["Z_ww"].value)
    want = PLANT.damping_scale * force(vp.damping.get("Z_w"), vp.damping.get("Z_ww"))
    assert got == pytest.approx(want, rel=0.2)
    assert cal.rms_fitted["heave"] < 0.3 * cal.rms_nominal["heave"]
    # every estimate has a finite interval; what is not identifiable says so
    for e in cal.parameters.values():
        if e.status == "estimated":
            assert e.ci95 is not None and np.all(np.isfinite(e.ci95))
        elif e.status == "fixed":
            assert e.note


def test_calibrated_file_judges_another_healthy_dive_without_a_fault(heavy_logs, heavy_calibration):
    """The point of calibrating: the shipped file on this vehicle calls a healthy dive FAULT (or
    mismatch); the file fitted on a separate healthy dive does not."""
    *_, test, _ = heavy_logs
    acfg = load_analysis_config()
    shipped = run_fdi_n(test, load_vehicle("bluerov2_heavy"), acfg)
    calibrated = run_fdi_n(test, heavy_calibration.vehicle, acfg)
    assert calibrated.status == "no_fault", calibrated.verdict()
    gam = np.abs(np.median(calibrated.trace.gamma[calibrated.detection.decidable], axis=0))
    gam_shipped = np.abs(np.median(shipped.trace.gamma[shipped.detection.decidable], axis=0))
    assert np.median(gam) < 0.5 * np.median(gam_shipped)  # healthy γ closer to 0 everywhere


def test_cli_writes_a_file_fdi_uses(heavy_logs, tmp_path, capsys):
    from cli.main import main

    _, cal_path, _, test_path = heavy_logs
    out = tmp_path / "my_rov.toml"
    assert main(["diagnose", str(cal_path), "--fit-vehicle", "-o", str(out), "--cross-validate"]) == 0
    text = capsys.readouterr().out
    assert "calibrated vehicle file" in text and text.count("FDI ") == 4  # both halves, both files
    vp = load_vehicle(str(out))
    assert vp.rigid_body.buoyancy_margin_n > 0  # the simulated vehicle is 2 N positive
    assert main(["fdi", str(test_path), "--vehicle", str(out)]) == 0
    assert capsys.readouterr().out.startswith("no fault")


def test_cli_rejects_a_bad_span(heavy_logs, capsys):
    from cli.main import main

    _, cal_path, _, _ = heavy_logs
    assert main(["diagnose", str(cal_path), "--fit-vehicle", "--span", "50:10"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--span" in err[0]
    assert main(["diagnose", str(cal_path), "--span", "10:50"]) == 2  # only with --fit-vehicle


def test_real_sea_log_calibration_refuses_rather_than_absorbing_wrong_directions(real_logs, tmp_path, capsys):
    """The sea-test Heavy log states no MOT_n_DIRECTION (+1 assumed; the ingest's mixer check says
    motors 3, 4 / 6, 7 disagree). No gain can turn a motor pushing the other way into a healthy
    one: the calibration says so and writes no file; the verdict on both halves is not FAULT."""
    from cli.main import main

    out = tmp_path / "sea.toml"
    code = main(["diagnose", str(real_logs / "ardusub-sea-guided.BIN"), "--fit-vehicle", "--cross-validate",
                 "-o", str(out), "--json"])
    import json

    d = json.loads(capsys.readouterr().out)
    assert code == 1 and d["status"] == "unreliable" and not out.exists() and d["vehicle_file"] is None
    assert any(p["status"] == "bound" for k, p in d["parameters"].items() if k.startswith("gain_"))
    assert len(d["judgements"]) == 4 and all(j["verdict"] != "fault" for j in d["judgements"])
