"""Sample logs: simulate a mission, write its files, summarise what happened.

``regenerate_samples(out_dir)`` rebuilds the shipped ``sample_logs/`` folder (the MARES samples in
MCAP and tlog, the ROV samples in tlog, DataFlash and truth MCAP, a copy of each mission file and
a generated README.md); it is deterministic, so a test can compare the result with the committed
files byte for byte.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..outputs import write_bytes, write_text
from .closed_loop import SimResult, simulate
from .mission import Mission, builtin_missions, load_mission
from .writers import FORMATS, write_logs

#: The shipped samples, in README order (all are built-in missions).
SAMPLE_NAMES = ("healthy_dive", "bow_fault_hover", "stern_dead_transit", "bow_gradual_loss",
                "healthy_buoyancy_plus5n")
#: Shipped ArduSub ROV samples (built-in missions in mares_logs/data/missions/rov/), written
#: after the MARES ones as tlog + DataFlash .bin + <name>.truth.mcap (mares_logs/sim/ardusub).
ROV_SAMPLE_NAMES = ("rov2_healthy", "heavy_dead_m7")
SETTLE_S = 20.0  # tracking statistics "after settling" skip the first dive from the surface


def summarize(res: SimResult) -> dict[str, Any]:
    """What happened in a simulated mission (true depth vs reference, faults, events)."""
    tr = res.truth
    e = tr["z"].to_numpy() - tr["depth_ref_m"].to_numpy()
    m = res.mission
    t = tr["t_s"].to_numpy()
    after = None
    if res.ground_truth["faults"]:
        onset = min(f["onset_step_s"] for f in res.ground_truth["faults"])
        sel = t >= onset
        after = {"from_s": onset, "mean_depth_error_m": round(float(np.mean(e[sel])), 3),
                 "mean_pitch_deg": round(math.degrees(float(np.mean(tr["theta"].to_numpy()[sel]))), 1),
                 "max_abs_depth_error_m": round(float(np.max(np.abs(e[sel]))), 3)}
    return {
        "mission": m.name,
        "description": m.description,
        "seed": m.seed,
        "duration_s": m.duration_s,
        "control_dt_s": m.control_dt_s,
        "depth_rms_error_m": round(res.depth_rms_error_m(), 4),
        f"depth_rms_error_after_{SETTLE_S:g}s_m": round(res.depth_rms_error_m(after_s=SETTLE_S), 4),
        "max_abs_depth_error_m": round(float(np.max(np.abs(e))), 4),
        "max_abs_pitch_deg": round(math.degrees(float(np.max(np.abs(tr["theta"])))), 2),
        "faults": res.ground_truth["faults"],
        "after_fault": after,
        "model_errors": {k: v for k, v in res.ground_truth["model_errors"].items()
                         if k in ("buoyancy_delta_n", "damping_scale", "added_mass_scale", "depth_offset_m")},
        "events": [{"t_s": round(float(r.t_s), 3), "kind": r.kind, "text": r.text}
                   for r in res.frame.events.itertuples()],
    }


@dataclass
class SampleOutput:
    result: SimResult
    paths: dict[str, Path]
    summary: dict[str, Any]


def generate_sample(mission: Mission, out_dir: str | Path, formats=FORMATS, seed: int | None = None,
                    copy_mission: bool = False,
                    progress: Callable[[int, int], None] | None = None) -> SampleOutput:
    if seed is not None:
        mission = mission.with_seed(seed)
    res = simulate(mission, progress=progress)
    paths = write_logs(res, out_dir, formats)
    if copy_mission and mission.source and Path(mission.source).is_file():
        dst = Path(out_dir) / f"{mission.name}.mission.toml"
        write_bytes(dst, Path(mission.source).read_bytes(), what="mission copy")
        paths["mission"] = dst
    summary = summarize(res)
    summary["files"] = {k: {"path": p.name, "bytes": sum(f.stat().st_size for f in p.iterdir()) if p.is_dir()
                            else p.stat().st_size} for k, p in paths.items()}
    return SampleOutput(res, paths, summary)


README_HEAD = """# Sample logs

Simulated MARES-like dives and ArduSub ROV dives (BlueROV2, BlueROV2 Heavy) with known truth,
written by `mares-analyze sample`. Regenerate this whole folder (byte for byte: same missions
and seeds give the same files) with

    mares-analyze sample --all -o sample_logs/

Each mission is in `<name>.mission.toml` (a copy of `mares_logs/data/missions/<name>.toml`, ROVs:
`mares_logs/data/missions/rov/<name>.toml`); the injected faults and model errors are in each
MCAP file's `mares.truth` metadata record (ROVs: in `<name>.truth.mcap`, with the true per-motor
forces and MOT_n_DIRECTION), never in the measurement logs. Times below are seconds from the start
of the log.

| files | what happens when |
|---|---|
"""


def _readme(outputs: list[SampleOutput]) -> str:
    lines = [README_HEAD]
    for o in outputs:
        s = o.summary
        files = ", ".join(f"`{v['path']}` ({v['bytes'] / 1024:.0f} KiB)" for k, v in s["files"].items()
                          if k != "mission")
        notable = [(f"mode -> {e['text']}" if e["kind"] == "mode_change" else e["text"])
                   + f" at t = {e['t_s']:.2f} s" for e in s["events"]
                   if not e["text"].startswith("mission ") and e["t_s"] > 0]
        extra = (" Logged events: " + "; ".join(notable) + ".") if notable else ""
        a = s["after_fault"]
        if a:
            extra += (f" From the fault on: mean depth error {a['mean_depth_error_m']:+.3f} m (max "
                      f"{a['max_abs_depth_error_m']:.2f} m), mean pitch {a['mean_pitch_deg']:+.1f} deg.")
        lines.append(f"| {files} | {s['description']}.{extra} Depth RMS error (true depth − reference) "
                     f"{s['depth_rms_error_m']:.3f} m. |\n".replace("|pitch|", "pitch"))
    total = sum(v["bytes"] for o in outputs for v in o.summary["files"].values())
    lines.append(f"\nTotal size: {total / 1024 / 1024:.1f} MiB.\n")
    return "".join(lines)


def regenerate_samples(out_dir: str | Path, formats=FORMATS,
                       progress: Callable[[str], None] | None = None) -> list[SampleOutput]:
    """Write every shipped sample into ``out_dir`` (+ README.md); returns the outputs. ``formats``
    applies to the MARES samples; the ROV samples are always tlog + bin + truth."""
    out = Path(out_dir)
    shipped = builtin_missions()
    outputs = []
    for name in SAMPLE_NAMES:
        if progress is not None:
            progress(name)
        outputs.append(generate_sample(load_mission(shipped[name]), out, formats, copy_mission=True))
    from .ardusub.mission import builtin_rov_missions, load_rov_mission
    from .ardusub.samples import generate_rov_sample

    rov = builtin_rov_missions()
    for name in ROV_SAMPLE_NAMES:
        if progress is not None:
            progress(name)
        outputs.append(generate_rov_sample(load_rov_mission(rov[name]), out, copy_mission=True))
    write_text(out / "README.md", _readme(outputs), what="sample README")
    return outputs
