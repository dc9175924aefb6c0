"""Vehicle parameters: frozen dataclasses loaded from a vehicle TOML file (format v2).

One file describes any vehicle: rigid body, hydrodynamic derivatives by their Fossen names,
a list of thrusters (each with position, direction, limits, lag and thrust curve), sensors,
and the degrees of freedom the estimator models. The thruster configuration matrix B is
derived from the thruster list (:mod:`.model`), never written by hand. The file format is
documented in ``docs/vehicle-file.md``.

Conventions (docs/conventions.md): body frame x forward, y starboard, z down (FRD), origin
at the file's reference point (MARES: the centre of buoyancy). A thruster's force f_i [N]
is positive along its ``direction`` unit vector.

Hydrodynamic derivatives are named as in Fossen's handbook, ``F_a`` (linear, F = c·a),
``F_aa`` (quadratic, F = c·a|a|), ``F_ab`` with a ≠ b (product, F = c·a·b) and ``F_adot``
(added mass, F = c·ȧ), with F ∈ {X, Y, Z, K, M, N} and a, b ∈ {u, v, w, p, q, r}; a unit
suffix may follow (``Z_w_kg_s``). Fossen signs: damping derivatives are negative.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from .. import config
from ..errors import ConfigError

#: DOF names in index order of ν = [u, v, w, p, q, r] and τ = [X, Y, Z, K, M, N].
DOF_NAMES = ("surge", "sway", "heave", "roll", "pitch", "yaw")
_FORCE = "XYZKMN"
_VEL = "uvwpqr"
_DERIV_RE = re.compile(r"^([XYZKMN])_([uvwpqr])([uvwpqr]?)(dot)?(?:_([A-Za-z0-9_]+))?$")


@dataclass(frozen=True)
class Derivative:
    """One hydrodynamic derivative: force row ``row`` (0..5) from velocity ``a`` (and ``b``).

    kind: "linear" (c·ν_a), "quadratic" (c·ν_a|ν_a|), "product" (c·ν_a·ν_b), "added" (c·ν̇_a)."""

    key: str  # as written in the file, e.g. "Z_ww_kg_m"
    row: int
    a: int
    b: int
    kind: str
    value: float


def parse_derivative(key: str, value: float) -> Derivative:
    m = _DERIV_RE.match(key)
    if not m:
        raise ValueError(f"'{key}' is not a Fossen derivative name (F_a, F_aa, F_ab or F_adot, "
                         "F in XYZKMN, a,b in uvwpqr, optional unit suffix)")
    F, a, b, dot, _unit = m.groups()
    row, ia = _FORCE.index(F), _VEL.index(a)
    if dot:
        if b:
            raise ValueError(f"'{key}': an added-mass derivative names one velocity (F_adot)")
        return Derivative(key, row, ia, ia, "added", float(value))
    if not b:
        return Derivative(key, row, ia, ia, "linear", float(value))
    ib = _VEL.index(b)
    return Derivative(key, row, ia, ib, "quadratic" if ia == ib else "product", float(value))


@dataclass(frozen=True)
class Derivatives:
    """A table of hydrodynamic derivatives, read by the names written in the file.

    ``d.Z_w_kg_s`` reads the value written under that key; ``d.get("Z_w")`` finds it by its
    Fossen name whatever the unit suffix (0 when absent)."""

    terms: tuple[Derivative, ...]

    @classmethod
    def from_table(cls, table: dict[str, Any], where: str, kinds: tuple[str, ...]) -> Derivatives:
        terms = []
        for k, v in table.items():
            if isinstance(v, bool) or not isinstance(v, int | float):
                raise ConfigError(f"{where}.{k}: expected a number, got {v!r}")
            if not math.isfinite(float(v)):
                raise ConfigError(f"{where}.{k}: must be finite, is {v}")
            try:
                d = parse_derivative(k, float(v))
            except ValueError as exc:
                raise ConfigError(f"{where}: {exc}") from None
            if d.kind not in kinds:
                raise ConfigError(f"{where}.{k}: a {d.kind} derivative does not belong in this table")
            terms.append(d)
        return cls(tuple(terms))

    def __getattr__(self, key: str) -> float:
        if key.startswith("__"):
            raise AttributeError(key)
        for d in self.terms:
            if d.key == key:
                return d.value
        raise AttributeError(f"no derivative '{key}' in the vehicle file")

    def get(self, base: str, default: float = 0.0) -> float:
        """Value by Fossen name without unit suffix (``"Z_w"``); ``default`` when absent."""
        want = parse_derivative(base, 0.0)
        for d in self.terms:
            if (d.row, d.a, d.b, d.kind) == (want.row, want.a, want.b, want.kind):
                return d.value
        return default

    def with_values(self, **values: float) -> Derivatives:
        """A copy with the named entries (keys as written) replaced."""
        unknown = set(values) - {d.key for d in self.terms}
        if unknown:
            raise KeyError(f"no derivative(s) {sorted(unknown)}")
        return Derivatives(tuple(replace(d, value=float(values.get(d.key, d.value))) for d in self.terms))

    def scaled(self, factor: float, *, kinds: tuple[str, ...], skip_rows: tuple[int, ...] = ()) -> Derivatives:
        """A copy with every derivative of the given kinds, outside ``skip_rows``, times ``factor``."""
        return Derivatives(tuple(replace(d, value=d.value * factor) if d.kind in kinds and d.row not in skip_rows
                                 else d for d in self.terms))

    def as_dict(self) -> dict[str, float]:
        return {d.key: d.value for d in self.terms}


@dataclass(frozen=True)
class RigidBody:
    mass_kg: float
    rho_kg_m3: float
    g_m_s2: float
    buoyancy_margin_n: float  # B − W [N], + positively buoyant (vehicle rises)
    r_G_m: tuple[float, float, float]  # centre of gravity, body frame [m]
    r_B_m: tuple[float, float, float]  # centre of buoyancy, body frame [m]
    inertia_kg_m2: tuple[float, float, float]  # I_xx, I_yy, I_zz about the origin
    length_m: float
    height_m: float  # vertical extent: the partly-submerged buoyancy at the surface uses it
    inertia_products_kg_m2: tuple[float, float, float] = field(
        default=(0.0, 0.0, 0.0), metadata={config.OMIT_DEFAULT: True})  # I_xy, I_xz, I_yz

    def __post_init__(self):
        for name in ("mass_kg", "rho_kg_m3", "g_m_s2", "length_m", "height_m"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"rigid_body.{name} must be finite and > 0, is {v}")
        for name in ("buoyancy_margin_n",):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"rigid_body.{name} must be finite")
        for name in ("r_G_m", "r_B_m", "inertia_kg_m2", "inertia_products_kg_m2"):
            if not all(math.isfinite(v) for v in getattr(self, name)):
                raise ValueError(f"rigid_body.{name} must be finite, is {getattr(self, name)}")
        if not all(v > 0 for v in self.inertia_kg_m2):
            raise ValueError(f"rigid_body.inertia_kg_m2 must be > 0, is {self.inertia_kg_m2}")
        if self.mass_kg > 1e6:
            raise ValueError(f"rigid_body.mass_kg = {self.mass_kg} is not a small vehicle")
        # water (fresh to the Dead Sea) and gravity anywhere on the Earth's surface
        if not 900.0 <= self.rho_kg_m3 <= 1300.0:
            raise ValueError(f"rigid_body.rho_kg_m3 must be a water density in [900, 1300] kg/m^3, "
                             f"is {self.rho_kg_m3}")
        if not 9.0 <= self.g_m_s2 <= 10.5:
            raise ValueError(f"rigid_body.g_m_s2 must be in [9.0, 10.5] m/s^2, is {self.g_m_s2}")
        if not abs(self.buoyancy_margin_n) <= 10.0 * self.W:  # a vehicle, not a balloon or a stone
            raise ValueError(f"rigid_body.buoyancy_margin_n = {self.buoyancy_margin_n} N is more than 10x the "
                             f"weight ({self.W:.1f} N)")
        for name in ("length_m", "height_m"):
            if getattr(self, name) > 100.0:
                raise ValueError(f"rigid_body.{name} = {getattr(self, name)} m is not a small vehicle")

    @property
    def W(self) -> float:
        """Weight W = m g [N]."""
        return self.mass_kg * self.g_m_s2

    @property
    def B(self) -> float:
        """Buoyancy B = W + margin [N]."""
        return self.W + self.buoyancy_margin_n

    # vertical-plane names used by the MARES controllers and diagnosis
    @property
    def x_G_m(self) -> float:
        return self.r_G_m[0]

    @property
    def z_G_m(self) -> float:
        return self.r_G_m[2]

    @property
    def x_B_m(self) -> float:
        return self.r_B_m[0]

    @property
    def z_B_m(self) -> float:
        return self.r_B_m[2]

    @property
    def I_yy_kg_m2(self) -> float:
        return self.inertia_kg_m2[1]

    @property
    def diameter_m(self) -> float:
        return self.height_m


@dataclass(frozen=True)
class ThrustCurve:
    """Piecewise-linear PWM [µs] -> force [N] along the thruster's direction, monotone
    non-decreasing; optionally one curve per supply voltage (linear in voltage between them,
    clamped at the ends)."""

    pwm_us: tuple[float, ...]
    force_n: tuple[tuple[float, ...], ...]  # one row per voltage (one row: voltage-free)
    voltage_v: tuple[float, ...] = ()
    nominal_voltage_v: float | None = None
    source: str = ""

    def __post_init__(self):
        p = np.asarray(self.pwm_us, dtype=float)
        if p.size < 2 or not np.all(np.isfinite(p)) or np.any(np.diff(p) <= 0):
            raise ValueError("thrust_curve: pwm_us needs >= 2 finite, increasing values")
        if self.voltage_v and len(self.voltage_v) != len(self.force_n):
            raise ValueError("thrust_curve: one force_n row per voltage_v entry")
        if not self.voltage_v and len(self.force_n) != 1:
            raise ValueError("thrust_curve: several force_n rows need voltage_v")
        if self.voltage_v and np.any(np.diff(self.voltage_v) <= 0):
            raise ValueError("thrust_curve: voltage_v must increase")
        if self.voltage_v and not all(math.isfinite(v) and v > 0 for v in self.voltage_v):
            raise ValueError(f"thrust_curve: voltage_v must be finite and > 0, is {self.voltage_v}")
        if self.nominal_voltage_v is not None and not (math.isfinite(self.nominal_voltage_v)
                                                       and self.nominal_voltage_v > 0):
            raise ValueError(f"thrust_curve: nominal_voltage_v must be finite and > 0, is {self.nominal_voltage_v}")
        for row in self.force_n:
            f = np.asarray(row, dtype=float)
            # bench data wobble by a few grams between neighbouring points: a curve must rise
            # overall and never fall by more than 2 % of its span (the inverse uses its rising envelope)
            if f.size != p.size or not np.all(np.isfinite(f)) or not f[-1] > f[0] \
                    or np.any(np.diff(f) < -0.02 * (f[-1] - f[0])):
                raise ValueError("thrust_curve: each force_n row needs one finite value per pwm_us, rising "
                                 "(dips of at most 2 % of the span)")

    @classmethod
    def from_table(cls, t: dict[str, Any], where: str) -> ThrustCurve:
        try:
            pwm = tuple(float(v) for v in t["pwm_us"])
            if "thrust_kgf" in t:  # shipped bench data keep the published unit (thrust_curves/*.toml)
                k = float(t.get("kgf_to_n", 9.80665))
                f = [[v * k for v in row] for row in t["thrust_kgf"]]
            else:
                f = t["force_n"]
            volts = tuple(float(v) for v in t.get("voltage_v", ()))
            rows = tuple(tuple(float(v) for v in r) for r in f) if f and isinstance(f[0], list) \
                else (tuple(float(v) for v in f),)
            unknown = set(t) - {"pwm_us", "force_n", "voltage_v", "nominal_voltage_v", "source", "name",
                                "description", "force_unit", "kgf_to_n", "thrust_kgf"}
            if unknown:
                raise ConfigError(f"{where}: unknown key(s) {sorted(unknown)}")
            nom = t.get("nominal_voltage_v")
            return cls(pwm, rows, volts, float(nom) if nom is not None else None,
                       str(t.get("source", t.get("description", ""))))
        except (KeyError, TypeError, ValueError) as exc:
            raise ConfigError(f"{where}: {exc}") from None

    def _row(self, voltage_v: float | None) -> np.ndarray:
        F = np.asarray(self.force_n, dtype=float)
        if not self.voltage_v:
            return F[0]
        v = self.nominal_voltage_v if voltage_v is None or not math.isfinite(voltage_v) else voltage_v
        if v is None:
            v = self.voltage_v[len(self.voltage_v) // 2]
        V = np.asarray(self.voltage_v)
        v = float(np.clip(v, V[0], V[-1]))
        j = int(np.clip(np.searchsorted(V, v) - 1, 0, len(V) - 2)) if len(V) > 1 else 0
        if len(V) == 1:
            return F[0]
        a = (v - V[j]) / (V[j + 1] - V[j])
        return (1 - a) * F[j] + a * F[j + 1]

    def force(self, pwm_us, voltage_v: float | None = None) -> np.ndarray:
        """Force [N] for PWM [µs] at supply voltage ``voltage_v`` (None: nominal); clipped to
        the curve's ends."""
        return np.interp(pwm_us, self.pwm_us, self._row(voltage_v))

    def pwm(self, force_n, voltage_v: float | None = None) -> np.ndarray:
        """Inverse curve: PWM [µs] for force [N]; zero force maps to the centre of the dead band."""
        p, f = np.asarray(self.pwm_us, dtype=float), np.maximum.accumulate(self._row(voltage_v))
        force_n = np.asarray(force_n, dtype=float)
        zero = np.flatnonzero(f == 0)
        neutral = float(p[zero].mean()) if zero.size else float(np.interp(0.0, f, p))
        lo, hi = f < 0, f > 0
        p_lo = p[zero[0]] if zero.size else neutral
        p_hi = p[zero[-1]] if zero.size else neutral
        out = np.where(
            force_n < 0,
            np.interp(force_n, np.append(f[lo], 0.0), np.append(p[lo], p_lo)),
            np.interp(force_n, np.insert(f[hi], 0, 0.0), np.insert(p[hi], 0, p_hi)),
        )
        return np.where(force_n == 0, neutral, out)


@dataclass(frozen=True)
class Thruster:
    """One thruster: force f [N] positive along ``direction`` (unit vector, body frame),
    applied at ``position_m``; delivered force = gain · f (the diagnosis writes gain)."""

    name: str
    position_m: tuple[float, float, float]
    direction: tuple[float, float, float]
    max_forward_n: float  # along +direction
    max_reverse_n: float  # magnitude, against direction
    time_constant_s: float  # first-order lag of the force
    curve: str = ""  # name of a thrust curve (PWM → N); "" = none
    motor: int = field(default=0, metadata={config.OMIT_DEFAULT: True})  # autopilot motor number (ArduSub)
    gain: float = field(default=1.0, metadata={config.OMIT_DEFAULT: True})

    def __post_init__(self):
        if not re.fullmatch(r"[a-z][a-z0-9_]*", self.name):
            raise ValueError(f"thruster name '{self.name}' must match [a-z][a-z0-9_]* (frame columns "
                             "thrust_<name>_n)")
        d = np.asarray(self.direction, dtype=float)
        if not (np.all(np.isfinite(d)) and abs(np.linalg.norm(d) - 1.0) < 1e-3):
            raise ValueError(f"thruster {self.name}: direction {self.direction} must be a unit vector")
        if not all(math.isfinite(v) for v in self.position_m):
            raise ValueError(f"thruster {self.name}: position_m must be finite")
        for k in ("max_forward_n", "max_reverse_n", "gain"):
            v = getattr(self, k)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"thruster {self.name}: {k} must be finite and > 0, is {v}")
        if not (math.isfinite(self.time_constant_s) and self.time_constant_s >= 0):
            raise ValueError(f"thruster {self.name}: time_constant_s must be finite and >= 0")

    def saturate(self, f_n):
        return np.clip(f_n, -self.max_reverse_n, self.max_forward_n)


@dataclass(frozen=True)
class Sensors:
    depth_position_m: tuple[float, float, float]  # depth sensor, body frame: reading = z of that point
    depth_rate_hz: float
    depth_sigma_m: float
    ahrs_rate_hz: float
    pitch_sigma_rad: float
    pitch_rate_sigma_rad_s: float
    roll_sigma_rad: float | None = field(default=None, metadata={config.OMIT_DEFAULT: True})
    yaw_sigma_rad: float | None = field(default=None, metadata={config.OMIT_DEFAULT: True})
    rate_sigma_rad_s: float | None = field(default=None, metadata={config.OMIT_DEFAULT: True})

    def __post_init__(self):
        for k in ("depth_rate_hz", "depth_sigma_m", "ahrs_rate_hz", "pitch_sigma_rad", "pitch_rate_sigma_rad_s"):
            v = getattr(self, k)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"sensors.{k} must be finite and > 0, is {v}")
        for k in ("roll_sigma_rad", "yaw_sigma_rad", "rate_sigma_rad_s"):
            v = getattr(self, k)
            if v is not None and not (math.isfinite(v) and v > 0):
                raise ValueError(f"sensors.{k} must be finite and > 0, is {v}")
        if not all(math.isfinite(v) and abs(v) <= 100.0 for v in self.depth_position_m):
            raise ValueError(f"sensors.depth_position_m (the depth sensor's lever arm) must be finite, within "
                             f"100 m of the origin, is {self.depth_position_m}")

    @property
    def depth_x_m(self) -> float:
        """Depth sensor lever arm forward of the origin [m] (the vertical-plane model's x_s)."""
        return self.depth_position_m[0]


@dataclass(frozen=True)
class Limits:
    max_surge_mps: float
    cruise_surge_mps: float
    depth_rating_m: float

    def __post_init__(self):
        for k in ("max_surge_mps", "depth_rating_m"):
            v = getattr(self, k)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"limits.{k} must be finite and > 0, is {v}")
        if not (math.isfinite(self.cruise_surge_mps) and 0 <= self.cruise_surge_mps <= self.max_surge_mps):
            raise ValueError(f"limits.cruise_surge_mps must be in [0, max_surge_mps = {self.max_surge_mps}], "
                             f"is {self.cruise_surge_mps}")
        if self.max_surge_mps > 20.0 or self.depth_rating_m > 12000.0:
            raise ValueError(f"limits: max_surge_mps <= 20 m/s and depth_rating_m <= 12000 m, are "
                             f"{self.max_surge_mps}, {self.depth_rating_m}")


@dataclass(frozen=True)
class VerticalPair:
    """The MARES layout read from the thruster list (stern and bow vertical thrusters along
    +z at x_stern < 0 < x_bow, port and starboard horizontal ones along +x): the view the
    paper's controllers (eq. 20–26) and the vertical-plane diagnosis need."""

    x_stern_m: float
    x_bow_m: float
    vertical_limit_n: float
    horizontal_limit_n: float
    time_constant_s: float
    gain_stern: float
    gain_bow: float


@dataclass(frozen=True)
class VehicleParams:
    name: str
    dofs: tuple[str, ...]  # DOFs the estimator models (names of DOF_NAMES)
    rigid_body: RigidBody
    added_mass: Derivatives
    added_mass_coriolis: bool  # include C_A(ν); false when damping uses combined lift+Munk terms
    damping: Derivatives
    thrusters: tuple[Thruster, ...]
    thrust_curves: tuple[tuple[str, ThrustCurve], ...]
    sensors: Sensors
    limits: Limits
    ardusub_frame_config: int | None = None
    source: str = ""  # file it was loaded from (recorded with every run)

    def __post_init__(self):
        if not self.thrusters:
            raise ValueError("the vehicle needs at least one [[thruster]]")
        names = [t.name for t in self.thrusters]
        if len(set(names)) != len(names):
            raise ValueError(f"thruster names must be unique, got {names}")
        bad = [d for d in self.dofs if d not in DOF_NAMES]
        if bad or not self.dofs or len(set(self.dofs)) != len(self.dofs):
            raise ValueError(f"dofs must be distinct names from {list(DOF_NAMES)}, got {list(self.dofs)}")
        known = {n for n, _ in self.thrust_curves}
        for t in self.thrusters:
            if t.curve and t.curve not in known:
                raise ValueError(f"thruster {t.name}: no thrust curve '{t.curve}' (known: {sorted(known)})")

    # -- look-ups -----------------------------------------------------------------------
    @property
    def thruster_names(self) -> tuple[str, ...]:
        return tuple(t.name for t in self.thrusters)

    def thruster(self, name: str) -> Thruster:
        for t in self.thrusters:
            if t.name == name:
                return t
        raise KeyError(f"no thruster '{name}' in {self.name} (has {list(self.thruster_names)})")

    def curve(self, name: str) -> ThrustCurve:
        for n, c in self.thrust_curves:
            if n == name:
                return c
        raise KeyError(f"no thrust curve '{name}'")

    def thruster_curve(self, name: str) -> ThrustCurve | None:
        t = self.thruster(name)
        return self.curve(t.curve) if t.curve else None

    @property
    def dof_indices(self) -> tuple[int, ...]:
        """Indices (into ν) of the modelled DOFs, in ν order."""
        return tuple(i for i, n in enumerate(DOF_NAMES) if n in self.dofs)

    # -- the MARES (paper) layout ------------------------------------------------------------
    @property
    def has_vertical_pair(self) -> bool:
        names = set(self.thruster_names)
        return {"stern", "bow"} <= names

    @property
    def vertical_pair(self) -> VerticalPair:
        if not self.has_vertical_pair:
            raise ConfigError(f"{self.source or self.name}: the paper's one-thruster controllers need "
                              "thrusters named 'stern' and 'bow' (a vertical pair); this vehicle has "
                              f"{list(self.thruster_names)}")
        st, bo = self.thruster("stern"), self.thruster("bow")
        hz = [t for t in self.thrusters if t.name in ("port", "stbd")]
        return VerticalPair(
            x_stern_m=st.position_m[0], x_bow_m=bo.position_m[0],
            vertical_limit_n=min(st.max_forward_n, st.max_reverse_n, bo.max_forward_n, bo.max_reverse_n),
            horizontal_limit_n=min((min(t.max_forward_n, t.max_reverse_n) for t in hz), default=0.0),
            time_constant_s=st.time_constant_s, gain_stern=st.gain, gain_bow=bo.gain)

    @property
    def thrust_curve(self) -> ThrustCurve:
        """The curve of the first thruster that has one (single-curve vehicles such as MARES)."""
        for t in self.thrusters:
            if t.curve:
                return self.curve(t.curve)
        raise ConfigError(f"{self.source or self.name}: no thruster has a thrust curve")

    def with_thruster_gains(self, gains: dict[str, float]) -> VehicleParams:
        unknown = set(gains) - set(self.thruster_names)
        if unknown:
            raise KeyError(f"no thruster(s) {sorted(unknown)}")
        return replace(self, thrusters=tuple(replace(t, gain=float(gains.get(t.name, t.gain)))
                                             for t in self.thrusters))


SHIPPED = {"mares": "vehicle_mares.toml", "bluerov2": "vehicle_bluerov2.toml",
           "bluerov2_heavy": "vehicle_bluerov2_heavy.toml"}
DEFAULT_VEHICLE_FILE = SHIPPED["mares"]
#: ArduSub FRAME_CONFIG → shipped vehicle name (docs/bluerov2.md §1.1)
ARDUSUB_FRAMES = {1: "bluerov2", 2: "bluerov2_heavy"}


def vehicle_for_frame_config(frame_config: int) -> str | None:
    """Name of the shipped vehicle file for an ArduSub FRAME_CONFIG value, or None."""
    return ARDUSUB_FRAMES.get(int(frame_config))


def resolve_vehicle_path(path: str | Path | None) -> Path:
    """A vehicle file path, or a shipped vehicle's name ("mares", "bluerov2", "bluerov2_heavy")."""
    if path is None:
        return config.packaged_data(DEFAULT_VEHICLE_FILE)
    if isinstance(path, str) and path in SHIPPED:
        return config.packaged_data(SHIPPED[path])
    return Path(path)


def _shipped_curve(name: str) -> dict[str, Any] | None:
    p = config.packaged_data(f"thrust_curves/{name}.toml")
    if not p.exists():
        return None
    return config.read_toml(p)


_TOP_KEYS = {"name", "dofs", "ardusub_frame_config", "rigid_body", "added_mass", "damping", "thruster",
             "thrust_curve", "sensors", "limits", "source"}


def vehicle_from_dict(data: dict[str, Any], where: str) -> VehicleParams:
    """Build :class:`VehicleParams` from a parsed vehicle TOML (format v2)."""
    unknown = sorted(set(data) - _TOP_KEYS)
    if unknown:
        hint = " (the v1 [thrusters] table became a [[thruster]] list; see docs/vehicle-file.md)" \
            if "thrusters" in unknown else ""
        raise ConfigError(f"{where}: unknown key(s) {unknown}; known: {sorted(_TOP_KEYS)}{hint}")
    for k in ("name", "rigid_body", "added_mass", "damping", "thruster", "sensors", "limits"):
        if k not in data:
            raise ConfigError(f"{where}: missing key '{k}'")
    am = dict(data["added_mass"])
    coriolis = am.pop("coriolis", False)
    if not isinstance(coriolis, bool):
        raise ConfigError(f"{where}.added_mass.coriolis: expected true or false")
    curves: dict[str, ThrustCurve] = {}
    for cname, table in (data.get("thrust_curve") or {}).items():
        curves[cname] = ThrustCurve.from_table(table, f"{where}.thrust_curve.{cname}")
    thr_tables = data["thruster"]
    if not isinstance(thr_tables, list):
        raise ConfigError(f"{where}.thruster: expected an array of tables ([[thruster]])")
    thrusters = tuple(config.from_dict(Thruster, t, f"{where}.thruster[{i}]") for i, t in enumerate(thr_tables))
    for t in thrusters:
        if t.curve and t.curve not in curves:
            shipped = _shipped_curve(t.curve)
            if shipped is None:
                raise ConfigError(f"{where}: thruster {t.name}: no thrust curve '{t.curve}' in the file "
                                  "nor shipped")
            curves[t.curve] = ThrustCurve.from_table(shipped, f"thrust_curves/{t.curve}.toml")
    try:
        return VehicleParams(
            name=str(data["name"]),
            dofs=tuple(data.get("dofs", DOF_NAMES)),
            rigid_body=config.from_dict(RigidBody, data["rigid_body"], f"{where}.rigid_body"),
            added_mass=Derivatives.from_table(am, f"{where}.added_mass", ("added",)),
            added_mass_coriolis=coriolis,
            damping=Derivatives.from_table(data["damping"], f"{where}.damping",
                                           ("linear", "quadratic", "product")),
            thrusters=thrusters,
            thrust_curves=tuple(curves.items()),
            sensors=config.from_dict(Sensors, data["sensors"], f"{where}.sensors"),
            limits=config.from_dict(Limits, data["limits"], f"{where}.limits"),
            ardusub_frame_config=data.get("ardusub_frame_config"),
            source=str(data.get("source", "")),
        )
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"{where}: {exc}") from None


def load_vehicle(path: str | Path | None = None, *, check: bool = True) -> VehicleParams:
    """Load a vehicle file or a shipped vehicle by name (default: MARES) and run the
    load-time checks of :func:`mares_logs.vehicle.checks.check_vehicle`."""
    from .checks import check_vehicle  # local: checks needs the model, which needs params

    p = resolve_vehicle_path(path)
    data = config.read_toml(p)
    data.setdefault("source", str(p))
    vp = vehicle_from_dict(data, str(p))
    if check:
        problems = check_vehicle(vp)
        if problems:
            raise ConfigError(f"{p}: " + "; ".join(problems))
    return vp
