"""combine_fields: several fields of one table -> one frame column (e.g. a thruster pair).

Engine unit tests (sum / mean, per-field signs, invalid values counted per field, transforms
applied per field before combining, strict keys). The ArduSub presets no longer sum thruster
pairs (they map each motor with the log's own MOT_n_DIRECTION): tests/test_ardusub_ingest.py.
"""

import tomllib
from pathlib import Path

import numpy as np
import pytest

from mares_logs.errors import ConfigError
from mares_logs.ingest.mapping import apply_mapping, mapping_from_dict
from mares_logs.ingest.raw import RawLog, RawTable


def _mapping(text: str):
    return mapping_from_dict(tomllib.loads("[mapping]\nname = \"c\"\n" + text), "test.toml")


def _raw(t, fields: dict) -> RawLog:
    tab = RawTable("SERVO", np.asarray(t, float), {k: np.asarray(v) for k, v in fields.items()},
                   "SERVO", "tlog")
    return RawLog(Path("x.tlog"), "tlog", {"SERVO": tab})


def _sig(result, column):
    return next(s for s in result.signals if s.column == column)


def _col(result, column):
    return next(c for c in result.report.columns if c.column == column)


PAIR = {"s5": [1500, 1900, 0, 1100, 1600, 1700], "s6": [1500, 1700, 1800, 0, 0, 1300]}


def test_sum_of_forces_per_field_and_invalid_counted_per_field(vehicle):
    m = _mapping("""
[[column]]
name = "thrust_bow_n"
source = "SERVO"
combine_fields = ["s5", "s6"]
combine = "sum"
transform = "pwm_to_force"
invalid = [0]
raw_column = "thrust_bow_raw"
""")
    res = apply_mapping(_raw(np.arange(6.0), PAIR), m, vehicle=vehicle)
    bow = _sig(res, "thrust_bow_n")
    # samples 2 (s5 = 0), 3 and 4 (s6 = 0) are dropped: a sum with a missing term is wrong
    assert bow.t.tolist() == [0.0, 1.0, 5.0]
    curve = vehicle.thrust_curve
    want = [curve.force(a) + curve.force(b) for a, b in ((1500, 1500), (1900, 1700), (1700, 1300))]
    assert bow.values.tolist() == pytest.approx(want)
    # force per thruster, then the sum: not the force of the summed / averaged PWM
    assert bow.values[2] == pytest.approx(float(curve.force(1700) + curve.force(1300)))
    rep = _col(res, "thrust_bow_n")
    assert rep.invalid == 3 and rep.samples_in == 6 and rep.samples_out == 3
    assert rep.invalid_by_field == {"s5": 1, "s6": 2}
    assert rep.field == "sum(s5, s6)" and "sum(s5 +s6)" in rep.transform
    assert bow.provenance.field == "sum(s5, s6)"
    # raw_column: the first field's raw value as logged, at the kept samples
    raw = _sig(res, "thrust_bow_raw")
    assert raw.t.tolist() == [0.0, 1.0, 5.0] and raw.values.tolist() == [1500, 1900, 1700]
    assert _col(res, "thrust_bow_raw").samples_out == 3
    assert res.report.to_dict()["columns"][0]["invalid_by_field"] == {"s5": 1, "s6": 2}
    assert "SERVO" not in res.report.unmapped_fields  # both fields count as used


def test_mean_with_scale_unit_signs_and_final_sign():
    raw = _raw(np.arange(3.0), {"a": [100.0, 200.0, np.nan], "b": [300.0, 100.0, 5.0],
                                "c": [0.0, 0.0, 0.0]})
    m = _mapping("""
[[column]]
name = "x_depth_mean_m"
source = "SERVO"
combine_fields = ["a", "b"]
combine = "mean"
combine_signs = [1, -1]
scale = 10.0
unit = "mm"
sign = -1.0
""")
    res = apply_mapping(raw, m)
    s = _sig(res, "x_depth_mean_m")
    # per field: raw * 10 mm -> m; b flipped; mean; then the column's sign
    a, b = np.array([100.0, 200.0]) * 1e-2, np.array([300.0, 100.0]) * 1e-2
    assert s.values.tolist() == pytest.approx((-(a - b) / 2).tolist())
    rep = _col(res, "x_depth_mean_m")
    assert rep.invalid == 1 and rep.invalid_by_field == {"a": 1, "b": 0}  # NaN counted for a
    assert res.report.unmapped_fields == {"SERVO": ["c"]}


def test_pressure_to_depth_surface_pressure_per_field():
    """Two pressure sensors with different offsets: each gets its own p0 ("auto"), so the
    mean depth is not biased by the offset between them."""
    rho, g = 1000.0, 10.0
    z = np.r_[np.zeros(5), np.linspace(1, 4, 10)]
    p1 = 100_000.0 + rho * g * z
    raw = _raw(np.arange(z.size), {"p1": p1, "p2": p1 + 250.0})
    m = _mapping(f"""
[params]
fluid_density_kg_m3 = {rho}
gravity_m_s2 = {g}
surface_samples = 5
[[column]]
name = "depth_m"
source = "SERVO"
combine_fields = ["p1", "p2"]
combine = "mean"
transform = "pressure_to_depth"
""")
    res = apply_mapping(raw, m)
    np.testing.assert_allclose(_sig(res, "depth_m").values, z, atol=1e-9)
    assert "100000.0, 100250.0 Pa" in _col(res, "depth_m").note


def test_all_samples_invalid_falls_back_to_next_alternative(vehicle):
    raw = _raw(np.arange(3.0), {"s7": [1600, 1700, 1500], "s8": [0, 0, 0]})
    m = _mapping("""
[[column]]
name = "thrust_stern_n"
source = "SERVO"
combine_fields = ["s7", "s8"]
combine = "sum"
transform = "pwm_to_force"
invalid = [0]
[[column]]
name = "thrust_stern_n"
source = "SERVO"
field = "s7"
transform = "pwm_to_force"
invalid = [0]
""")
    res = apply_mapping(raw, m, vehicle=vehicle)
    assert _col(res, "thrust_stern_n").field == "s7"
    assert _sig(res, "thrust_stern_n").values.tolist() == pytest.approx(
        vehicle.thrust_curve.force(np.array([1600.0, 1700.0, 1500.0])).tolist())
    m2 = _mapping("""
[[column]]
name = "thrust_stern_n"
source = "SERVO"
combine_fields = ["s7", "s8"]
combine = "sum"
invalid = [0]
""")
    res2 = apply_mapping(raw, m2, vehicle=vehicle)
    assert "no valid samples in SERVO.sum(s7, s8)" in res2.report.missing["thrust_stern_n"]


@pytest.mark.parametrize("body, words", [
    ('combine_fields = ["a", "b"]', "combine must be one of"),
    ('combine_fields = ["a", "b"]\ncombine = "max"', "combine must be one of"),
    ('combine_fields = ["a"]\ncombine = "sum"', "at least 2 different"),
    ('combine_fields = ["a", "a"]\ncombine = "sum"', "at least 2 different"),
    ('field = "a"\ncombine_fields = ["a", "b"]\ncombine = "sum"', "not both"),
    ('combine_fields = ["a", "b"]\ncombine = "sum"\ncombine_signs = [1]', "one entry per"),
    ('field = "a"\ncombine = "sum"', "need combine_fields"),
    ('field = "a"\ncombine_signs = [1.0]', "need combine_fields"),
    ('combine_fields = ["a", "b", "c", "d"]\ncombine = "sum"\ntransform = "quaternion_to_pitch"',
     "quaternion"),
])
def test_combine_keys_are_strict(body, words):
    with pytest.raises(ConfigError) as exc:
        _mapping(f'[[column]]\nname = "pitch_rad"\nsource = "T"\n{body}\n')
    assert words in str(exc.value) and "test.toml" in str(exc.value)


def test_combine_is_for_numeric_columns_only():
    with pytest.raises(ConfigError, match="numeric columns only"):
        _mapping('[[column]]\nname = "surge_source"\nsource = "T"\n'
                 'combine_fields = ["a", "b"]\ncombine = "sum"\n')


# -- the ArduSub presets on real logs ----------------------------------------------------------
