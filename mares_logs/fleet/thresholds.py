"""Detector thresholds calibrated to a false-alarm rate from the fleet's healthy dives
(``mares-analyze thresholds OUT --false-alarms-per-hour X``; docs/fleet.md "Thresholds").

Method. The decidable time of the healthy dives (verdict ``no_fault``; or every analysed dive of
the stern/bow stage with ``all_dives``) is cut into blocks of ``block_s`` seconds (a block enters
when at least ``min_block_fraction`` of it is decidable). For each block, the *critical
threshold* c is the largest δ threshold at which that block would raise an alarm with the rest
of the detector unchanged: in ``threshold`` mode the block's largest δ; in ``integrated`` mode
the largest δ_thr at which the block's integral I = ∫(δ − δ_thr)⁺ with forgetting exceeds
``integral_threshold_s`` (found by bisection; I is monotone in δ_thr). Block maxima are fitted
with a Gumbel law (extreme-value type I, maximum likelihood); an alarm rate of X per hour of
decidable time means a block exceeds the threshold with probability p = X · block_s / 3600, so
δ_thr = Gumbel quantile at 1 − p. That assumes at most one alarm per block (true while X ≪
3600 / block_s and blocks are longer than an event's rearm time).

The new threshold is written into a complete analysis file (the base one with only
``[detector] delta_threshold`` changed, loadable with ``--config``). Its price is measured on
simulated loss faults (:mod:`.simfleet`): detection rate and delay, next to the base threshold's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError


def _max_integral(t: np.ndarray, delta: np.ndarray, dec: np.ndarray, thr: float, tau: float,
                  count: np.ndarray | None = None) -> float:
    return float(_max_integral_kernel(t, delta, dec, thr, tau, dec if count is None else count))


try:
    from numba import njit
except ImportError:  # pragma: no cover - numba is a dependency
    def njit(*a, **k):
        return (lambda f: f) if not a or not callable(a[0]) else a[0]


@njit(cache=True)
def _max_integral_kernel(t, delta, dec, thr, tau, count):
    acc = 0.0
    best = 0.0
    for k in range(1, t.size):
        dt = t[k] - t[k - 1]
        d = delta[k] if dec[k] else 0.0
        acc = acc * math.exp(-dt / tau) + max(d - thr, 0.0) * dt
        if count[k] and acc > best:
            best = acc
    return best


def critical_threshold(t, delta, dec, det, count=None) -> float:
    """The largest δ threshold at which this stretch raises an alarm (0 if none at any); with
    ``count``, the integrated statistic runs over the whole stretch (its state carried in from
    before) but only steps in ``count`` can raise the alarm."""
    ok = dec & np.isfinite(delta)
    cnt = ok if count is None else (np.asarray(count, bool) & ok)
    if not cnt.any():
        return 0.0
    if det.mode == "threshold":
        return float(np.max(delta[cnt]))
    d = np.where(np.isfinite(delta), delta, 0.0)
    i_thr, tau = det.integral_threshold_s, det.forgetting_time_s
    lo, hi = 0.0, float(np.max(d[ok]))
    if _max_integral(t, d, ok, lo, tau, cnt) <= i_thr:
        return 0.0
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if _max_integral(t, d, ok, mid, tau, cnt) > i_thr:
            lo = mid
        else:
            hi = mid
    return lo


def block_maxima(t, delta, dec, det, block_s: float, min_fraction: float) -> tuple[np.ndarray, float]:
    """(critical threshold of each full block, decidable hours in those blocks) of one dive."""
    t = np.asarray(t, float)
    if t.size < 2:
        return np.zeros(0), 0.0
    dt = np.diff(t, prepend=t[0])
    out, hours = [], 0.0
    edges = np.arange(t[0], t[-1] + 1e-9, block_s)
    for a in edges:
        sel = (t >= a) & (t < a + block_s)
        if not sel.any() or t[sel][-1] - a < 0.95 * block_s:
            continue
        dec_s = float(np.sum(dt[sel][dec[sel]]))
        if dec_s < min_fraction * block_s:
            continue
        # the integrated statistic carries its state across block edges, as in the dive itself
        # (measured: starting each block from 0 put 45 alarms/h on held-out dives where 20 were asked)
        upto = t < a + block_s
        out.append(critical_threshold(t[upto], delta[upto], dec[upto], det, count=sel[upto]))
        hours += dec_s / 3600.0
    return np.array(out), hours


@dataclass(frozen=True)
class Calibration:
    target_per_h: float
    mode: str
    block_s: float
    blocks: int
    dives: int
    hours: float
    loc: float
    scale: float
    threshold: float  # the new [detector] delta_threshold
    base_threshold: float
    calibration_rate_per_h: float  # blocks above the new threshold per decidable hour (the data it came from)
    skipped: dict[str, int]  # dives not used, by why

    def to_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


def load_statistics(out_dir: str | Path, verdicts: tuple[str, ...], all_dives: bool = False
                    ) -> tuple[list[tuple[str, dict]], dict[str, int]]:
    """[(log, {t, delta, decidable})] of the dives to calibrate on, and the others counted by why."""
    from .engine import CACHE_DIR, load_manifest

    out_dir = Path(out_dir)
    man = load_manifest(out_dir)
    if not man:
        raise InputError(f"{out_dir}: no fleet cache ({CACHE_DIR}/manifest.json); run `mares-analyze report DIR -o "
                         f"{out_dir}` first")
    use, skipped = [], {}
    for m in man.values():
        why = ""
        if m.get("status") != "done" or not m.get("stats"):
            why = "not analysed"
        else:
            p = out_dir / CACHE_DIR / m["stats"]
            if not p.is_file():
                why = "statistic file missing"
            else:
                z = np.load(p)
                if str(z["stage"]) != "pair":
                    why = "not the stern/bow stage"
                elif not all_dives and str(z["verdict"]) not in verdicts:
                    why = f"verdict {z['verdict']}"
                else:
                    use.append((m["log"], {"t": z["t"], "delta": z["delta"].astype(float),
                                           "decidable": z["decidable"].astype(bool)}))
        if why:
            skipped[why] = skipped.get(why, 0) + 1
    return use, skipped


def calibrate(dives: list[tuple[str, dict]], det, target_per_h: float, *, block_s: float, min_fraction: float,
              min_blocks: int, skipped: dict[str, int] | None = None) -> Calibration:
    """The δ threshold for ``target_per_h`` false alarms per decidable hour (module docstring)."""
    from scipy import stats

    if not target_per_h > 0:
        raise InputError(f"--false-alarms-per-hour {target_per_h}: must be above 0")
    p = target_per_h * block_s / 3600.0
    if p >= 0.5:
        raise InputError(f"--false-alarms-per-hour {target_per_h:g}: too high for blocks of {block_s:g} s (at most "
                         f"{1800.0 / block_s:g}/h); give a shorter [thresholds] block_s")
    maxima, hours = [], 0.0
    for _, d in dives:
        m, h = block_maxima(d["t"], d["delta"], d["decidable"], det, block_s, min_fraction)
        maxima.append(m)
        hours += h
    mx = np.concatenate(maxima) if maxima else np.zeros(0)
    if mx.size < min_blocks:
        raise InputError(f"only {mx.size} blocks of {block_s:g} s of decidable healthy time in {len(dives)} dives, "
                         f"fewer than the {min_blocks} needed for the fit")
    loc, scale = stats.gumbel_r.fit(mx)
    thr = float(stats.gumbel_r.isf(p, loc, scale))
    if mx.size * p >= 5:
        # enough blocks for ≥ 5 expected exceedances: the quantile is inside the data, and the
        # threshold is at least the empirical one (the Gumbel tail alone put 42 alarms/h on held-out
        # dives where 20 were asked, measured on the δ_H statistic)
        thr = max(thr, float(np.quantile(mx, 1.0 - p)))
    emp = float(np.sum(mx > thr) / hours) if hours > 0 else float("nan")
    return Calibration(target_per_h, det.mode, block_s, int(mx.size), len(dives), hours, float(loc), float(scale),
                       thr, det.delta_threshold, emp, dict(skipped or {}))


def with_threshold(acfg, threshold: float):
    return replace(acfg, detector=replace(acfg.detector, delta_threshold=float(threshold)))


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int | float):
        return repr(float(v)) if isinstance(v, float) else str(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def analysis_toml(acfg, header: str) -> str:
    """A complete analysis file of ``acfg`` (every section and key; None values left to default)."""
    from .. import config as _config

    d = _config.to_dict(acfg)
    lines = [f"# {ln}" if ln else "#" for ln in header.splitlines()] + [""]
    for section, body in d.items():
        if not isinstance(body, dict):
            continue
        lines.append(f"[{section}]")
        sub = []
        for k, v in body.items():
            if v is None:
                continue
            if isinstance(v, dict):
                sub.append((k, v))
                continue
            lines.append(f"{k} = {_toml_value(v)}")
        for k, v in sub:
            lines.append(f"[{section}.{k}]")
            lines += [f"{kk} = {_toml_value(vv)}" for kk, vv in v.items() if vv is not None]
        lines.append("")
    return "\n".join(lines)


def fault_delays(acfgs: dict[str, Any], n: int, gamma: float, seed0: int, duration_s: float = 120.0,
                 onset_s: float = 60.0) -> dict[str, dict[str, Any]]:
    """Detection of ``n`` simulated loss faults (γ = ``gamma`` at ``onset_s``, stern and bow in
    turn) with each analysis configuration: detected count and delay after the onset."""
    from ..pipeline import fdi_stage
    from ..vehicle import load_vehicle
    from .simfleet import simulate_dive

    vp = load_vehicle(None)
    delays: dict[str, list[float]] = {k: [] for k in acfgs}
    early: dict[str, int] = dict.fromkeys(acfgs, 0)
    for i in range(n):
        frame = simulate_dive(seed0 + i, duration_s, loss=gamma, thruster=("stern", "bow")[i % 2], onset_s=onset_s)
        for name, acfg in acfgs.items():
            ev = fdi_stage(frame, vp, acfg).verdict.events
            early[name] += sum(e.detected_s < onset_s for e in ev)
            after = [e.detected_s - onset_s for e in ev if e.detected_s >= onset_s]
            if after:
                delays[name].append(min(after))
    out = {}
    for name, d in delays.items():
        out[name] = {"faults": n, "detected": len(d), "alarms_before_onset": early[name],
                     "delay_median_s": float(np.median(d)) if d else None,
                     "delay_max_s": float(np.max(d)) if d else None}
    return out


def achieved_rate(frames, vp, acfg) -> tuple[int, float]:
    """(false alarms, decidable hours) of ``acfg`` on healthy frames (the held-out check)."""
    from ..pipeline import fdi_stage

    alarms, hours = 0, 0.0
    for fr in frames:
        res = fdi_stage(fr, vp, acfg)
        alarms += len(res.verdict.events) + len(res.verdict.untrusted_events)
        det = res.detection
        dt = np.diff(det.t, prepend=det.t[0])
        hours += float(np.sum(dt[det.decidable])) / 3600.0
    return alarms, hours


def is_finite(x) -> bool:
    return x is not None and math.isfinite(x)
