"""2nd-order Butterworth band-pass in closed form, and its causal second-order-section filter.

The wave-band RMS of the detector (:func:`mares_logs.estimation.detector.wave_band_rms`)
needs one band-pass design and one causal filter per analysis; importing scipy.signal for
them costs about a second of start-up (it imports scipy.stats). This module evaluates the
same formulas as ``scipy.signal.butter(2, [lo, hi], btype="band", fs=fs, output="sos")``
(analog prototype poles, low-pass to band-pass, bilinear transform with pre-warping, the
"nearest" zero/pole pairing) and ``scipy.signal.sosfilt`` (transposed direct form II), in the
same order of operations; tests/test_bandpass.py checks both against scipy.
"""

from __future__ import annotations

import numpy as np
from numba import njit


def butter2_bandpass_sos(low_hz: float, high_hz: float, fs: float) -> np.ndarray:
    """(2, 6) second-order sections [b0 b1 b2 1 a1 a2] of the 2nd-order Butterworth band-pass
    [low_hz, high_hz] at sample rate ``fs`` (a 4th-order filter)."""
    if not 0 < low_hz < high_hz < fs / 2:
        raise ValueError(f"band [{low_hz}, {high_hz}] Hz must lie inside (0, {fs / 2}) Hz")
    n = 2
    wn = 2 * np.array([low_hz, high_hz], dtype=float) / fs  # normalised to Nyquist
    p = -np.exp(1j * np.pi * np.arange(-n + 1, n, 2) / (2 * n))  # analog prototype poles
    f2 = 2.0  # scipy designs at fs = 2 after normalising
    warped = 2 * f2 * np.tan(np.pi * wn / f2)
    bw = warped[1] - warped[0]
    wo = np.sqrt(warped[0] * warped[1])
    p_lp = (p * bw / 2).astype(complex)  # low-pass -> band-pass: n zeros at 0, 2n poles
    p_bp = np.concatenate((p_lp + np.sqrt(p_lp**2 - wo**2), p_lp - np.sqrt(p_lp**2 - wo**2)))
    z_bp = np.zeros(n, dtype=complex)
    k = 1.0 * bw**n
    fs2 = 2.0 * f2  # bilinear transform: zeros at 0 -> +1, the n missing ones at -1
    p_z = (fs2 + p_bp) / (fs2 - p_bp)
    k_z = k * np.real(np.prod(fs2 - z_bp) / np.prod(fs2 - p_bp))
    upper = p_z[p_z.imag > 0]  # one pole of each conjugate pair
    if upper.size != 2:
        raise ValueError(f"band [{low_hz}, {high_hz}] Hz at {fs} Hz: poles are not two complex pairs")
    near, far = sorted(upper, key=lambda q: -abs(q))  # the pair nearest the unit circle goes last
    z_near = 1.0 if abs(near - 1.0) <= abs(near + 1.0) else -1.0  # its zeros: the nearer of +1, -1
    sos = np.zeros((2, 6))
    for row, (pole, zero) in enumerate(((far, -z_near), (near, z_near))):
        sos[row, :3] = np.poly([zero, zero]).real
        sos[row, 3:] = np.poly(np.array([pole, np.conj(pole)])).real
    sos[0, :3] *= k_z
    return sos


@njit(cache=True)
def _sosfilt(sos, x):
    y = np.empty_like(x)
    zi = np.zeros((sos.shape[0], 2))
    for i in range(x.size):
        cur = x[i]
        for s in range(sos.shape[0]):
            new = sos[s, 0] * cur + zi[s, 0]
            zi[s, 0] = sos[s, 1] * cur - sos[s, 4] * new + zi[s, 1]
            zi[s, 1] = sos[s, 2] * cur - sos[s, 5] * new
            cur = new
        y[i] = cur
    return y


def sosfilt(sos: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Causal filtering of ``x`` by the cascade ``sos`` from rest (as scipy.signal.sosfilt)."""
    return _sosfilt(np.ascontiguousarray(sos, dtype=float), np.ascontiguousarray(x, dtype=float))
