"""ROV sample logs: simulate an ArduSub mission, write its files, summarise what happened
(the same summary keys as the MARES samples of mares_logs/sim/samples.py, plus roll/voltage)."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ...outputs import write_bytes
from .controller import MODE_NAMES
from .loop import RovResult, simulate_rov
from .mission import RovMission

SETTLE_S = 20.0  # as the MARES samples: statistics "after settling" skip the first dive


def summarize_rov(res: RovResult) -> dict[str, Any]:
    tr, m = res.truth, res.mission
    alt = tr["mode"] == 2
    e = (tr["sensor_depth_m"] - tr["depth_ref_m"])[alt]
    ang = np.degrees(np.abs(tr["eta"][:, 3:5]))
    start = int(round(m.start_time_unix_s * 1e9))
    events = [{"t_s": round((t - start) / 1e9, 3), "kind": "mode_change",
               "text": f"{MODE_NAMES.get(mode, mode)} (reason {reason})"} for t, mode, reason in res.modes]
    events += [{"t_s": round((t - start) / 1e9, 3), "kind": "message", "text": text}
               for t, _sev, text in res.messages]
    events += [{"t_s": round((t - start) / 1e9, 3), "kind": "other", "text": f"ERR subsys {s} code {c}"}
               for t, s, c in res.errors]
    events.sort(key=lambda ev: ev["t_s"])
    after = None
    if res.ground_truth["faults"]:
        onset = min(f["onset_step_s"] for f in res.ground_truth["faults"])
        sel = (tr["t_s"] >= onset) & alt
        if sel.any():
            ef = tr["sensor_depth_m"][sel] - tr["depth_ref_m"][sel]
            after = {"from_s": onset, "mean_depth_error_m": round(float(np.mean(ef)), 3),
                     "mean_pitch_deg": round(math.degrees(float(np.mean(tr["eta"][sel, 4]))), 1),
                     "max_abs_depth_error_m": round(float(np.max(np.abs(ef))), 3)}
    return {
        "mission": m.name, "description": m.description, "vehicle": res.vehicle.name, "seed": m.seed,
        "duration_s": m.duration_s, "control_dt_s": m.control_dt_s,
        "depth_rms_error_m": round(res.depth_rms_error_m(), 4),
        f"depth_rms_error_after_{SETTLE_S:g}s_m": round(res.depth_rms_error_m(after_s=SETTLE_S), 4),
        "max_abs_depth_error_m": round(float(np.max(np.abs(e))), 4) if e.size else math.nan,
        "max_abs_pitch_deg": round(float(np.max(ang[:, 1])), 2),
        "max_abs_roll_deg": round(float(np.max(ang[:, 0])), 2),
        "min_battery_v": round(float(np.min(tr["volt_v"])), 3),
        "mot_direction_logged": list(res.motors.direction), "mot_direction_true": list(res.direction_true),
        "faults": res.ground_truth["faults"], "after_fault": after, "events": events,
    }


def generate_rov_sample(mission: RovMission, out_dir: str | Path, formats=None, seed: int | None = None,
                        copy_mission: bool = False, progress: Callable[[int, int], None] | None = None,
                        vehicle=None):
    from ...errors import ConfigError
    from ..samples import SampleOutput
    from ..writers.ardusub_logs import ROV_FORMATS, write_rov_logs

    bad = [f for f in (formats or ()) if f not in ROV_FORMATS]
    if bad:  # before the simulation, not after it
        raise ConfigError(f"unknown format(s) {bad} for an ArduSub vehicle; known: {list(ROV_FORMATS)}")
    if seed is not None:
        mission = mission.with_seed(seed)
    res = simulate_rov(mission, vehicle=vehicle, progress=progress)
    paths = write_rov_logs(res, out_dir, formats or ROV_FORMATS)
    if copy_mission and mission.source and Path(mission.source).is_file():
        dst = Path(out_dir) / f"{mission.name}.mission.toml"
        write_bytes(dst, Path(mission.source).read_bytes(), what="mission copy")
        paths["mission"] = dst
    summary = summarize_rov(res)
    summary["files"] = {k: {"path": p.name, "bytes": p.stat().st_size} for k, p in paths.items()}
    return SampleOutput(res, paths, summary)
