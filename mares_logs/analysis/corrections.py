"""The model corrections θ_c the diagnosis estimates, and how they enter the vehicle file.

Each correction is a change of the vehicle file, so the fitted model IS the model of the
corrected file (:func:`corrected_vehicle`); the EKF, the controllers and the simulator read
the corrected file with no extra code. In the heave/pitch rows of eq. 3 (docs/method.md):

    r_w = … + k_Zd (Z_w w + Z_ww w|w| + Z_qq q|q|) + k_Zl (Z_uw u w + Z_uq u q)
            + (W − B − ΔB) cos θ + g_s f_s + g_b f_b
    r_q = … + k_Md (M_q q + M_qq q|q| + M_ww w|w|) + k_Ml (M_uw u w + M_uq u q)
            − (z_G W − z_B B′) sin θ − (x_G W − x_B B′ − ΔM) cos θ − x_s g_s f_s − x_b g_b f_b
    depth reading = z − x_s′ sin θ (+ offset)

| name                 | symbol | vehicle-file key                               | nominal |
|----------------------|--------|------------------------------------------------|---------|
| buoyancy_n           | ΔB [N] | rigid_body.buoyancy_margin_n += ΔB (+ = more buoyant)   | 0 |
| pitch_trim_nm        | ΔM [N·m], + nose up | rigid_body.x_G_m −= ΔM / W (a CG shift) | 0 |
| depth_x_m            | x_s′ [m] | sensors.depth_x_m (lever arm, + forward)     | file's  |
| heave_damping_scale  | k_Zd   | damping.Z_w, Z_ww, Z_qq × k_Zd                  | 1 |
| pitch_damping_scale  | k_Md   | damping.M_q, M_qq, M_ww × k_Md                  | 1 |
| gain_stern, gain_bow | g_i    | vertical_pair.gain_stern / gain_bow (delivered/commanded) | file's |
| heave_lift_scale     | k_Zl   | damping.Z_uw, Z_uq × k_Zl (forward-speed terms) | 1 |
| pitch_lift_scale     | k_Ml   | damping.M_uw, M_uq × k_Ml                       | 1 |
| added_mass_scale     | k_A    | added_mass.Z_wdot, Z_qdot, M_wdot, M_qdot × k_A | 1 |
| pitch_offset_rad     | b_θ [rad] | none: the AHRS reads θ + b_θ (a sensor offset)     | 0 |

The pitch-sensor offset b_θ is not a vehicle-file key either (correct it at ingest); it is
estimated because with forward speed it acts through ż = −u sin θ and otherwise looks like a
trim moment. The depth-reading offset is not a vehicle-file key: the dynamics do not depend on the
absolute depth, so the EKF's depth state absorbs it (it only matters for absolute depth).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace

from ..vehicle import VehicleParams


@dataclass(frozen=True)
class ParamSpec:
    name: str
    unit: str
    label: str  # readable name for summaries
    lower: float  # hard bounds of the fit (physically meaningful range)
    upper: float
    relative: bool  # True: a scale factor (nominal 1); False: an additive correction or value


SPECS: dict[str, ParamSpec] = {
    s.name: s
    for s in (
        ParamSpec("buoyancy_n", "N", "buoyancy margin correction ΔB", -60.0, 60.0, False),
        ParamSpec("pitch_trim_nm", "N·m", "pitch trim moment ΔM", -15.0, 15.0, False),
        ParamSpec("depth_x_m", "m", "depth-sensor lever arm x_s", -2.0, 2.0, False),
        ParamSpec("heave_damping_scale", "1", "heave damping scale k_Zd", 0.05, 6.0, True),
        ParamSpec("pitch_damping_scale", "1", "pitch damping scale k_Md", 0.05, 6.0, True),
        ParamSpec("gain_stern", "1", "stern thruster gain g_s", 0.05, 4.0, True),
        ParamSpec("gain_bow", "1", "bow thruster gain g_b", 0.05, 4.0, True),
        ParamSpec("heave_lift_scale", "1", "heave lift scale k_Zl", -3.0, 6.0, True),
        ParamSpec("pitch_lift_scale", "1", "pitch lift scale k_Ml", -3.0, 6.0, True),
        ParamSpec("added_mass_scale", "1", "heave/pitch added-mass scale k_A", 0.2, 4.0, True),
        ParamSpec("pitch_offset_rad", "rad", "pitch-sensor offset b_θ", -0.2, 0.2, False),
    )
}


def nominal_values(vp: VehicleParams) -> dict[str, float]:
    """The corrections that leave ``vp`` unchanged."""
    return {
        "buoyancy_n": 0.0,
        "pitch_trim_nm": 0.0,
        "depth_x_m": float(vp.sensors.depth_x_m),
        "heave_damping_scale": 1.0,
        "pitch_damping_scale": 1.0,
        "gain_stern": float(vp.vertical_pair.gain_stern),
        "gain_bow": float(vp.vertical_pair.gain_bow),
        "heave_lift_scale": 1.0,
        "pitch_lift_scale": 1.0,
        "added_mass_scale": 1.0,
        "pitch_offset_rad": 0.0,
    }


def corrected_vehicle(
    vp: VehicleParams, values: Mapping[str, float], *, name_suffix: str = ""
) -> VehicleParams:
    """``vp`` with the corrections ``values`` applied (missing names: nominal, see table)."""
    v = {**nominal_values(vp), **values}
    rb, d = vp.rigid_body, vp.damping
    dB, dM = v["buoyancy_n"], v["pitch_trim_nm"]
    rb2 = replace(rb, buoyancy_margin_n=rb.buoyancy_margin_n + dB,
                  r_G_m=(rb.x_G_m - dM / rb.W, *rb.r_G_m[1:]))
    kz, km, lz, lm = (
        v["heave_damping_scale"],
        v["pitch_damping_scale"],
        v["heave_lift_scale"],
        v["pitch_lift_scale"],
    )
    d2 = d.with_values(
        Z_w_kg_s=d.Z_w_kg_s * kz,
        Z_ww_kg_m=d.Z_ww_kg_m * kz,
        Z_qq_kg_m=d.Z_qq_kg_m * kz,
        M_q_kg_m2_s=d.M_q_kg_m2_s * km,
        M_qq_kg_m2=d.M_qq_kg_m2 * km,
        M_ww_kg=d.M_ww_kg * km,
        Z_uw_kg_m=d.Z_uw_kg_m * lz,
        Z_uq_kg_rad=d.Z_uq_kg_rad * lz,
        M_uw_kg=d.M_uw_kg * lm,
        M_uq_kg_m_rad=d.M_uq_kg_m_rad * lm,
    )
    a, ka = vp.added_mass, v["added_mass_scale"]
    am = a.with_values(
        Z_wdot_kg=a.Z_wdot_kg * ka,
        Z_qdot_kg_m=a.Z_qdot_kg_m * ka,
        M_wdot_kg_m=a.M_wdot_kg_m * ka,
        M_qdot_kg_m2=a.M_qdot_kg_m2 * ka,
    )
    se = replace(vp.sensors, depth_position_m=(v["depth_x_m"], *vp.sensors.depth_position_m[1:]))
    vp2 = vp.with_thruster_gains({"stern": v["gain_stern"], "bow": v["gain_bow"]})
    return replace(vp2, rigid_body=rb2, damping=d2, added_mass=am, sensors=se, name=vp.name + name_suffix)
