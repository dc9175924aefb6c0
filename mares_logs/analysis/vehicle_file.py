"""Write a corrected vehicle file: the input file's text with the corrected values replaced
in place and a comment on each changed line (so the user's own comments survive), plus a
header saying what was corrected, from which log, and with what uncertainty.

The result loads with :func:`mares_logs.vehicle.load_vehicle` (a test checks that it gives
exactly :func:`~mares_logs.analysis.corrections.corrected_vehicle`).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from .. import config
from ..vehicle import VehicleParams


def _changes(nominal: VehicleParams, corrected: VehicleParams) -> dict[tuple[str, str], tuple]:
    """{(block, key): (old, new)} for every vehicle-file value that differs; block is a table
    name or ``thruster:<name>`` for a [[thruster]] entry."""
    want: dict[tuple[str, str], tuple] = {}

    def differ(a, b) -> bool:
        a, b = np.atleast_1d(np.asarray(a, float)), np.atleast_1d(np.asarray(b, float))
        return bool(np.any(np.abs(a - b) > 1e-12 * np.maximum(1.0, np.abs(a))))

    for key in ("buoyancy_margin_n", "r_G_m", "r_B_m"):
        old, new = getattr(nominal.rigid_body, key), getattr(corrected.rigid_body, key)
        if differ(old, new):
            want[("rigid_body", key)] = (old, new)
    for table in ("damping", "added_mass"):
        old_d, new_d = getattr(nominal, table).as_dict(), getattr(corrected, table).as_dict()
        for key, new in new_d.items():
            old = old_d.get(key, 0.0)
            if differ(old, new):
                want[(table, key)] = (old, new)
    if differ(nominal.sensors.depth_position_m, corrected.sensors.depth_position_m):
        want[("sensors", "depth_position_m")] = (nominal.sensors.depth_position_m, corrected.sensors.depth_position_m)
    for t_old, t_new in zip(nominal.thrusters, corrected.thrusters):
        if differ(t_old.gain, t_new.gain):
            want[(f"thruster:{t_old.name}", "gain")] = (t_old.gain, t_new.gain)
    return want


def _fmt(v) -> str:
    if isinstance(v, tuple | list | np.ndarray):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return repr(float(f"{v:.6g}"))


def render_corrected(
    original_text: str, nominal: VehicleParams, corrected: VehicleParams, header: list[str]
) -> str:
    """The original TOML text with corrected values; keys absent from it are appended to their block."""
    want = _changes(nominal, corrected)
    seen: set[tuple[str, str]] = set()
    block = ""
    out: list[str] = []
    for line in original_text.splitlines():
        m = re.match(r"\s*(\[\[?)([A-Za-z_][A-Za-z0-9_.]*)\]\]?\s*(#.*)?$", line)
        if m:
            # before leaving a block, add its changed keys that were not in the file
            out.extend(_missing(block, want, seen))
            block = "thruster:?" if m.group(1) == "[[" and m.group(2) == "thruster" else m.group(2)
            out.append(line)
            continue
        m = re.match(r"(\s*)([A-Za-z_][A-Za-z0-9_]*)(\s*=\s*)([^#]*?)(\s*)(#.*)?$", line)
        if m and block == "thruster:?" and m.group(2) == "name":
            block = "thruster:" + m.group(4).strip().strip('"').strip("'")
        if m and (block, m.group(2)) in want:
            old, new = want[(block, m.group(2))]
            seen.add((block, m.group(2)))
            out.append(
                f"{m.group(1)}{m.group(2)}{m.group(3)}{_fmt(new)}  # diagnose: was {_fmt(old)}"
                + (f"; {m.group(6).lstrip('#').strip()}" if m.group(6) else "")
            )
            continue
        out.append(line)
    out.extend(_missing(block, want, seen))
    for t in sorted({b for (b, k) in want if (b, k) not in seen and not b.startswith("thruster:")}):
        out.append(f"\n[{t}]")
        out.extend(_missing(t, want, seen))
    return "\n".join([*("# " + h if h else "#" for h in header), "", *out]) + "\n"


def _missing(block, want, seen):
    add = []
    for (b, k), (old, new) in want.items():
        if b == block and (b, k) not in seen:
            seen.add((b, k))
            add.append(f"{k} = {_fmt(new)}  # diagnose: added (default {_fmt(old)})")
    return add


def write_corrected_vehicle(
    path: str | Path, nominal: VehicleParams, corrected: VehicleParams, header: list[str]
) -> Path:
    """Write the corrected vehicle file next to nothing else; returns its path."""
    src = Path(nominal.source) if nominal.source else config.packaged_data("vehicle_mares.toml")
    text = src.read_text(encoding="utf-8") if src.is_file() else ""
    from ..outputs import write_text

    out = Path(path)
    write_text(out, render_corrected(text, nominal, corrected, header), protect=[nominal.source],
               what="corrected vehicle file")
    return out
