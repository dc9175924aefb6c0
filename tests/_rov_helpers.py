"""TEST STUB ONLY — a minimal stand-in for the lead's vehicle file v2 and 6-DOF model
(contract-vehicle.md), so the ArduSub mixer, controller, loop and writers can be tested before
mares_logs.vehicle.model lands. Not shipped, not a model anyone should use: diagonal mass
and damping, no Coriolis. When the real model is on main, tests use it (see ``vehicle_and_dynamics``).

Geometry and numbers follow bluerov2.md §1.3 / §4 (VB Heavy set) roughly.
"""

from __future__ import annotations

import math
import types
from dataclasses import dataclass, field

import numpy as np

T200_PWM = (1100.0, 1200.0, 1300.0, 1400.0, 1460.0, 1464.0, 1536.0, 1540.0, 1600.0, 1700.0, 1800.0, 1900.0)
T200_12V = (-28.4, -19.1, -10.0, -3.1, -0.4, 0.0, 0.0, 0.4, 3.8, 12.6, 24.1, 36.4)
T200_16V = (-39.9, -26.6, -14.1, -4.7, -0.7, 0.0, 0.0, 0.8, 5.9, 17.8, 33.5, 51.5)


@dataclass(frozen=True)
class StubCurve:
    """T200 PWM → N at 12 V and 16 V, linear in voltage (bluerov2.md §3)."""

    def force(self, pwm_us, voltage_v=None):
        v = 16.0 if voltage_v is None else float(np.clip(voltage_v, 12.0, 16.0))
        a = (v - 12.0) / 4.0
        f = (1 - a) * np.asarray(T200_12V) + a * np.asarray(T200_16V)
        return np.interp(pwm_us, T200_PWM, f)


@dataclass(frozen=True)
class StubThruster:
    name: str
    position_m: tuple
    direction: tuple
    max_forward_n: float = 51.5
    max_reverse_n: float = 39.9
    time_constant_s: float = 0.1
    curve: str = "t200"
    motor: int = 0
    gain: float = 1.0


@dataclass(frozen=True)
class StubRigidBody:
    mass_kg: float = 13.5
    rho_kg_m3: float = 1000.0
    g_m_s2: float = 9.81
    buoyancy_margin_n: float = -1.0
    r_G_m: tuple = (0.0, 0.0, 0.0)
    r_B_m: tuple = (0.0, 0.0, -0.01)
    inertia_kg_m2: tuple = (0.26, 0.23, 0.37)
    height_m: float = 0.254

    @property
    def W(self):
        return self.mass_kg * self.g_m_s2

    @property
    def B(self):
        return self.W + self.buoyancy_margin_n


@dataclass(frozen=True)
class StubSensors:
    depth_position_m: tuple = (-0.1, 0.0, -0.05)
    depth_rate_hz: float = 10.0
    depth_sigma_m: float = 0.005
    ahrs_rate_hz: float = 50.0
    pitch_sigma_rad: float = 0.0035
    pitch_rate_sigma_rad_s: float = 0.00087
    roll_sigma_rad: float | None = None
    yaw_sigma_rad: float | None = None
    rate_sigma_rad_s: float | None = None


@dataclass(frozen=True)
class StubVehicle:
    name: str
    thrusters: tuple
    ardusub_frame_config: int
    rigid_body: StubRigidBody = field(default_factory=StubRigidBody)
    sensors: StubSensors = field(default_factory=StubSensors)
    source: str = ""

    def curve(self, name):
        return StubCurve()

    def thruster(self, name):
        return next(t for t in self.thrusters if t.name == name)


S = 1 / math.sqrt(2)
HORIZONTAL = ((0.156, 0.111, 0.085, -S, S), (0.156, -0.111, 0.085, -S, -S),
              (-0.156, 0.111, 0.085, S, S), (-0.156, -0.111, 0.085, S, -S))


def stub_vehicle(frame_config: int) -> StubVehicle:
    # BlueROV2: Gazebo geometry (BLUE, FRD), horizontals at the CG height, CB 4.9 cm above the CG;
    # Heavy: VB geometry (horizontals 8.5 cm below the CG), CB 1 cm above
    zh = 0.0 if frame_config == 1 else 0.085
    ths = [StubThruster(f"m{i + 1}", (x, y, zh), (dx, dy, 0.0), motor=i + 1)
           for i, (x, y, z, dx, dy) in enumerate(HORIZONTAL)]
    vert = ((0.0, 0.109, -0.077), (0.0, -0.109, -0.077)) if frame_config == 1 else \
        ((0.120, 0.218, 0.0), (0.120, -0.218, 0.0), (-0.120, 0.218, 0.0), (-0.120, -0.218, 0.0))
    ths += [StubThruster(f"m{5 + i}", p, (0.0, 0.0, 1.0), motor=5 + i) for i, p in enumerate(vert)]
    rb = StubRigidBody(mass_kg=11.5, r_B_m=(0.0, 0.0, -0.049)) if frame_config == 1 else StubRigidBody()
    return StubVehicle("STUB BlueROV2" + (" Heavy" if frame_config == 2 else ""), tuple(ths), frame_config,
                       rigid_body=rb)


@dataclass(frozen=True)
class StubModel:
    params: object
    W: float
    B_n: float
    r_G: np.ndarray
    r_B: np.ndarray
    M_RB: np.ndarray
    M_A: np.ndarray
    M: np.ndarray
    M_inv: np.ndarray
    B: np.ndarray
    damping_values: np.ndarray  # [linear (6), quadratic (6)], Fossen signs (negative)

    @classmethod
    def from_params(cls, p):
        rb = p.rigid_body
        M_RB = np.diag([rb.mass_kg] * 3 + list(rb.inertia_kg_m2))
        M_A = np.diag([6.36, 7.12, 18.68, 0.189, 0.135, 0.222])
        cols = []
        for t in p.thrusters:
            d, r = np.asarray(t.direction), np.asarray(t.position_m)
            cols.append(np.concatenate([d, np.cross(r, d)]))
        damp = -np.array([13.7, 0.0, 33.0, 0.0, 0.8, 0.0, 141.0, 217.0, 190.0, 1.19, 0.47, 1.5])
        M = M_RB + M_A
        return cls(p, rb.W, rb.B, np.asarray(rb.r_G_m, float), np.asarray(rb.r_B_m, float), M_RB, M_A, M,
                   np.linalg.inv(M), np.array(cols).T, damp)


def _state_derivative(x12, f_eff, mdl, tau_ext=None, buoyancy_scale=1.0):
    eta, nu = x12[:6], x12[6:]
    phi, th, psi = eta[3], eta[4], eta[5]
    cph, sph, cth, sth, cps, sps = math.cos(phi), math.sin(phi), math.cos(th), math.sin(th), math.cos(psi), \
        math.sin(psi)
    R = np.array([[cps * cth, -sps * cph + cps * sth * sph, sps * sph + cps * cph * sth],
                  [sps * cth, cps * cph + sph * sth * sps, -cps * sph + sth * sps * cph],
                  [-sth, cth * sph, cth * cph]])
    T = np.array([[1.0, sph * sth / cth, cph * sth / cth], [0.0, cph, -sph], [0.0, sph / cth, cph / cth]])
    W, B = mdl.W, mdl.B_n * buoyancy_scale
    xg, yg, zg = mdl.r_G
    xb, yb, zb = mdl.r_B
    g = np.array([(W - B) * sth, -(W - B) * cth * sph, -(W - B) * cth * cph,
                  -(yg * W - yb * B) * cth * cph + (zg * W - zb * B) * cth * sph,
                  (zg * W - zb * B) * sth + (xg * W - xb * B) * cth * cph,
                  -(xg * W - xb * B) * cth * sph - (yg * W - yb * B) * sth])
    dv = mdl.damping_values
    tau = dv[:6] * nu + dv[6:] * nu * np.abs(nu) - g + mdl.B @ f_eff
    if tau_ext is not None:
        tau = tau + tau_ext
    return np.concatenate([R @ nu[:3], T @ nu[3:], mdl.M_inv @ tau])


STUB_DYNAMICS = types.SimpleNamespace(SixDofModel=StubModel, state_derivative=_state_derivative)


def vehicle_and_dynamics(name: str):
    """(vehicle, dynamics) for 'bluerov2' / 'bluerov2_heavy': the real ones once the lead's
    vehicle file v2 and mares_logs.vehicle.model have landed, else the TEST STUB above."""
    try:
        from mares_logs.vehicle import model
        from mares_logs.vehicle.params import load_vehicle

        return load_vehicle(name), model
    except Exception:  # noqa: BLE001 - any failure means "not landed yet"
        return stub_vehicle(1 if name == "bluerov2" else 2), STUB_DYNAMICS
