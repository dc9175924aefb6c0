"""Reduced-order vertical-plane model of the vehicle (docs/method.md; paper eq. 3, 13).

    ν = [u, w, q]          body velocities: surge [m/s], heave [m/s, + down], pitch rate [rad/s]
    η = [z, θ]             depth [m, + down], pitch [rad, + nose up]
    f = [f_port, f_stbd, f_stern, f_bow]   thruster forces [N]; vertical ones + along +z_body

Kinematics (eq. 13, roll ≈ 0):  ż = −u sin θ + w cos θ,   θ̇ = q
Dynamics   (eq. 3):             M ν̇ = −C(ν)ν − D(ν)ν − g(θ) + P f

M, C, D, g in Fossen's form (Handbook of Marine Craft Hydrodynamics, 2011, ch. 6–7):

    M = [[m − X_u̇,   0,             m z_G        ],
         [0,         m − Z_ẇ,      −m x_G − Z_q̇ ],
         [m z_G,     −m x_G − M_ẇ,  I_y − M_q̇   ]]

    C(ν)ν = rigid-body Coriolis only, [m(wq − x_G q²), −m(uq + z_G q²), m(z_G w + x_G u) q];
            the added-mass part C_A is left out because the damping uses combined
            (lift + Munk) coefficients Z_uw, Z_uq, M_uw, M_uq (docs/method.md).

    −D(ν)ν = [X_uu u|u|,
              Z_w w + Z_ww w|w| + Z_qq q|q| + Z_uw u w + Z_uq u q,
              M_q q + M_qq q|q| + M_ww w|w| + M_uw u w + M_uq u q]

    g(θ) = [(W − B) sin θ, −(W − B) cos θ, (z_G W − z_B B) sin θ + (x_G W − x_B B) cos θ]

Allocation P (CHOICE, physical; docs/method.md): a vertical thruster at x_i gives heave force
f_i and pitch moment −x_i f_i; horizontal thrusters give surge force only (z_h ≈ 0):

    P = [[1, 1,  0,        0     ],
         [0, 0,  1,        1     ],
         [0, 0, −x_stern, −x_bow ]]

This module is the vertical-plane VIEW of the one 6-DOF model (:mod:`.model`): M, P and the
coefficients below are the surge/heave/pitch rows and columns of the 6-DOF M and B, and
:func:`generalized_force`, :func:`f_full`, :func:`f_reduced` and :func:`jacobian_reduced`
evaluate the 6-DOF equations with v = p = r = 0 and φ = ψ = 0. The paper's controllers
(eq. 20–26) read this view; nothing here writes the equations a second time (the
controllers' own nominal model, control/nominal.py, is checked against it by a test).

All functions are pure: they read a :class:`VerticalModel` (constants precomputed once
from :class:`~mares_logs.vehicle.params.VehicleParams`) and return new arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _kernels6 as K6
from .model import ReducedModel, SixDofModel
from .model import generalized_force as generalized_force6
from .model import restoring as restoring6
from .params import VehicleParams

# indices into the full simulation state x = [z, θ, u, w, q]
Z, THETA, U, W, Q = range(5)
# thruster order in f
PORT, STBD, STERN, BOW = range(4)


@dataclass(frozen=True)
class VerticalModel:
    """Constants of the vertical-plane model, derived once from the vehicle file."""

    params: VehicleParams
    six: SixDofModel  # the 6-DOF model this is a view of
    reduced: ReducedModel  # heave + pitch, u an input (the paper's estimator model)
    order: tuple[int, int, int, int]  # indices of port, stbd, stern, bow in the vehicle's thruster list
    m: float
    W: float  # weight [N]
    B: float  # buoyancy [N]
    x_G: float
    z_G: float
    x_B: float
    z_B: float
    M: np.ndarray  # 3×3 mass matrix incl. added mass
    M_inv: np.ndarray
    M_wq_inv: np.ndarray  # inverse of the heave/pitch 2×2 block (reduced model, u̇ = 0)
    P: np.ndarray  # 3×4 allocation
    # hydrodynamic derivatives (Fossen signs)
    X_uu: float
    Z_w: float
    Z_ww: float
    Z_qq: float
    Z_uw: float
    Z_uq: float
    M_q: float
    M_qq: float
    M_ww: float
    M_uw: float
    M_uq: float

    @classmethod
    def from_params(cls, p: VehicleParams) -> VerticalModel:
        rb, d = p.rigid_body, p.damping
        six = SixDofModel.from_params(p)
        names = p.thruster_names
        p.vertical_pair  # noqa: B018 -- raises a clear error when there is no stern/bow pair
        order = tuple(names.index(n) if n in names else -1 for n in ("port", "stbd", "stern", "bow"))
        M = mass_matrix(p, six)
        P = allocation(p, six)
        for a in (M, P):
            a.setflags(write=False)
        M_inv = np.linalg.inv(M)
        M_wq_inv = np.linalg.inv(M[1:, 1:])
        M_inv.setflags(write=False)
        M_wq_inv.setflags(write=False)
        return cls(
            params=p, six=six, reduced=ReducedModel.from_model(six, ("heave", "pitch")), order=order,
            m=rb.mass_kg, W=rb.W, B=rb.B, x_G=rb.x_G_m, z_G=rb.z_G_m, x_B=rb.x_B_m,
            z_B=rb.z_B_m, M=M, M_inv=M_inv, M_wq_inv=M_wq_inv, P=P,
            X_uu=d.get("X_uu"), Z_w=d.get("Z_w"), Z_ww=d.get("Z_ww"), Z_qq=d.get("Z_qq"), Z_uw=d.get("Z_uw"),
            Z_uq=d.get("Z_uq"), M_q=d.get("M_q"), M_qq=d.get("M_qq"), M_ww=d.get("M_ww"), M_uw=d.get("M_uw"),
            M_uq=d.get("M_uq"),
        )

    def thruster_vector(self, f4) -> np.ndarray:
        """Forces f = [port, stbd, stern, bow] as a vector in the vehicle's thruster order."""
        out = np.zeros(len(self.params.thrusters))
        for k, i in enumerate(self.order):
            if i >= 0:
                out[i] = f4[k]
        return out

    @property
    def x_stern(self) -> float:
        return self.params.vertical_pair.x_stern_m

    @property
    def x_bow(self) -> float:
        return self.params.vertical_pair.x_bow_m


# --- the matrices of eq. 3 -------------------------------------------------------------
_VP = [0, 2, 4]  # surge, heave, pitch rows/columns of the 6-DOF model


def mass_matrix(p: VehicleParams, six: SixDofModel | None = None) -> np.ndarray:
    """M = M_RB + M_A (3×3) for ν = [u, w, q]: the surge/heave/pitch block of the 6-DOF M."""
    six = six or SixDofModel.from_params(p)
    return np.array(six.M[np.ix_(_VP, _VP)])


def allocation(p: VehicleParams, six: SixDofModel | None = None) -> np.ndarray:
    """P (3×4) for f = [f_port, f_stbd, f_stern, f_bow]: the surge/heave/pitch rows of the
    6-DOF thruster matrix B (gains included), columns in that order (0 for a missing one)."""
    six = six or SixDofModel.from_params(p)
    names = p.thruster_names
    P = np.zeros((3, 4))
    for k, n in enumerate(("port", "stbd", "stern", "bow")):
        if n in names:
            P[:, k] = six.B[_VP, names.index(n)]
    return P


def restoring(theta: float, mdl: VerticalModel) -> np.ndarray:
    """g(θ) (3,): restoring forces and moment of weight and buoyancy (surge, heave, pitch rows
    of the 6-DOF g(η) at φ = 0)."""
    return restoring6(np.array([0.0, 0.0, 0.0, 0.0, theta, 0.0]), mdl.six)[_VP]


def _six(nu: np.ndarray, theta: float) -> tuple[np.ndarray, np.ndarray]:
    u, w, q = nu
    return np.array([0.0, 0.0, 0.0, 0.0, theta, 0.0]), np.array([u, 0.0, w, 0.0, q, 0.0])


def generalized_force(nu: np.ndarray, theta: float, f: np.ndarray, mdl: VerticalModel) -> np.ndarray:
    """Right-hand side of eq. 3: −C(ν)ν − D(ν)ν − g(θ) + P f (3,), from the 6-DOF model."""
    eta6, nu6 = _six(nu, theta)
    return generalized_force6(eta6, nu6, mdl.thruster_vector(f), mdl.six)[_VP]


def nu_dot(nu: np.ndarray, theta: float, f: np.ndarray, mdl: VerticalModel) -> np.ndarray:
    """ν̇ = M⁻¹(−C(ν)ν − D(ν)ν − g(θ) + P f)."""
    return mdl.M_inv @ generalized_force(nu, theta, f, mdl)


def f_full(t: float, x: np.ndarray, f: np.ndarray, mdl: VerticalModel) -> np.ndarray:
    """ẋ for the simulation state x = [z, θ, u, w, q] under thruster forces f (4,)."""
    z, theta, u, w, q = x
    nd = nu_dot(np.array([u, w, q]), theta, f, mdl)
    return np.array([-u * np.sin(theta) + w * np.cos(theta), q, nd[0], nd[1], nd[2]])


# --- reduced model for estimation: x = [z, θ, w, q], u given, u̇ = 0 ----------------------
def _reduced_inputs(u: float) -> np.ndarray:
    inp = np.zeros(12)
    inp[6] = u
    return inp


def f_reduced(x: np.ndarray, f_vert: np.ndarray, u: float, mdl: VerticalModel) -> np.ndarray:
    """ẋ for x = [z, θ, w, q] with surge speed u an input (u̇ = 0) and vertical forces
    f_vert = [f_stern, f_bow] [N]: the 6-DOF model reduced to heave + pitch (compiled kernel)."""
    P, R = K6.pack(mdl.six), K6.pack_reduced(mdl.reduced)
    out = np.empty(4)
    f = mdl.thruster_vector(np.array([0.0, 0.0, f_vert[0], f_vert[1]]))
    K6.reduced_derivative(np.asarray(x, dtype=float), f, np.zeros(2), _reduced_inputs(u), np.zeros(6), P, R, out)
    return out


def jacobian_reduced(
    x: np.ndarray, f_vert: np.ndarray, u: float, mdl: VerticalModel
) -> tuple[np.ndarray, np.ndarray]:
    """Jacobians of :func:`f_reduced`: (A = ∂ẋ/∂x (4×4), B = ∂ẋ/∂f_vert (4×2)), from the
    compiled 6-DOF reduced Jacobian."""
    P, R = K6.pack(mdl.six), K6.pack_reduced(mdl.reduced)
    A = np.empty((4, 4))
    K6.reduced_jacobian(np.asarray(x, dtype=float), _reduced_inputs(u), P, R, A)
    G = K6.input_matrix(P, R)
    Bm = np.zeros((4, 2))
    Bm[2:, 0] = G[:, mdl.order[2]]
    Bm[2:, 1] = G[:, mdl.order[3]]
    return A, Bm


# --- trim ---------------------------------------------------------------------------------
def trim_forces(mdl: VerticalModel, u: float = 0.0, theta: float = 0.0) -> np.ndarray:
    """Thruster forces f (4,) that hold ν = [u, 0, 0] at pitch θ exactly (ν̇ = 0).

    Surge: X_uu u|u| − (W − B) sin θ + f_port + f_stbd = 0 (shared equally);
    heave/pitch: the 2×2 vertical allocation balances restoring forces.
    """
    g = restoring(theta, mdl)
    f = np.zeros(4)
    fx = -(mdl.X_uu * u * abs(u)) + g[0]
    f[PORT] = f[STBD] = fx / 2
    # with w = q = 0 the heave/pitch damping, lift and Coriolis terms all vanish
    f[[STERN, BOW]] = np.linalg.solve(mdl.P[1:, 2:], g[1:])
    return f


def pitch_effectiveness(mdl: VerticalModel) -> np.ndarray:
    """S_q M⁻¹ P_vi for i = stern, bow [rad/s² per N] (eq. 26 divides by it)."""
    return (mdl.M_inv @ mdl.P)[2, [STERN, BOW]]
