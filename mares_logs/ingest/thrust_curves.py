"""Shipped thruster bench curves (PWM -> bollard force), voltage dependent.

The data live in ``mares_logs/data/thrust_curves/<name>.toml`` (values as published, with
their provenance); this module only reads and interpolates them. Pure functions:

* :func:`force_n` ``(pwm_us, voltage_v)`` -> force [N], + for PWM above neutral (the
  ESC's forward direction);
* :func:`pwm_us` ``(force_n, voltage_v)`` -> the PWM that gives that force (inverse).

Between two published voltages the force is interpolated linearly in voltage at the
same PWM; outside the published range the voltage is clipped to it (the caller says so,
see :func:`clip_voltage`). Between PWM points: linear.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from ..config import read_toml
from ..errors import ConfigError

#: ESC neutral (zero thrust; the bench data split reverse/forward here)
NEUTRAL_PWM_US = 1500.0


@dataclass(frozen=True, eq=False)
class VoltageCurve:
    name: str
    description: str
    pwm_us: np.ndarray  # (P,) increasing
    voltage_v: np.ndarray  # (V,) increasing
    force_n: np.ndarray  # (V, P)
    nominal_voltage_v: float

    @property
    def voltage_range(self) -> tuple[float, float]:
        return float(self.voltage_v[0]), float(self.voltage_v[-1])

    def clip_voltage(self, voltage_v) -> np.ndarray:
        lo, hi = self.voltage_range
        return np.clip(np.asarray(voltage_v, dtype=float), lo, hi)

    def _weights(self, voltage_v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        v = self.clip_voltage(voltage_v)
        hi = np.clip(np.searchsorted(self.voltage_v, v, side="right"), 1, self.voltage_v.size - 1)
        lo = hi - 1
        w = (v - self.voltage_v[lo]) / (self.voltage_v[hi] - self.voltage_v[lo])
        return lo, np.clip(w, 0.0, 1.0)

    def weights(self, voltage_v) -> tuple[np.ndarray, np.ndarray]:
        """(lower curve index, blend weight) per voltage: reusable for several thrusters
        sampled at the same times (:meth:`force` ``weights=``)."""
        return self._weights(np.asarray(voltage_v, dtype=float).ravel())

    def force(self, pwm_us, voltage_v, weights: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
        """Force [N] at each PWM [µs] and voltage [V] (arrays broadcast against each other)."""
        pwm, volt = np.broadcast_arrays(np.asarray(pwm_us, dtype=float), np.asarray(voltage_v, dtype=float))
        flat_p, flat_v = pwm.ravel(), volt.ravel()
        # the two published curves bracketing each sample's voltage, blended; a log's voltage
        # mostly stays in one bracket, so only the brackets present are evaluated
        lo, w = weights if weights is not None and weights[0].size == flat_p.size else self._weights(flat_v)
        out = np.empty(flat_p.size)
        for k in np.unique(lo) if lo.size and lo.min() != lo.max() else lo[:1]:
            sel = lo == k if lo.min() != lo.max() else slice(None)
            p, wk = flat_p[sel], w[sel]
            out[sel] = ((1.0 - wk) * self._at(p, k) + wk * self._at(p, k + 1))
        out[~np.isfinite(flat_p)] = np.nan
        return out.reshape(pwm.shape)

    def _at(self, pwm: np.ndarray, k: int) -> np.ndarray:
        """Curve ``k`` at ``pwm``: logged PWMs are whole microseconds, so a table per µs
        (built once) replaces the interpolation; other values are interpolated."""
        table = _per_us(self, k)
        if pwm.size and pwm.min() >= 0 and pwm.max() < table.size:  # False with any NaN
            i = pwm.astype(np.int64)
            if np.array_equal(i, pwm):
                return table[i]
        return np.interp(pwm, self.pwm_us, self.force_n[k])

    def row(self, voltage_v: float) -> np.ndarray:
        lo, w = self._weights(np.asarray([voltage_v], dtype=float))
        return (1.0 - w[0]) * self.force_n[lo[0]] + w[0] * self.force_n[lo[0] + 1]

    def pwm(self, force_n, voltage_v) -> np.ndarray:
        """PWM [µs] giving ``force_n`` at ``voltage_v``; 1500 µs for 0 N; forces beyond the
        curve's ends give its end PWMs. Published points that are not monotone are
        replaced by a running envelope (the inverse must be single-valued)."""
        force, volt = np.broadcast_arrays(np.asarray(force_n, dtype=float),
                                          np.asarray(voltage_v, dtype=float))
        out = np.full(force.shape, np.nan)
        neutral = NEUTRAL_PWM_US
        fwd, rev = self.pwm_us >= neutral, self.pwm_us <= neutral
        for v in np.unique(np.round(volt[np.isfinite(volt)], 2)):
            sel = np.isclose(np.round(volt, 2), v) & np.isfinite(force)
            if not sel.any():
                continue
            r = self.row(float(v))
            f = force[sel]
            res = np.full(f.shape, neutral)
            pos_f = np.maximum.accumulate(r[fwd])  # increasing from 0 at neutral
            neg_f = np.minimum.accumulate(r[rev][::-1])  # decreasing from 0 going down in PWM
            up = f > 0
            res[up] = np.interp(f[up], *_strict(pos_f, self.pwm_us[fwd]))
            dn = f < 0
            res[dn] = np.interp(-f[dn], *_strict(-neg_f, self.pwm_us[rev][::-1]))
            out[sel] = res
        return out


@functools.lru_cache(maxsize=64)
def _per_us(curve: VoltageCurve, k: int) -> np.ndarray:
    """Curve ``k`` at every whole µs from 0 to 2999 (same values as the interpolation)."""
    return np.interp(np.arange(3000, dtype=float), curve.pwm_us, curve.force_n[k])


def _strict(f: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(forces, PWMs) with the flat stretches of a non-decreasing force collapsed to their
    outer PWM (0 N -> the dead band's edge nearest neutral stays neutral)."""
    keep = np.concatenate([[True], np.diff(f) > 0])
    return f[keep], p[keep]


@functools.lru_cache(maxsize=8)
def load_curve(name: str = "t200") -> VoltageCurve:
    """A shipped curve by name (``mares_logs/data/thrust_curves/<name>.toml``)."""
    folder = resources.files("mares_logs") / "data" / "thrust_curves"
    path = folder / f"{name}.toml"
    if not path.is_file():
        known = sorted(p.name.removesuffix(".toml") for p in folder.iterdir() if p.name.endswith(".toml"))
        raise ConfigError(f"unknown thrust curve '{name}' (shipped: {', '.join(known)})")
    try:
        d = read_toml(Path(str(path)))
        to_n = {"kgf": float(d.get("kgf_to_n", 9.80665)), "N": 1.0}[d.get("force_unit", "N")]
        pwm = np.asarray(d["pwm_us"], dtype=float)
        volt = np.asarray(d["voltage_v"], dtype=float)
        force = np.asarray(d["thrust_kgf" if d.get("force_unit") == "kgf" else "force_n"], dtype=float) * to_n
    except (KeyError, ValueError) as exc:
        raise ConfigError(f"{path}: invalid thrust curve file ({exc.__class__.__name__}: {exc})") from None
    if force.shape != (volt.size, pwm.size) or np.any(np.diff(pwm) <= 0) or np.any(np.diff(volt) <= 0):
        raise ConfigError(f"{path}: need increasing pwm_us and voltage_v and one force row per voltage")
    return VoltageCurve(name=str(d.get("name", name)), description=str(d.get("description", "")),
                        pwm_us=pwm, voltage_v=volt, force_n=force,
                        nominal_voltage_v=float(d.get("nominal_voltage_v", volt[volt.size // 2])))


def force_n(pwm_us, voltage_v, curve: str = "t200") -> np.ndarray:
    """Bollard force [N] of the shipped ``curve`` at PWM [µs] and supply voltage [V]."""
    return load_curve(curve).force(pwm_us, voltage_v)


def pwm_us(force_n, voltage_v, curve: str = "t200") -> np.ndarray:
    """The PWM [µs] that gives ``force_n`` [N] at ``voltage_v`` (inverse of :func:`force_n`)."""
    return load_curve(curve).pwm(force_n, voltage_v)
