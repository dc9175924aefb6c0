"""``mares-analyze vehicle``: load a vehicle file, run its checks, print the derived model."""

from __future__ import annotations

import argparse

from ._common import print_json
from ._ingest_args import add_quiet

ORDER = 90


def register(sub) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "vehicle", help="check a vehicle file and show the derived model",
        description="Load a vehicle TOML file or a shipped vehicle by name (mares, bluerov2, bluerov2_heavy; "
                    "default mares), run the load-time checks (M symmetric positive definite, every thruster "
                    "acts on some DOF, trim reachable within the force "
                    "limits; for a stern/bow pair, both able to pitch) and print the 6-DOF mass matrix M, "
                    "the thruster configuration matrix B derived from the thruster list, and the trim thrust.",
    )
    p.add_argument("--vehicle", metavar="FILE|NAME", help="vehicle TOML file or shipped name (default: mares)")
    add_quiet(p)
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    import numpy as np

    from mares_logs import config
    from mares_logs.vehicle import DOF_NAMES, SixDofModel, VerticalModel, load_vehicle, pitch_effectiveness
    from mares_logs.vehicle.checks import trim_thrust, unmonitored_thrusters

    vp = load_vehicle(args.vehicle)
    six = SixDofModel.from_params(vp)
    trim = trim_thrust(vp, six)
    out = {
        "name": vp.name,
        "source": vp.source,
        "config_hash": config.config_hash(vp),
        "dofs": list(vp.dofs),
        "thrusters": list(vp.thruster_names),
        "mass_matrix": six.M.tolist(),
        "thruster_matrix_B": six.B.tolist(),
        "weight_n": six.W,
        "buoyancy_n": six.B_n,
        "trim_thrust_n": dict(zip(vp.thruster_names, trim.tolist())),
        "unmonitored_thrusters": list(unmonitored_thrusters(vp, six)),
    }
    if vp.has_vertical_pair:
        eff = pitch_effectiveness(VerticalModel.from_params(vp))
        out["pitch_effectiveness_rad_s2_per_n"] = {"stern": eff[0], "bow": eff[1]}
    if args.json:
        print_json(out, "vehicle")
        return 0
    print(f"vehicle: {vp.name}  ({vp.source})")
    print(f"modelled DOFs: {', '.join(vp.dofs)}; thrusters: {', '.join(vp.thruster_names)}")
    print(f"W = {six.W:.2f} N, B = {six.B_n:.2f} N (margin {vp.rigid_body.buoyancy_margin_n:+.2f} N)")
    with np.printoptions(precision=3, suppress=True, linewidth=140):
        print("M (rows/cols " + " ".join(DOF_NAMES) + ") =\n" + str(six.M))
        print("B (rows X Y Z K M N; cols " + " ".join(vp.thruster_names) + ") =\n" + str(six.B))
    print("trim thrust: " + ", ".join(f"{n} {f:+.3f} N" for n, f in zip(vp.thruster_names, trim)))
    if out["unmonitored_thrusters"]:
        print("not seen by the estimator (no effect on a modelled DOF): " + ", ".join(out["unmonitored_thrusters"]))
    if "pitch_effectiveness_rad_s2_per_n" in out:
        e = out["pitch_effectiveness_rad_s2_per_n"]
        print(f"pitch effectiveness S_q M^-1 P_v: stern {e['stern']:+.4f}, bow {e['bow']:+.4f} rad/s^2/N")
    print("checks: ok")
    return 0
