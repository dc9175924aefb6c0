"""The vehicle as flown: a motor with MOT_n_DIRECTION = -1 reaches along its direction only
the propeller's weak-side force, so the detector's saturation rule must use swapped limits
(mares_logs/vehicle/flown.py). The directions come from the log itself (its parameters)."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np

from mares_logs.estimation import load_analysis_config
from mares_logs.estimation.detector_n import detect_n
from mares_logs.estimation.fdi_n import run_fdi_n
from mares_logs.ingest import load_input
from mares_logs.vehicle import load_vehicle
from mares_logs.vehicle.flown import flown_vehicle, log_directions

SAMPLES = Path(__file__).resolve().parents[1] / "sample_logs"


def _frame(path):
    r = load_input(path)
    return getattr(r, "frame", r)


def _rov2():
    return _frame(SAMPLES / "rov2_healthy.tlog"), load_vehicle("bluerov2")


def test_limits_follow_the_logs_motor_directions():
    frame, vp = _rov2()
    dirs = log_directions(frame)
    assert set(dirs) == {1, 2, 3, 4, 5, 6}
    flown = flown_vehicle(vp, frame)
    for t_file, t in zip(vp.thrusters, flown.thrusters):
        d = dirs[int(t.name[1:])]
        if d < 0:
            assert (t.max_forward_n, t.max_reverse_n) == (t_file.max_reverse_n, t_file.max_forward_n)
        else:
            assert t == t_file
    assert any(d < 0 for d in dirs.values()) and any(d > 0 for d in dirs.values())


def test_a_log_without_motor_directions_keeps_the_file():
    frame = _frame(SAMPLES / "healthy_dive.mcap")
    vp = load_vehicle("bluerov2")
    assert flown_vehicle(vp, frame) is vp


def test_a_reversed_motor_at_its_weak_side_limit_is_saturated():
    """39.6 N along a MOT_n_DIRECTION = -1 motor's direction is 99 % of what its propeller's weak
    side gives (40 N): undecidable. With the file's unswapped limits it would have been judged
    (51.5 N forward)."""
    frame, vp = _rov2()
    acfg = load_analysis_config(None)
    res = run_fdi_n(frame, vp, acfg)
    tr = res.trace
    name = next(n for n, d in sorted(log_directions(frame).items()) if d < 0)
    j = tr.all_thrusters.index(f"m{name}")
    rec = {t["name"]: t for t in tr.config["vehicle"]["thrusters"]}[f"m{name}"]
    weak = rec["max_forward_n"]
    assert weak < rec["max_reverse_n"]  # the swapped limits are what the run recorded
    base = detect_n(tr, acfg.detector)
    steps = np.flatnonzero(base.decidable)[100:140]
    assert steps.size == 40
    pushed = copy.copy(tr)
    pushed.f_cmd_n = tr.f_cmd_n.copy()
    pushed.f_cmd_n[steps, j] = 0.99 * weak
    assert not detect_n(pushed, acfg.detector).decidable[steps].any()
    # the same forces against the file's limits (as before this rule): still judged
    unswapped = copy.copy(pushed)
    unswapped.config = copy.deepcopy(tr.config)
    for t in unswapped.config["vehicle"]["thrusters"]:
        if t["name"] == f"m{name}":
            t["max_forward_n"], t["max_reverse_n"] = t["max_reverse_n"], t["max_forward_n"]
    assert detect_n(unswapped, acfg.detector).decidable[steps].all()
