"""The corrections a healthy dive can calibrate, per measured and modelled DOF, and how each
one changes a vehicle file (docs/calibration.md §2).

For DOF j (row j of M ν̇ = τ, F = XYZKMN[j], a = uvwpqr[j]):

    added mass      F_adot      M_jj = M_RB,jj − F_adot            (≤ 0 in Fossen's signs)
    linear damping  F_a         τ_j ∋ F_a · ν_j                     (≤ 0)
    quadratic       F_aa        τ_j ∋ F_aa · ν_j |ν_j|              (≤ 0)
    heave           buoyancy_margin_n   B − W [N]                   (g(η), Fossen 4.6)
    roll / pitch    r_B y / x   trim moments −(y_G W − y_B B) cθcφ, −(x_G W − x_B B) cθcφ
    roll and pitch  r_B z       righting arms (z_G W − z_B B) sin φ, sin θ
    thrust scale    per group   gains of the vertical (|d_z| > 0.5) or horizontal thrusters

Each is a plain number in the vehicle file; :func:`apply` writes a value set into a copy of
the vehicle (absent derivatives are added with the file's unit-suffix convention).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ...vehicle import VehicleParams
from ...vehicle.params import Derivatives, parse_derivative
from .config import CalibrateConfig

FORCES, VELS = "XYZKMN", "uvwpqr"
DOF_LABEL = ("surge", "sway", "heave", "roll", "pitch", "yaw")
_SUFFIX = {("added", False): "kg", ("added", True): "kg_m2", ("linear", False): "kg_s",
           ("linear", True): "kg_m2_s", ("quadratic", False): "kg_m", ("quadratic", True): "kg_m2"}
_UNIT = {("added", False): "kg", ("added", True): "kg·m²", ("linear", False): "kg/s",
         ("linear", True): "kg·m²/s", ("quadratic", False): "kg/m", ("quadratic", True): "kg·m²"}


@dataclass(frozen=True)
class CalParam:
    """One correction: ``name`` as reported (the Fossen name, or a vehicle-file key)."""

    name: str
    dofs: tuple[int, ...]  # ν rows whose equation it enters
    kind: str  # added | linear | quadratic | buoyancy | trim | thrust_scale
    label: str
    unit: str
    nominal: float
    scale: float  # plausible size: the unit of its standard error
    lower: float
    upper: float
    index: int = 0  # r_B component (trim) / thrust group 0 vertical 1 horizontal (thrust_scale)


def _inertia(vp: VehicleParams, j: int) -> float:
    rb = vp.rigid_body
    return rb.mass_kg if j < 3 else rb.inertia_kg_m2[j - 3]


def thrust_group(vp: VehicleParams, group: int) -> tuple[str, ...]:
    """Thrusters of a group: 0 vertical (|d_z| > 0.5), 1 horizontal."""
    return tuple(t.name for t in vp.thrusters if (abs(t.direction[2]) > 0.5) == (group == 0))


def candidates(vp: VehicleParams, dofs: tuple[int, ...], cfg: CalibrateConfig) -> list[CalParam]:
    """Every correction the configuration asks for on the calibrated DOFs ``dofs`` (ν rows)."""
    kinds, sc = cfg.parameters, cfg.scale
    out: list[CalParam] = []
    for j in dofs:
        rot = j >= 3
        inert = _inertia(vp, j)
        F, a = FORCES[j], VELS[j]
        # thrust scale and added mass enter through their ratio (module doc): never both
        want = [("added", f"{F}_{a}dot", kinds.added_mass and not kinds.thrust_scale),
                ("linear", f"{F}_{a}", kinds.linear_damping), ("quadratic", f"{F}_{a}{a}", kinds.quadratic_damping)]
        for kind, base, on in want:
            if not on:
                continue
            table = vp.added_mass if kind == "added" else vp.damping
            nom = table.get(base)
            if kind == "added":
                scale, lo = sc.added_mass_fraction * inert, -10.0 * inert
            elif kind == "linear":
                scale, lo = max(abs(nom), inert / sc.linear_damping_time_s), -1e6
            else:
                scale, lo = max(abs(nom), inert / sc.quadratic_damping_length), -1e6
            what = "added mass" if kind == "added" else f"{kind} damping"
            out.append(CalParam(base, (j,), kind, f"{DOF_LABEL[j]} {what}", _UNIT[(kind, rot)], nom, scale, lo, 0.0))
    rb = vp.rigid_body
    if kinds.buoyancy and 2 in dofs:
        out.append(CalParam("buoyancy_margin_n", (2,), "buoyancy", "buoyancy margin B − W", "N",
                            rb.buoyancy_margin_n, max(sc.buoyancy_fraction * rb.W, 0.5), -0.3 * rb.W, 0.3 * rb.W))
    if kinds.trim:
        for comp, rows, label in ((1, (3,), "roll trim: centre of buoyancy y"),
                                  (0, (4,), "pitch trim: centre of buoyancy x"),
                                  (2, tuple(j for j in (3, 4) if j in dofs), "righting arm: centre of buoyancy z")):
            if rows and all(j in dofs for j in rows):
                out.append(CalParam(f"r_B_{'xyz'[comp]}_m", rows, "trim", label, "m", rb.r_B_m[comp], sc.trim_m,
                                    -0.3, 0.3, index=comp))
    if kinds.thrust_scale:
        for group, rows, label in ((0, tuple(j for j in (2, 3, 4) if j in dofs), "vertical thrusters' thrust scale"),
                                   (1, tuple(j for j in (5,) if j in dofs), "horizontal thrusters' thrust scale")):
            names = thrust_group(vp, group)
            if rows and names:
                nom = float(np.mean([vp.thruster(n).gain for n in names]))
                out.append(CalParam(f"thrust_scale_{'vertical' if group == 0 else 'horizontal'}", rows,
                                    "thrust_scale", label, "", nom, sc.thrust_scale, 0.3, 3.0, index=group))
    return out


def _set_derivative(table: Derivatives, base: str, value: float) -> Derivatives:
    want = parse_derivative(base, value)
    terms, found = [], False
    for d in table.terms:
        if (d.row, d.a, d.b, d.kind) == (want.row, want.a, want.b, want.kind):
            terms.append(replace(d, value=float(value)))
            found = True
        else:
            terms.append(d)
    if not found:
        key = f"{base}_{_SUFFIX[(want.kind, want.row >= 3)]}"
        terms.append(parse_derivative(key, float(value)))
    return Derivatives(tuple(terms))


def apply(vp: VehicleParams, params: list[CalParam], values) -> VehicleParams:
    """A copy of ``vp`` with each parameter at its value (same order as ``params``)."""
    added, damping, rb, thr = vp.added_mass, vp.damping, vp.rigid_body, vp.thrusters
    r_B = list(rb.r_B_m)
    for p, v in zip(params, values):
        v = float(v)
        if p.kind == "added":
            added = _set_derivative(added, p.name, v)
        elif p.kind in ("linear", "quadratic"):
            damping = _set_derivative(damping, p.name, v)
        elif p.kind == "buoyancy":
            rb = replace(rb, buoyancy_margin_n=v)
        elif p.kind == "trim":
            r_B[p.index] = v
        elif p.kind == "thrust_scale":
            names = set(thrust_group(vp, p.index))
            base = p.nominal if p.nominal > 0 else 1.0
            thr = tuple(replace(t, gain=t.gain * v / base) if t.name in names else t for t in thr)
    rb = replace(rb, r_B_m=tuple(r_B))
    return replace(vp, added_mass=added, damping=damping, rigid_body=rb, thrusters=thr)
