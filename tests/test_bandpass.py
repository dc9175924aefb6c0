"""The closed-form band-pass equals scipy.signal's butter + sosfilt bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import butter
from scipy.signal import sosfilt as scipy_sosfilt

from mares_logs.estimation.bandpass import butter2_bandpass_sos, sosfilt


@pytest.mark.parametrize("fs,lo,hi", [(10, 0.08, 0.33), (50, 0.08, 0.33), (4, 0.05, 1.5), (1, 0.08, 0.45),
                                      (10, 0.08, 4.5), (200, 0.08, 0.33), (8.3, 0.2, 0.25)])
def test_design_and_filter_equal_scipy(fs, lo, hi):
    ref = butter(2, [lo, hi], btype="band", fs=fs, output="sos")
    sos = butter2_bandpass_sos(lo, hi, fs)
    assert np.array_equal(sos, ref)
    x = np.random.default_rng(1).standard_normal(5000)
    assert np.array_equal(sosfilt(sos, x), scipy_sosfilt(ref, x))


def test_band_outside_nyquist_refused():
    with pytest.raises(ValueError):
        butter2_bandpass_sos(0.3, 0.2, 10.0)
    with pytest.raises(ValueError):
        butter2_bandpass_sos(0.1, 6.0, 10.0)
