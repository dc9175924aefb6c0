"""ArduSub logs read as they are (issue 12): per-motor forces signed by the log's own
MOT_n_DIRECTION, T200 at the logged battery voltage, depth referenced to ArduSub's own
depth, named modes / ERR / EV with failsafes, parameters in the metadata, plausibility.

Real logs (../shared/real_logs; skipped when absent) are checked against values computed
here from the raw tables, without the mapping engine; synthetic logs (RawTables built
here) carry what the real ones lack: a submerged start, a low battery, a reversed motor
without parameters, a leak failsafe.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from mares_analyze.main import main

from mares_logs.frame import assemble
from mares_logs.ingest import open_log
from mares_logs.ingest.dataflash import decode_dataflash
from mares_logs.ingest.mapping import apply_mapping, preset_by_name
from mares_logs.ingest.raw import RawLog, RawTable
from mares_logs.ingest.thrust_curves import force_n
from mares_logs.ingest.tlog import decode_tlog

# log -> (motors, motor table, field pattern, parameter table/fields, voltage (table, field, scale))
REAL = {
    "ardusub-small.tlog": (8, "SERVO_OUTPUT_RAW", "servo{}_raw", ("PARAM_VALUE", "param_id", "param_value"),
                           ("SYS_STATUS", "voltage_battery", 1e-3)),
    "ardusub-badcrc.tlog": (8, "SERVO_OUTPUT_RAW", "servo{}_raw", ("PARAM_VALUE", "param_id", "param_value"),
                            ("SYS_STATUS", "voltage_battery", 1e-3)),
    "blueos-bench.tlog": (6, "SERVO_OUTPUT_RAW", "servo{}_raw", ("PARAM_VALUE", "param_id", "param_value"),
                          None),  # battery 0.43 V: no monitor -> nominal 16 V
    "ardusub-bench.BIN": (6, "RCOU", "C{}", ("PARM", "Name", "Value"), ("BAT", "Volt", 1.0)),
    "ardusub-sea-guided.BIN": (8, "RCOU", "C{}", ("PARM", "Name", "Value"), ("BAT", "Volt", 1.0)),
}
# the non-message events each log must decode to (kind, text), in time order
EVENTS = {
    "ardusub-small.tlog": [("mode_change", "MANUAL")],
    "ardusub-badcrc.tlog": [("mode_change", "MANUAL")],
    "blueos-bench.tlog": [("mode_change", "MANUAL")],
    "ardusub-bench.BIN": [("mode_change", "MANUAL (RC_COMMAND)"), ("other", "DISARMED"),
                          ("other", "NOT_SURFACED")],
    "ardusub-sea-guided.BIN": [("mode_change", f"{m} (RC_COMMAND)") for m in
                               ("SURFTRAK", "GUIDED", "ALT_HOLD", "GUIDED", "STABILIZE", "GUIDED")],
}


def _raw(path):
    return decode_dataflash(path) if path.suffix == ".BIN" else decode_tlog(path)


def _directions(raw, ptable) -> dict[int, float]:
    """MOT_n_DIRECTION as the log recorded them (none of these logs changes them)."""
    name, nf, vf = ptable
    tab = raw.tables.get(name)
    out = {}
    if tab is None:
        return out
    for n, v in zip(tab.fields[nf], tab.fields[vf]):
        n = str(n)
        if n.startswith("MOT_") and n.endswith("_DIRECTION"):
            out[int(n[4:-10])] = float(v)
    return out


@pytest.mark.parametrize("name", sorted(REAL))
def test_real_log_per_motor_forces_and_signs(real_logs, name):
    motors, table, fmt, ptable, volt = REAL[name]
    path = real_logs / name
    raw = _raw(path)
    fr = open_log(path).frame
    dirs = _directions(raw, ptable)
    tab = raw.tables[table]
    if volt is not None:
        vt = raw.tables[volt[0]]
        v_at = np.interp(tab.t, vt.t, vt.fields[volt[1]].astype(float) * volt[2])
    else:
        v_at = np.full(tab.t.size, 16.0)
    meta = fr.meta.extra["ardusub"]
    for m in range(1, motors + 1):
        pwm = tab.fields[fmt.format(m)].astype(float)  # these logs: SERVOn_FUNCTION = Motor n
        d = dirs.get(m, 1.0)
        want = d * force_n(pwm, v_at)
        t, f = fr.series(f"thrust_m{m}_n")
        assert f.size == tab.t.size, m
        np.testing.assert_allclose(f, want, atol=1e-9, err_msg=f"motor {m}")
        np.testing.assert_array_equal(fr.series(f"thrust_m{m}_raw")[1], pwm)
        # sign: + along the motor's direction = MOT_n_DIRECTION x (PWM above the dead band)
        out = pwm[np.abs(pwm - 1500) > 40]
        assert np.all(np.sign(d * (out - 1500)) == np.sign(f[np.abs(pwm - 1500) > 40]))
        pm = meta["motors"]["per_motor"][str(m)]
        assert pm["direction"] == d and pm["direction_source"] == ("log" if m in dirs else "default")
    assert f"thrust_m{motors + 1}_n" not in fr.data
    assert "thrust_bow_n" not in fr.data


@pytest.mark.parametrize("name", sorted(REAL))
def test_real_log_depth_within_0p1_m_of_ardusubs_own(real_logs, name):
    path = real_logs / name
    raw = _raw(path)
    fr = open_log(path).frame
    t, z = fr.series("depth_m")
    t0 = fr.meta.start_time_unix_s if raw.clock == "unix" else None
    if name.endswith(".BIN"):
        b = raw.tables["BARO[1]"]
        own_t, own = b.t, -b.fields["Alt"]
        shift = float(np.min([np.nanmin(x.t) for x in raw.tables.values()]))
        own_t = own_t - (shift if t0 is None else t0)
        err = np.interp(own_t, t, z) - own
        # the BIN frames start at the earliest record; ArduSub's own depth is the depth
        assert np.max(np.abs(err)) < 0.1
        ref = fr.meta.extra["ardusub"]["depth_reference"]
        assert ref["method"].startswith("ArduSub's own depth (BARO[1].Alt)")
    elif "SCALED_PRESSURE2" in raw.tables:
        g = raw.tables["GLOBAL_POSITION_INT"]
        err = np.interp(g.t - t0, t, z) + g.fields["relative_alt"] * 1e-3
        # relative_alt is the EKF's altitude: ardusub-small.tlog's swings +-0.3 m on the
        # bench while the Bar30 reads +-1 cm; the reference agrees to a few cm
        assert abs(np.median(err)) < 0.02 and np.percentile(np.abs(err), 50) < 0.1
        ref = fr.meta.extra["ardusub"]["depth_reference"]
        assert "own depth (GLOBAL_POSITION_INT.relative_alt)" in ref["method"]
        assert abs(ref["p0_minus_stored_pa"]) < 500  # vs the log's BARO2_GND_PRESS
    else:  # blueos-bench: no depth sensor; ArduSub's own depth is all there is
        v = raw.tables["VFR_HUD"]
        np.testing.assert_allclose(np.interp(v.t - t0, t, z), -v.fields["alt"], atol=1e-6)
        ab = fr.meta.extra["ardusub"]["depth_reference"]["above_surface"]
        assert ab["flag"] and ab["min_depth_m"] == pytest.approx(-0.05)  # flagged, not hidden


@pytest.mark.parametrize("name", sorted(REAL))
def test_real_log_events_named(real_logs, name):
    ev = open_log(real_logs / name).frame.events
    got = [(k, t) for k, t in zip(ev["kind"], ev["text"]) if k != "message"]
    assert got == EVENTS[name]
    assert (ev["kind"] == "message").sum() >= 2  # STATUSTEXT / MSG kept


def test_real_logs_parameters_and_vehicle(real_logs):
    fr = open_log(real_logs / "ardusub-small.tlog").frame
    p = fr.meta.extra["parameters"]
    assert p["source"] == "PARAM_VALUE" and p["values"]["FRAME_CONFIG"] == 2.0 and p["count"] > 300
    assert fr.meta.vehicle == "bluerov2_heavy"
    assert fr.meta.extra["ardusub"]["vehicle"]["from"].startswith("FRAME_CONFIG = 2")
    assert fr.meta.extra["ardusub"]["defaults_assumed"] == []
    bench = open_log(real_logs / "ardusub-bench.BIN").frame
    assert bench.meta.vehicle == "bluerov2" and bench.meta.extra["parameters"]["count"] > 800
    sea = open_log(real_logs / "ardusub-sea-guided.BIN").frame.meta.extra
    assumed = " | ".join(sea["ardusub"]["defaults_assumed"])
    for word in ("FRAME_CONFIG absent", "MOT_n_DIRECTION absent", "SPEC_GRAV", "SERVOn_FUNCTION"):
        assert word in assumed
    # STAT_* counters change during the log: kept with their times
    assert any(c["name"] == "STAT_RUNTIME" and c["t_s"] > 0 for c in sea["parameters"]["changes"])


def test_sea_log_mixer_and_heave_checks_find_the_heavy_directions(real_logs):
    """The sea log carries no MOT_n_DIRECTION (+1 assumed). The mixer check finds that two
    verticals and two horizontals disagree with +1 (the same pattern, up to the sign the
    mixer cannot see, as ardusub-small.tlog's Heavy: MOT_1..8 = -1 -1 1 1 -1 1 1 -1), and
    the heave response picks motors 5 and 8."""
    pl = open_log(real_logs / "ardusub-sea-guided.BIN").frame.meta.extra["ardusub"]["plausibility"]
    hor, ver = pl["mixer"]
    assert set(hor["suspect_motors"]) in ({1, 2}, {3, 4}) and "reversed" in hor["result"]
    assert set(ver["suspect_motors"]) in ({5, 8}, {6, 7})
    alt = pl["vertical_force_vs_heave"]["if_reversed"]
    assert alt["motors 5, 8"]["corr_with_heave_rate"] > 0.5 > alt["motors 6, 7"]["corr_with_heave_rate"]


def test_info_params_and_json(real_logs, capsys):
    log = str(real_logs / "ardusub-bench.BIN")
    assert main(["info", log, "--params"]) == 0
    out = capsys.readouterr().out
    assert "ArduSub: vehicle bluerov2 (from FRAME_CONFIG = 1 (VECTORED))" in out
    assert "MOT_4_DIRECTION    -1" in out and "parameter changes during the log" in out
    assert "mixer check" in out and "T200 curve at battery" in out
    assert main(["info", log, "--json", "--params"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["parameters"]["values"]["MOT_4_DIRECTION"] == -1.0
    assert d["ardusub"]["vehicle"]["name"] == "bluerov2"
    assert main(["info", log, "--json"]) == 0  # without --params: no full list, the rest stays
    d = json.loads(capsys.readouterr().out)
    assert "values" not in d["parameters"] and "changes" in d["parameters"]


# -- synthetic logs ------------------------------------------------------------------------
HEAVY_DIRS = {1: -1.0, 2: -1.0, 3: 1.0, 4: 1.0, 5: -1.0, 6: 1.0, 7: 1.0, 8: -1.0}
HEAVY_FACTORS = np.array([  # roll, pitch, yaw, throttle, forward, lateral (bluerov2.md 1.2)
    [0, 0, 1, 0, -1, 1], [0, 0, -1, 0, -1, -1], [0, 0, -1, 0, 1, 1], [0, 0, 1, 0, 1, -1],
    [1, -1, 0, -1, 0, 0], [-1, -1, 0, -1, 0, 0], [1, 1, 0, -1, 0, 0], [-1, 1, 0, -1, 0, 0]], float)


def _pwm(t, dirs):
    """ArduSub mixer outputs for a smooth demand, as PWM with the given directions."""
    demand = 0.3 * np.stack([np.sin(0.3 * t), np.sin(0.5 * t + 1), np.sin(0.7 * t + 2),
                             np.sin(0.2 * t + 3), np.sin(0.4 * t), np.sin(0.6 * t + 4)], axis=1)
    out = demand @ HEAVY_FACTORS.T
    return {m: 1500.0 + 400.0 * dirs[m] * out[:, m - 1] for m in range(1, 9)}


def _table(name, t, **fields):
    return RawTable(name, np.asarray(t, float), {k: np.asarray(v) for k, v in fields.items()})


def _param_table(name, nf, vf, values: dict, t=0.0):
    return RawTable(name, np.full(len(values), t), {nf: np.array(list(values), dtype=object),
                                                    vf: np.array(list(values.values()), float)})


def _dataflash(params: dict, dirs, volt=11.0, depth0=12.0) -> tuple[RawLog, dict]:
    t = np.arange(0.0, 60.0, 0.1)
    pwm = _pwm(t, dirs)
    depth = depth0 + 0.5 * np.sin(0.1 * t)  # starts 12 m down: a submerged start
    p0 = 101_000.0
    tables = {
        "PARM": _param_table("PARM", "Name", "Value", params),
        "RCOU": _table("RCOU", t, **{f"C{m}": np.round(pwm[m]) for m in range(1, 9)},
                       C9=np.zeros(t.size)),
        "BAT": _table("BAT", t, Volt=np.full(t.size, volt)),
        "BARO[1]": _table("BARO[1]", t, Alt=-depth, Press=p0 + 9800.0 * 1.024 * depth),
        "CTUN": _table("CTUN", t, Alt=-depth + 0.003, DAlt=-depth),
        "ATT": _table("ATT", t, Pitch=np.zeros(t.size), Roll=np.zeros(t.size), Yaw=np.zeros(t.size),
                      DesPitch=np.zeros(t.size)),
        "RATE": _table("RATE", t, P=np.zeros(t.size)),
        "MODE": _table("MODE", [1.0, 20.0, 40.0], Mode=np.array([2, 9, 19]), Rsn=np.array([2, 29, 1])),
        "ERR": _table("ERR", [19.9, 30.0], Subsys=np.array([27, 27]), ECode=np.array([1, 0])),
        "EV": _table("EV", [0.5, 50.0], Id=np.array([10, 11])),
        "MSG": _table("MSG", [0.2], Message=np.array(["Leak Detected"], dtype=object)),
    }
    return RawLog(path=Path("synthetic.bin"), format="dataflash", tables=tables,
                  clock="boot"), {"t": t, "pwm": pwm, "depth": depth}


def _frame(raw, preset):
    res = apply_mapping(raw, preset_by_name(preset))
    t0 = min(float(t.t.min()) for t in raw.tables.values())
    fr, _ = assemble(res.signals, t0=0.0 if raw.clock == "boot" else t0, events=res.events)
    return fr, res.report.ardusub


def test_synthetic_dataflash_submerged_start_low_battery_to_truth():
    params = {"FRAME_CONFIG": 2.0, "BARO_SPEC_GRAV": 1.024, "MOT_PWM_MIN": 1100.0, "MOT_PWM_MAX": 1900.0,
              **{f"MOT_{m}_DIRECTION": d for m, d in HEAVY_DIRS.items()},
              **{f"SERVO{k}_FUNCTION": 32.0 + k for k in range(1, 9)}}
    raw, truth = _dataflash(params, HEAVY_DIRS, volt=11.0)
    fr, meta = _frame(raw, "ardusub-dataflash")
    np.testing.assert_allclose(fr.series("depth_m")[1], truth["depth"], atol=1e-9)  # 12 m start kept
    for m in range(1, 9):
        want = HEAVY_DIRS[m] * force_n(np.round(truth["pwm"][m]), 11.0)
        np.testing.assert_allclose(fr.series(f"thrust_m{m}_n")[1], want, atol=1e-9)
    # 11 V lies between the 10 V and 12 V curves: below the 12 V maximum
    assert np.abs(fr.series("thrust_m5_n")[1]).max() < 36.4
    assert meta["thrust_curve"]["voltage_v"]["median"] == 11.0
    assert meta["fluid"]["spec_grav"] == 1.024 and meta["fluid"]["pa_per_m"] == pytest.approx(10035.2)
    assert meta["depth_reference"]["implied_p0_pa"] == pytest.approx(101_000.0)
    assert meta["defaults_assumed"] == [] and meta["vehicle"]["name"] == "bluerov2_heavy"
    assert all(g["result"].startswith("consistent") for g in meta["plausibility"]["mixer"])
    assert meta["plausibility"]["depth_sources"][0]["median_diff_m"] == pytest.approx(0.003, abs=1e-6)
    assert not meta["depth_reference"]["above_surface"]["flag"]


def test_synthetic_dataflash_failsafes_modes_errors_named():
    raw, _ = _dataflash({"FRAME_CONFIG": 2.0}, HEAVY_DIRS)
    fr, meta = _frame(raw, "ardusub-dataflash")
    ev = fr.events
    rows = list(zip(ev["t_s"].round(1), ev["kind"], ev["text"]))
    assert (1.0, "mode_change", "ALT_HOLD (GCS_COMMAND)") in rows
    assert (20.0, "failsafe", "SURFACE (LEAK_FAILSAFE)") in rows
    assert (19.9, "failsafe", "FAILSAFE_LEAK: leak detected (ERR 27/1)") in rows
    assert (30.0, "failsafe", "FAILSAFE_LEAK: dry again (leak cleared) (ERR 27/0)") in rows
    assert (40.0, "mode_change", "MANUAL (RC_COMMAND)") in rows
    assert (0.5, "other", "ARMED") in rows and (50.0, "other", "DISARMED") in rows
    assert (0.2, "message", "Leak Detected") in rows
    assert meta["events"]["failsafe"] == 3
    modes = fr.series("mode")[1]
    assert list(modes) == ["normal", "other", "other"]


def test_synthetic_reversed_motor_without_parameters_is_reported():
    """ArduSub drove motor 5 with MOT_5_DIRECTION = -1 but the log carries no parameters:
    +1 is assumed (said so) and the mixer check reports motor 5 (or its mixer equivalent)."""
    dirs = {m: 1.0 for m in range(1, 9)} | {5: -1.0}
    raw, _ = _dataflash({}, dirs)
    del raw.tables["PARM"]
    _, meta = _frame(raw, "ardusub-dataflash")
    assert any("MOT_n_DIRECTION absent" in a for a in meta["defaults_assumed"])
    assert any("FRAME_CONFIG absent" in a for a in meta["defaults_assumed"])
    hor, ver = meta["plausibility"]["mixer"]
    assert hor["result"].startswith("consistent")
    assert ver["suspect_motors"] == [5] and "motor(s) 5 look reversed" in ver["result"]


P0 = 100_500.0  # Pa: the synthetic tlogs' surface pressure


def _tlog(with_own_depth=True, params=None, depth0=12.0):
    t = 1_700_000_000.0 + np.arange(0.0, 60.0, 0.5)
    depth = depth0 + 0.3 * np.sin(0.2 * (t - t[0]))
    p0 = P0
    pwm = _pwm(t - t[0], HEAVY_DIRS)
    tables = {
        "HEARTBEAT": _table("HEARTBEAT", t[::2], custom_mode=np.where(t[::2] - t[0] < 30, 2, 0)),
        "ATTITUDE": _table("ATTITUDE", t, pitch=np.zeros(t.size), pitchspeed=np.zeros(t.size),
                           roll=np.zeros(t.size), yaw=np.zeros(t.size)),
        "SCALED_PRESSURE2": _table("SCALED_PRESSURE2", t, press_abs=(p0 + 9800.0 * depth) / 100.0),
        "SERVO_OUTPUT_RAW": _table("SERVO_OUTPUT_RAW", t,
                                   **{f"servo{m}_raw": np.round(pwm[m]) for m in range(1, 9)}),
        "SYS_STATUS": _table("SYS_STATUS", t, voltage_battery=np.full(t.size, 14800)),
        "STATUSTEXT": _table("STATUSTEXT", t[:1], text=np.array(["Frame: VECTORED_6DOF"], dtype=object)),
    }
    if with_own_depth:
        tables["GLOBAL_POSITION_INT"] = _table("GLOBAL_POSITION_INT", t, relative_alt=np.round(-depth * 1000))
    if params:
        tables["PARAM_VALUE"] = _param_table("PARAM_VALUE", "param_id", "param_value", params, t=t[0])
    raw = RawLog(path=Path("synthetic.tlog"), format="tlog", tables=tables, clock="unix")
    return raw, depth, p0


def test_synthetic_tlog_submerged_start_no_parameters():
    """A tlog without PARAM_VALUE that starts 12 m down: the pressure reference comes from
    ArduSub's own depth (not from the first samples), and the defaults are listed."""
    raw, depth, p0 = _tlog()
    fr, meta = _frame(raw, "ardusub-tlog")
    np.testing.assert_allclose(fr.series("depth_m")[1], depth, atol=2e-3)  # relative_alt in mm
    assert meta["depth_reference"]["p0_pa"] == pytest.approx(p0, abs=10)
    assumed = " | ".join(meta["defaults_assumed"])
    for word in ("MOT_n_DIRECTION absent", "SPEC_GRAV", "SERVOn_FUNCTION absent", "MOT_PWM_MIN/MAX",
                 "FRAME_CONFIG absent"):
        assert word in assumed
    assert any("no parameters" in n for n in meta["notes"])
    assert meta["thrust_curve"]["voltage_v"]["median"] == 14.8
    np.testing.assert_allclose(fr.series("thrust_m1_n")[1],
                               force_n(raw.tables["SERVO_OUTPUT_RAW"].fields["servo1_raw"], 14.8))
    names = [x for k, x in zip(fr.events["kind"], fr.events["text"]) if k == "mode_change"]
    assert names == ["ALT_HOLD", "STABILIZE"]


def test_synthetic_tlog_reference_fallbacks_are_said():
    raw, depth, p0 = _tlog(with_own_depth=False, params={"BARO2_GND_PRESS": P0})
    fr, meta = _frame(raw, "ardusub-tlog")
    assert "stored surface pressure BARO2_GND_PRESS" in meta["depth_reference"]["method"]
    np.testing.assert_allclose(fr.series("depth_m")[1], depth, atol=1e-6)
    raw, depth, p0 = _tlog(with_own_depth=False)
    fr, meta = _frame(raw, "ardusub-tlog")
    assert meta["depth_reference"]["method"].startswith("ASSUMED: median of the first")
    assert any("surface start" in n for n in meta["notes"])
    z = fr.series("depth_m")[1]
    assert abs(np.median(z[:10])) < 0.05  # the (wrong) surface-start assumption, visible as such


def test_synthetic_tlog_above_surface_is_flagged():
    raw, depth, p0 = _tlog(with_own_depth=False, params={"BARO2_GND_PRESS": P0 + 3000.0}, depth0=0.1)
    _, meta = _frame(raw, "ardusub-tlog")
    ab = meta["depth_reference"]["above_surface"]
    assert ab["flag"] and ab["samples"] > 0 and ab["min_depth_m"] < -0.1
    assert any("above the surface" in n for n in meta["notes"])


def test_family_columns_survive_assembly():
    fr, _ = _frame(_dataflash({"FRAME_CONFIG": 2.0}, HEAVY_DIRS)[0], "ardusub-dataflash")
    cols = [c for c in fr.data.columns if c.startswith("thrust_m")]
    assert cols[:4] == ["thrust_m1_n", "thrust_m1_raw", "thrust_m2_n", "thrust_m2_raw"]
    assert isinstance(fr.data, pd.DataFrame) and len(cols) == 16
