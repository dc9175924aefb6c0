"""The shipped T200 curve: published points, voltage interpolation, inverse."""

from __future__ import annotations

import numpy as np
import pytest

from mares_logs.errors import ConfigError
from mares_logs.ingest.thrust_curves import force_n, load_curve, pwm_us

KGF = 9.80665


@pytest.mark.parametrize("pwm, v, kgf", [
    (1100, 12.0, -2.90), (1300, 12.0, -1.02), (1700, 12.0, 1.28), (1900, 12.0, 3.71),
    (1100, 16.0, -4.07), (1460, 16.0, -0.07), (1540, 16.0, 0.08), (1900, 16.0, 5.25),
    (1500, 20.0, 0.0), (1520, 16.0, 0.0),  # dead band
])
def test_published_points(pwm, v, kgf):  # bluerov2.md section 3 table
    assert force_n(pwm, v) == pytest.approx(kgf * KGF, abs=1e-9)


def test_voltage_interpolated_and_clipped():
    mid = force_n(1900, 14.0)
    assert force_n(1900, 12.0) < force_n(1900, 13.0) < mid < force_n(1900, 16.0)
    assert force_n([1900, 1900], [25.0, 5.0]).tolist() == [force_n(1900, 20.0), force_n(1900, 10.0)]
    assert np.isnan(force_n(np.nan, 16.0))


def test_inverse_round_trips():
    pwm = np.array([1100.0, 1250.0, 1400.0, 1600.0, 1750.0, 1880.0])
    for v in (10.0, 13.3, 16.0, 19.0):
        f = force_n(pwm, v)
        assert np.allclose(pwm_us(f, v), pwm, atol=4.5)  # within one bench step
    assert pwm_us(0.0, 16.0) == 1500.0
    assert pwm_us(1000.0, 16.0) == 1900.0 and pwm_us(-1000.0, 16.0) == 1100.0


def test_unknown_curve_is_config_error():
    with pytest.raises(ConfigError, match="unknown thrust curve 'nope'.*t200"):
        load_curve("nope")
