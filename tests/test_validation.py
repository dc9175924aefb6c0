"""Issue 17 item 9: impossible values are refused (configuration: with the key named) or
dropped and counted (signals), never used."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from mares_logs import config
from mares_logs.errors import ConfigError
from mares_logs.ingest.mapping import apply_mapping, load_mapping, mapping_from_dict
from mares_logs.ingest.raw import RawLog, RawTable

REPO = Path(__file__).resolve().parents[1]
DATA = REPO / "mares_logs" / "data"


def _sub(text: str, key: str, value: str) -> str:
    new, n = re.subn(rf"(?m)^(\s*{re.escape(key)}\s*=\s*)[^#\n]*", rf"\g<1>{value}", text, count=1)
    assert n, key
    return new


def test_zero_pressure_is_dropped_not_depth_minus_ten_metres():
    t = np.arange(0.0, 20.0, 0.1)
    p = 101325.0 + 9.81 * 1025.0 * np.minimum(t * 0.2, 3.0)
    p[[50, 51, 120]] = 0.0  # a dead sensor reading
    p[130] = -5.0
    p[140] = 5e9  # beyond any ocean
    raw = RawLog(path=Path("x.mcap"), format="mcap",
                 tables={"/p": RawTable("/p", t, {"p": p}, "P", "json")})
    m = mapping_from_dict({"mapping": {"name": "t"}, "params": {"surface_pressure_pa": 101325.0},
                           "column": [{"name": "depth_m", "source": "/p", "field": "p",
                                       "transform": "pressure_to_depth"}]})
    res = apply_mapping(raw, m)
    (sig,) = [s for s in res.signals if s.column == "depth_m"]
    assert sig.t.size == t.size - 5 and sig.values.min() > -0.01
    (col,) = res.report.columns
    assert col.out_of_bounds == 5


def test_auto_surface_pressure_ignores_dead_readings():
    from mares_logs.ingest.transforms import surface_pressure_auto

    assert surface_pressure_auto(np.array([0.0, 0.0, 101300.0, 101310.0, 101320.0]), 3) == 101310.0


VEHICLE_CASES = [
    ("buoyancy_margin_n", "nan", "buoyancy_margin_n"),
    ("g_m_s2", "inf", "g_m_s2"),
    ("g_m_s2", "98.1", "g_m_s2"),
    ("rho_kg_m3", "1e9", "rho_kg_m3"),
    ("mass_kg", "1e308", "mass_kg"),
    ("depth_position_m", "[nan, 0.0, 0.1]", "depth_position_m"),  # the depth sensor's lever arm
    ("depth_sigma_m", "0.0", "depth_sigma_m"),
    ("time_constant_s", "nan", "time_constant_s"),
    ("max_surge_mps", "nan", "max_surge_mps"),
    ("depth_rating_m", "-100.0", "depth_rating_m"),
    ("Z_w_kg_s", "nan", "Z_w_kg_s"),
]


@pytest.mark.parametrize("key, value, named", VEHICLE_CASES)
def test_impossible_vehicle_numbers_are_refused_with_the_key_named(tmp_path, key, value, named):
    from mares_logs.vehicle import load_vehicle

    p = tmp_path / "v.toml"
    p.write_text(_sub((DATA / "vehicle_mares.toml").read_text(), key, value))
    with pytest.raises(ConfigError, match=named) as ei:
        load_vehicle(p)
    assert "\n" not in str(ei.value)


def test_nan_in_the_pwm_curve_is_refused(tmp_path):
    from mares_logs.vehicle.params import ThrustCurve

    with pytest.raises(ValueError, match="thrust_curve"):
        ThrustCurve((1100.0, 1500.0, 1900.0), ((-10.0, float("nan"), 10.0),))
    with pytest.raises(ValueError, match="voltage"):
        ThrustCurve((1100.0, 1900.0), ((-10.0, 10.0), (-12.0, 12.0)), voltage_v=(12.0, float("nan")))


@pytest.mark.parametrize("key, value", [("max_step_s", "1e-9"), ("depth_sigma_m", "nan"),
                                        ("delta_threshold", "inf"), ("max_step_s", "1e400")])
def test_impossible_analysis_numbers_are_refused(tmp_path, key, value):
    from mares_logs.estimation import load_analysis_config

    p = tmp_path / "a.toml"
    p.write_text(_sub((DATA / "analysis.toml").read_text(), key, value))
    with pytest.raises(ConfigError, match=key):
        load_analysis_config(p)


@pytest.mark.parametrize("edit, named", [
    (lambda s: _sub(s, "formats", '["bogus"]'), "formats"),
    (lambda s: s.replace("[params]", "[params]\ngravity_m_s2 = inf"), "gravity_m_s2"),
    (lambda s: _sub(s, "fluid_density_kg_m3", "1e12"), "fluid_density_kg_m3"),
    (lambda s: _sub(s, "surface_pressure_pa", "inf"), "surface_pressure_pa"),
    (lambda s: s.replace('field = "press_abs"', 'field = "press_abs"\nscale = nan'), "scale"),
])
def test_impossible_mapping_values_are_refused(tmp_path, edit, named):
    p = tmp_path / "m.toml"
    p.write_text(edit((REPO / "mares_logs" / "ingest" / "presets" / "mares-tlog.toml").read_text()))
    with pytest.raises(ConfigError, match=named):
        load_mapping(p)


def test_every_float_setting_must_be_finite():
    from dataclasses import dataclass

    @dataclass(frozen=True)
    class X:
        a: float = 1.0

    for bad in (float("nan"), float("inf"), -float("inf"), 10 ** 400):
        with pytest.raises(ConfigError, match="x.a"):
            config.from_dict(X, {"a": bad}, "x")


def test_zero_pressure_in_an_ardusub_log_is_dropped_and_counted():
    from mares_logs.ingest.api import decode_and_select

    raw, m, _ = decode_and_select(REPO / "sample_logs" / "rov2_healthy.tlog")
    assert m.name == "ardusub-tlog"
    press = raw.tables["SCALED_PRESSURE2"].fields["press_abs"]
    press[[100, 101, 500]] = 5.0  # hPa: a broken reading, not 10 m above the water (0 is "invalid")
    res = apply_mapping(raw, m)
    (sig,) = [s for s in res.signals if s.column == "depth_m"]
    assert sig.values.min() > -1.0
    assert res.report.ardusub["depth_reference"]["implausible_pressure_dropped"] == 3
