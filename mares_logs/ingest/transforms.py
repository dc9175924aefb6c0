"""Unit transforms applied at ingest (pure functions on numpy arrays).

Frame conventions (docs/method.md, :mod:`mares_logs.frame.columns`): Earth frame NED (z down),
body frame FRD (x forward, y starboard, z down), Euler angles ZYX (yaw ψ, pitch θ,
roll φ): θ > 0 nose up, φ > 0 starboard down, ψ > 0 clockwise seen from above from North.

Quaternion conventions
----------------------
A quaternion ``(x, y, z, w)`` (ROS order; ``w`` is the scalar part) rotates body vectors
into the world frame: ``v_world = R(q) v_body``. Two frame pairs are supported:

* ``"ned"``: world NED, body FRD (ArduPilot, PX4, MAVLink ``ATTITUDE_QUATERNION``).
  The ZYX Euler angles of ``R`` are the frame's roll/pitch/yaw directly.
* ``"enu"``: world ENU, body FLU (ROS REP-103: ``sensor_msgs/Imu``, ``nav_msgs/Odometry``,
  ``geometry_msgs/PoseStamped``). Converted first, exactly, by
  ``R_ned_frd = A · R_enu_flu · B`` with ``A`` (ENU→NED: N = y, E = x, D = −z) and
  ``B = diag(1, −1, −1)`` (FRD→FLU). The result equals φ_ned = φ_enu,
  θ_ned = −θ_enu (a ROS pitch > 0 is nose DOWN), ψ_ned = π/2 − ψ_enu (wrapped to (−π, π]).

Body rates follow the same axes: a ROS ``angular_velocity.y`` (FLU, about the left axis)
is −q (FRD), so a mapping gives it ``sign = -1``.
"""

from __future__ import annotations

import numpy as np

#: ENU -> NED vector components (N = E_y... i.e. [N, E, D] = [y, x, -z]).
_A_ENU_TO_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
#: FRD -> FLU body vector components.
_B_FRD_TO_FLU = np.diag([1.0, -1.0, -1.0])

QUATERNION_FRAMES = ("ned", "enu")


def scale_offset(x: np.ndarray, scale: float = 1.0, offset: float = 0.0) -> np.ndarray:
    """value = raw · scale + offset (e.g. hPa → Pa: scale 100; mm → m: scale 0.001)."""
    return np.asarray(x, dtype=float) * scale + offset


def deg_to_rad(x: np.ndarray) -> np.ndarray:
    return np.deg2rad(np.asarray(x, dtype=float))


def negate(x: np.ndarray) -> np.ndarray:
    """Sign flip, e.g. altitude (+ up) → depth (+ down)."""
    return -np.asarray(x, dtype=float)


def surface_pressure_auto(p_pa: np.ndarray, n_samples: int = 10) -> float:
    """Surface pressure p0 [Pa] as the median of the first ``n_samples`` finite samples.

    Assumes the log starts with the vehicle at the surface (the usual case: logging starts
    before the dive). When it does not, give ``surface_pressure_pa`` explicitly.
    """
    p = np.asarray(p_pa, dtype=float)
    p = p[np.isfinite(p) & (p > 0)]  # a 0 / negative reading is a dead sensor, not the surface
    if p.size == 0:
        return float("nan")
    return float(np.median(p[: max(1, int(n_samples))]))


#: plausibility of a depth sensor's pressure p [Pa] against its surface reference p0: more
#: than ~3 m of water below the surface reference (30 kPa: more than any weather or
#: altitude change during a dive) or deeper than the deepest ocean is not a reading; nor is
#: p <= 0 for an absolute sensor (p0 above that margin). Dropped and counted, never turned
#: into "depth -10 m".
ABOVE_SURFACE_PA = 30e3
PRESSURE_MAX_PA = 1.3e8


def plausible_pressure(p_pa: np.ndarray, p0_pa: float) -> np.ndarray:
    """Mask of the pressure samples that can be real readings (see :data:`ABOVE_SURFACE_PA`)."""
    p = np.asarray(p_pa, dtype=float)
    ok = np.isfinite(p) & (p >= p0_pa - ABOVE_SURFACE_PA) & (p <= PRESSURE_MAX_PA)
    if p0_pa > ABOVE_SURFACE_PA:
        ok &= p > 0
    return ok


def pressure_to_depth(p_pa: np.ndarray, rho_kg_m3: float, g_m_s2: float, p0_pa: float) -> np.ndarray:
    """Hydrostatic depth z = (p − p0) / (ρ g) [m], + down (absolute pressure p, p0 in Pa)."""
    return (np.asarray(p_pa, dtype=float) - p0_pa) / (rho_kg_m3 * g_m_s2)


def pwm_to_force(pwm_us: np.ndarray, curve) -> np.ndarray:
    """Thruster force [N] from ESC pulse width [µs] through ``curve`` (a
    :class:`mares_logs.vehicle.params.ThrustCurve`: piecewise linear, clipped at its ends)."""
    return np.asarray(curve.force(np.asarray(pwm_us, dtype=float)), dtype=float)


def quaternion_to_matrix(x, y, z, w) -> np.ndarray:
    """Rotation matrices (N, 3, 3), body → world, from (normalised) quaternions.

    A zero or non-finite quaternion gives a NaN matrix (counted as invalid upstream).
    """
    q = np.stack([np.asarray(a, dtype=float) for a in (x, y, z, w)], axis=-1)
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        q = np.where(norm > 1e-9, q / norm, np.nan)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    R = np.empty(x.shape + (3, 3))
    R[..., 0, 0] = 1 - 2 * (y * y + z * z)
    R[..., 0, 1] = 2 * (x * y - z * w)
    R[..., 0, 2] = 2 * (x * z + y * w)
    R[..., 1, 0] = 2 * (x * y + z * w)
    R[..., 1, 1] = 1 - 2 * (x * x + z * z)
    R[..., 1, 2] = 2 * (y * z - x * w)
    R[..., 2, 0] = 2 * (x * z - y * w)
    R[..., 2, 1] = 2 * (y * z + x * w)
    R[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def enu_flu_to_ned_frd(R_enu_flu: np.ndarray) -> np.ndarray:
    """R_ned_frd = A · R_enu_flu · B (REP-103 ENU/FLU → NED/FRD)."""
    return _A_ENU_TO_NED @ R_enu_flu @ _B_FRD_TO_FLU


def matrix_to_euler_zyx(R: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """ZYX Euler angles (roll φ, pitch θ, yaw ψ) [rad] of body → world matrices."""
    roll = np.arctan2(R[..., 2, 1], R[..., 2, 2])
    pitch = np.arcsin(np.clip(-R[..., 2, 0], -1.0, 1.0))
    yaw = np.arctan2(R[..., 1, 0], R[..., 0, 0])
    return roll, pitch, yaw


def quaternion_to_euler(x, y, z, w, frame: str = "ned") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(roll φ, pitch θ, yaw ψ) in NED/FRD [rad] from quaternions given in ``frame``
    (``"ned"``: NED/FRD, ``"enu"``: ROS ENU/FLU); see the module docstring."""
    if frame not in QUATERNION_FRAMES:
        raise ValueError(f"quaternion frame must be one of {QUATERNION_FRAMES}, got {frame!r}")
    R = quaternion_to_matrix(x, y, z, w)
    if frame == "enu":
        R = enu_flu_to_ned_frd(R)
    return matrix_to_euler_zyx(R)


def euler_to_quaternion(roll, pitch, yaw) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(x, y, z, w) of ZYX Euler angles (same frame pair in and out); used by tests and
    the simulator's writers."""
    cr, sr = np.cos(np.asarray(roll) / 2), np.sin(np.asarray(roll) / 2)
    cp, sp = np.cos(np.asarray(pitch) / 2), np.sin(np.asarray(pitch) / 2)
    cy, sy = np.cos(np.asarray(yaw) / 2), np.sin(np.asarray(yaw) / 2)
    w = cr * cp * cy + sr * sp * sy
    x = sr * cp * cy - cr * sp * sy
    y = cr * sp * cy + sr * cp * sy
    z = cr * cp * sy - sr * sp * cy
    return x, y, z, w


def wrap_pi(a: np.ndarray) -> np.ndarray:
    """Angle wrapped to (−π, π]."""
    return -((-np.asarray(a, dtype=float) + np.pi) % (2 * np.pi) - np.pi)
