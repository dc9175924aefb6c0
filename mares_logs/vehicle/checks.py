"""Load-time consistency checks of a vehicle file, per modelled DOF (docs/vehicle-file.md)."""

from __future__ import annotations

import numpy as np

from .model import SixDofModel, restoring
from .params import DOF_NAMES, VehicleParams

#: |S_q M⁻¹ P_vi| below this [rad/s² per N] makes the one-thruster law (eq. 26) ill-posed.
MIN_PITCH_EFFECTIVENESS = 1e-3
#: a B-matrix entry below this [N or N·m per N] counts as "no effect"
MIN_EFFECT = 1e-6


def unmonitored_thrusters(vp: VehicleParams, six: SixDofModel | None = None) -> tuple[str, ...]:
    """Thrusters with no effect on any modelled DOF: the estimator cannot see them (e.g. the
    MARES horizontal thrusters when only heave and pitch are modelled)."""
    six = six or SixDofModel.from_params(vp)
    S = list(vp.dof_indices)
    return tuple(n for i, n in enumerate(vp.thruster_names) if np.all(np.abs(six.B[S, i]) < MIN_EFFECT))


def unactuated_dofs(vp: VehicleParams, six: SixDofModel | None = None) -> tuple[str, ...]:
    """Modelled DOFs no thruster acts on (their trim is the vehicle's own)."""
    six = six or SixDofModel.from_params(vp)
    return tuple(DOF_NAMES[i] for i in vp.dof_indices if np.all(np.abs(six.B[i, :]) < MIN_EFFECT))


def trim_thrust(vp: VehicleParams, six: SixDofModel | None = None) -> np.ndarray:
    """Thruster forces [N] (vehicle order) that hold the vehicle still, level, on the modelled
    DOFs: B_S f = g_S(0), minimum norm within the force limits (bounded least squares)."""
    six = six or SixDofModel.from_params(vp)
    S = list(vp.dof_indices)
    g = restoring(np.zeros(6), six)[S]
    B = six.B[S, :]
    f = np.linalg.lstsq(B, g, rcond=None)[0]
    lo = np.array([-t.max_reverse_n for t in vp.thrusters])
    hi = np.array([t.max_forward_n for t in vp.thrusters])
    if np.all(f >= lo - 1e-9) and np.all(f <= hi + 1e-9):
        return f
    from scipy.optimize import lsq_linear  # only when the unbounded answer breaks a limit

    return lsq_linear(B, g, bounds=(lo, hi)).x


def check_vehicle(p: VehicleParams) -> list[str]:
    """Problems with the vehicle file, as messages (empty when consistent)."""
    out: list[str] = []
    six = SixDofModel.from_params(p)
    M = six.M
    if not np.all(np.isfinite(M)):
        out.append("mass matrix M has non-finite entries")
        return out
    if not np.allclose(M, M.T, atol=1e-9):
        bad = [(DOF_NAMES[i], DOF_NAMES[j]) for i in range(6) for j in range(i + 1, 6)
               if abs(M[i, j] - M[j, i]) > 1e-9]
        out.append(f"mass matrix M is not symmetric (added-mass cross terms must match: {bad})")
    eig = np.linalg.eigvalsh((M + M.T) / 2)
    if eig.min() <= 0:
        out.append(f"mass matrix M is not positive definite (eigenvalues {np.round(eig, 4).tolist()})")
        return out
    for i, t in enumerate(p.thrusters):
        if np.all(np.abs(six.B[:, i]) < MIN_EFFECT):
            out.append(f"thruster {t.name} has no effect on any DOF (zero column of B)")
    S = list(p.dof_indices)
    BS = six.B[S, :]
    # a modelled DOF no thruster moves (a BlueROV2's pitch) is allowed: restoring forces and
    # coupling drive it and its measurements inform the others (unactuated_dofs lists them)
    # trim: every modelled DOF's restoring load held within the force limits
    f = trim_thrust(p, six)
    res = BS @ f - restoring(np.zeros(6), six)[S]
    for k, i in enumerate(S):
        if np.all(np.abs(BS[k]) < MIN_EFFECT):
            continue  # unactuated: the vehicle trims itself in it (a CG offset would show as a bias)
        if abs(res[k]) > 1e-3 * max(1.0, abs(six.W - six.B_n)):
            out.append(f"trim not reachable in {DOF_NAMES[i]}: the thrusters leave {res[k]:+.2f} "
                       f"{'N' if i < 3 else 'N·m'} of the restoring load unbalanced within their limits")
    if p.has_vertical_pair and {"heave", "pitch"} <= set(p.dofs):
        from .dynamics import VerticalModel, pitch_effectiveness  # local: dynamics imports this module's siblings

        eff = pitch_effectiveness(VerticalModel.from_params(p))
        for name, e in zip(("stern", "bow"), eff):
            if abs(e) < MIN_PITCH_EFFECTIVENESS:
                out.append(f"{name} thruster has almost no pitch effect (S_q M⁻¹ P_v = {e:.2e} rad/s²/N): "
                           "one-thruster control would be singular")
    return out
