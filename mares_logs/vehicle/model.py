"""The one 6-DOF vehicle model (Fossen, Handbook of Marine Craft Hydrodynamics and Motion
Control, 2011, ch. 2–7), for any thruster layout; docs/model.md derives it.

    η = [x, y, z, φ, θ, ψ]   NED position [m] and Euler angles [rad] (φ + starboard down,
                              θ + nose up, ψ + clockwise from above)
    ν = [u, v, w, p, q, r]   body velocities (FRD) [m/s, rad/s]

    η̇ = J(η) ν                                                      (Fossen 2.40)
    M ν̇ + C(ν) ν + D(ν) ν + g(η) = B diag(g_i) f_eff + τ_ext         (Fossen 7.190, paper eq. 3)

- M = M_RB + M_A (6×6): M_RB = [[m I, −m S(r_G)], [m S(r_G), I_O]] (Fossen 3.44), M_A = −[F_ȧ]
  from the file's added-mass derivatives.
- C(ν)ν = C_RB(ν)ν (+ C_A(ν)ν when the file says ``added_mass.coriolis = true``), in the
  velocity-independent parametrisation of Fossen 3.57 and 6.43:
    C_RB ν = [m ω×v − m ω×(r_G×ω) ;  m r_G×(ω×v) − (I_O ω)×ω]
    C_A ν  = [−a₁×ω ; −a₁×v − a₂×ω],   [a₁; a₂] = M_A ν
- −D(ν)ν = Σ over the file's damping derivatives of c·ν_a (linear), c·ν_a|ν_a| (quadratic),
  c·ν_a·ν_b (product); Fossen signs, so damping derivatives are negative.
- g(η): restoring forces of weight W at r_G and buoyancy B at r_B (Fossen 4.6).
- B (6×N): column i = [d_i ; r_i × d_i] for thruster i at r_i pushing along d_i, times the
  thruster's gain g_i. Derived from the thruster list, never written by hand.

The reduced model for estimation (:class:`ReducedModel`) keeps the file's modelled DOFs S:
state x = [pose coordinates of S (z for heave, φ roll, θ pitch, ψ yaw, in that order) ; ν_S];
the other velocities and angles are inputs held over a step, with their accelerations
ν̇_in (0 unless given):  ν̇_S = M_SS⁻¹ (τ_S − M_{S,in} ν̇_in). For MARES (heave + pitch)
x = [z, θ, w, q] with u an input: the paper's eq. 3 and 13.

This module is the readable reference (numpy, matrices as in the book). The simulator, the
EKF and the diagnosis run the compiled kernels of :mod:`._kernels6`, which implement the same
equations; tests/test_vehicle_model6.py checks that both agree and that the compiled
Jacobian equals finite differences for every shipped vehicle.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .params import DOF_NAMES, VehicleParams

#: pose coordinate (index into η) of each DOF modelled by the reduced model; surge and sway
#: have none (x, y are not observed by a depth sensor and an AHRS)
POSE_OF_DOF = {2: 2, 3: 3, 4: 4, 5: 5}
POSE_NAMES = {2: "z_m", 3: "phi_rad", 4: "theta_rad", 5: "psi_rad"}
VEL_NAMES = ("u_mps", "v_mps", "w_mps", "p_rad_s", "q_rad_s", "r_rad_s")


def skew(a: np.ndarray) -> np.ndarray:
    """S(a) with S(a) b = a × b."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


@dataclass(frozen=True)
class SixDofModel:
    """Constant matrices of the 6-DOF model, derived once from a vehicle file."""

    params: VehicleParams
    m: float
    W: float
    B_n: float  # buoyancy [N]
    r_G: np.ndarray
    r_B: np.ndarray
    I_O: np.ndarray  # inertia about the origin (3×3)
    M_RB: np.ndarray
    M_A: np.ndarray
    M: np.ndarray
    M_inv: np.ndarray
    B: np.ndarray  # 6×N thruster configuration matrix (gains included)
    names: tuple[str, ...]
    damping_rows: np.ndarray  # (n_terms, 4) int: row, a, b, kind (0 linear, 1 quadratic, 2 product)
    damping_values: np.ndarray
    added_mass_coriolis: bool

    @classmethod
    def from_params(cls, p: VehicleParams) -> SixDofModel:
        rb = p.rigid_body
        m = rb.mass_kg
        r_G = np.asarray(rb.r_G_m, dtype=float)
        r_B = np.asarray(rb.r_B_m, dtype=float)
        Ixx, Iyy, Izz = rb.inertia_kg_m2
        Ixy, Ixz, Iyz = rb.inertia_products_kg_m2
        I_O = np.array([[Ixx, -Ixy, -Ixz], [-Ixy, Iyy, -Iyz], [-Ixz, -Iyz, Izz]], dtype=float)
        M_RB = np.zeros((6, 6))
        M_RB[:3, :3] = m * np.eye(3)
        M_RB[:3, 3:] = -m * skew(r_G)
        M_RB[3:, :3] = m * skew(r_G)
        M_RB[3:, 3:] = I_O
        M_A = np.zeros((6, 6))
        for d in p.added_mass.terms:
            M_A[d.row, d.a] -= d.value
        M = M_RB + M_A
        B = thruster_matrix(p)
        kinds = {"linear": 0, "quadratic": 1, "product": 2}
        rows = np.array([[d.row, d.a, d.b, kinds[d.kind]] for d in p.damping.terms], dtype=np.int64).reshape(-1, 4)
        vals = np.array([d.value for d in p.damping.terms], dtype=float)
        arrays = dict(r_G=r_G, r_B=r_B, I_O=I_O, M_RB=M_RB, M_A=M_A, M=M, M_inv=np.linalg.inv(M), B=B,
                      damping_rows=rows, damping_values=vals)
        for a in arrays.values():
            a.setflags(write=False)
        return cls(params=p, m=m, W=rb.W, B_n=rb.B, names=p.thruster_names,
                   added_mass_coriolis=p.added_mass_coriolis, **arrays)


def thruster_matrix(p: VehicleParams) -> np.ndarray:
    """B (6×N): column i = g_i [d_i ; r_i × d_i] (force and moment of a unit force)."""
    cols = []
    for t in p.thrusters:
        d = np.asarray(t.direction, dtype=float)
        d = d / np.linalg.norm(d)
        r = np.asarray(t.position_m, dtype=float)
        cols.append(t.gain * np.concatenate([d, np.cross(r, d)]))
    return np.array(cols).T


# --- the terms of the equation of motion (reference) -----------------------------------------
def coriolis_times_nu(nu: np.ndarray, mdl: SixDofModel) -> np.ndarray:
    """C(ν)ν = C_RB(ν)ν (+ C_A(ν)ν), Fossen 3.57 / 6.43."""
    v, w = nu[:3], nu[3:]
    m, rg = mdl.m, mdl.r_G
    out = np.concatenate([m * np.cross(w, v) - m * np.cross(w, np.cross(rg, w)),
                          m * np.cross(rg, np.cross(w, v)) - np.cross(mdl.I_O @ w, w)])
    if mdl.added_mass_coriolis:
        a = mdl.M_A @ nu
        out = out + np.concatenate([-np.cross(a[:3], w), -np.cross(a[:3], v) - np.cross(a[3:], w)])
    return out


def damping_force(nu: np.ndarray, mdl: SixDofModel) -> np.ndarray:
    """−D(ν)ν: the hydrodynamic damping/lift force vector from the file's derivatives."""
    out = np.zeros(6)
    for (row, a, b, kind), c in zip(mdl.damping_rows, mdl.damping_values):
        if kind == 0:
            out[row] += c * nu[a]
        elif kind == 1:
            out[row] += c * nu[a] * abs(nu[a])
        else:
            out[row] += c * nu[a] * nu[b]
    return out


def restoring(eta: np.ndarray, mdl: SixDofModel, buoyancy_scale: float = 1.0) -> np.ndarray:
    """g(η), Fossen 4.6, with buoyancy B·buoyancy_scale (partly surfaced hull)."""
    phi, th = eta[3], eta[4]
    sph, cph, sth, cth = np.sin(phi), np.cos(phi), np.sin(th), np.cos(th)
    W, B = mdl.W, mdl.B_n * buoyancy_scale
    xg, yg, zg = mdl.r_G
    xb, yb, zb = mdl.r_B
    return np.array([
        (W - B) * sth,
        -(W - B) * cth * sph,
        -(W - B) * cth * cph,
        -(yg * W - yb * B) * cth * cph + (zg * W - zb * B) * cth * sph,
        (zg * W - zb * B) * sth + (xg * W - xb * B) * cth * cph,
        -(xg * W - xb * B) * cth * sph - (yg * W - yb * B) * sth,
    ])


def kinematics(eta: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """η̇ = J(η) ν (Fossen 2.40, zyx Euler angles)."""
    phi, th, psi = eta[3], eta[4], eta[5]
    cph, sph, cth, sth, cps, sps = np.cos(phi), np.sin(phi), np.cos(th), np.sin(th), np.cos(psi), np.sin(psi)
    R = np.array([
        [cps * cth, -sps * cph + cps * sth * sph, sps * sph + cps * cph * sth],
        [sps * cth, cps * cph + sph * sth * sps, -cps * sph + sth * sps * cph],
        [-sth, cth * sph, cth * cph],
    ])
    T = np.array([
        [1.0, sph * sth / cth, cph * sth / cth],
        [0.0, cph, -sph],
        [0.0, sph / cth, cph / cth],
    ])
    return np.concatenate([R @ nu[:3], T @ nu[3:]])


def generalized_force(eta, nu, f_eff, mdl: SixDofModel, tau_ext=None, buoyancy_scale: float = 1.0) -> np.ndarray:
    """τ = −C(ν)ν − D(ν)ν − g(η) + B f_eff + τ_ext (6,)."""
    nu = np.asarray(nu, dtype=float)
    tau = (-coriolis_times_nu(nu, mdl) + damping_force(nu, mdl) - restoring(np.asarray(eta, float), mdl, buoyancy_scale)
           + mdl.B @ np.asarray(f_eff, dtype=float))
    if tau_ext is not None:
        tau = tau + np.asarray(tau_ext, dtype=float)
    return tau


def state_derivative(x12, f_eff, mdl: SixDofModel, tau_ext=None, buoyancy_scale: float = 1.0) -> np.ndarray:
    """ẋ for x = [η, ν] (12,): kinematics and M ν̇ = τ."""
    x12 = np.asarray(x12, dtype=float)
    eta, nu = x12[:6], x12[6:]
    return np.concatenate([kinematics(eta, nu),
                           mdl.M_inv @ generalized_force(eta, nu, f_eff, mdl, tau_ext, buoyancy_scale)])


# --- the reduced model (estimation, diagnosis) ------------------------------------------------
@dataclass(frozen=True)
class ReducedModel:
    """The modelled DOFs S of a vehicle file: x = [pose coords of S ; ν_S]."""

    full: SixDofModel
    dofs: np.ndarray  # ν indices of S (sorted)
    pose: np.ndarray  # η indices of the pose coordinates in x
    M_SS_inv: np.ndarray
    M_S_in: np.ndarray  # M[S, not S]
    others: np.ndarray  # ν indices not in S

    @classmethod
    def from_model(cls, mdl: SixDofModel, dofs=None) -> ReducedModel:
        if dofs is None:
            dofs = mdl.params.dof_indices
        S = np.array(sorted(DOF_NAMES.index(d) if isinstance(d, str) else int(d) for d in dofs), dtype=np.int64)
        pose = np.array([POSE_OF_DOF[i] for i in S if i in POSE_OF_DOF], dtype=np.int64)
        others = np.array([i for i in range(6) if i not in S], dtype=np.int64)
        M = mdl.M
        arrays = dict(dofs=S, pose=pose, M_SS_inv=np.linalg.inv(M[np.ix_(S, S)]),
                      M_S_in=M[np.ix_(S, others)].copy(), others=others)
        for a in arrays.values():
            a.setflags(write=False)
        return cls(full=mdl, **arrays)

    @property
    def n_pose(self) -> int:
        return int(self.pose.size)

    @property
    def n(self) -> int:
        return int(self.pose.size + self.dofs.size)

    @property
    def state_names(self) -> tuple[str, ...]:
        return tuple(POSE_NAMES[int(i)] for i in self.pose) + tuple(VEL_NAMES[int(i)] for i in self.dofs)

    def expand(self, x: np.ndarray, inputs12: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Full (η, ν) from the reduced state and the held inputs (12,) for the rest."""
        full = np.array(inputs12, dtype=float)
        full[self.pose] = x[: self.n_pose]
        full[6 + self.dofs] = x[self.n_pose: self.n]
        return full[:6], full[6:]


def reduced_derivative(x, f_eff, red: ReducedModel, inputs12, inputs_dot=None, bias=None,
                       tau_ext=None, buoyancy_scale: float = 1.0) -> np.ndarray:
    """ẋ of the reduced model (reference): pose rows of J(η)ν, ν̇_S = M_SS⁻¹ (τ_S + b − M_S,in ν̇_in)."""
    eta, nu = red.expand(np.asarray(x, dtype=float), inputs12)
    tau = generalized_force(eta, nu, f_eff, red.full, tau_ext, buoyancy_scale)[red.dofs]
    if bias is not None:
        tau = tau + np.asarray(bias, dtype=float)
    if inputs_dot is not None and red.others.size:
        tau = tau - red.M_S_in @ np.asarray(inputs_dot, dtype=float)[red.others]
    return np.concatenate([kinematics(eta, nu)[red.pose], red.M_SS_inv @ tau])
