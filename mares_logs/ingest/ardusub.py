"""ArduSub logs read as they are: the log's own parameters, per-motor forces, depth
reference, named modes / failsafes / events, and plausibility checks.

A mapping with an ``[ardusub]`` table (the ``ardusub-tlog`` and ``ardusub-dataflash``
presets) runs :func:`apply_ardusub` after its ``[[column]]`` entries. The table names
WHERE things are in this log format (:class:`ArdusubSources`); WHAT ArduSub's numbers
mean (frames, motor factors, mode names, ERR codes, defaults) is in
``mares_logs/data/ardusub.toml``; the thrust curve in ``data/thrust_curves/t200.toml``.

* Parameters (PARAM_VALUE / PARM) with their changes over time -> metadata; used:
  FRAME_CONFIG (frame, motor count, vehicle name), SERVOn_FUNCTION (which output drives
  motor n), MOT_n_DIRECTION (sign; a change during the log applies from its time),
  BARO_SPEC_GRAV / GND_SPEC_GRAV (9800·SG Pa/m, as ArduSub computes depth),
  MOT_PWM_MIN/MAX, BARO2_GND_PRESS. Every default assumed in place of a missing
  parameter is listed.
* ``thrust_m<n>_n`` = MOT_n_DIRECTION · T200(PWM_n, battery voltage), + along motor n's
  vehicle-file direction (docs/vehicle-file.md); ``thrust_m<n>_raw`` = PWM_n [µs].
* Depth: ArduSub's own depth, or pressure referenced so that it agrees with ArduSub's
  own depth (a log that starts underwater keeps ArduSub's stored surface reference;
  nothing assumes the log starts at the surface unless nothing else exists, and then
  says so). Cross-checked, and a log reading above the surface is flagged.
"""

from __future__ import annotations

import functools
import itertools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import config
from ..errors import ConfigError
from ..frame import Provenance, Signal
from .raw import RawLog, RawTable
from .thrust_curves import NEUTRAL_PWM_US, load_curve


# -- where things are in the log (the preset's [ardusub] table) -------------------------
@dataclass(frozen=True)
class FieldRef:
    """One field; ``raw · scale`` is the value in SI (depth: + down [m]; pressure [Pa])."""

    source: str
    field: str
    scale: float = 1.0
    invalid: tuple[float, ...] = ()


@dataclass(frozen=True)
class ParamSource:
    source: str = "PARAM_VALUE"
    name: str = "param_id"
    value: str = "param_value"


@dataclass(frozen=True)
class MotorSource:
    source: str = "SERVO_OUTPUT_RAW"
    field: str = "servo{n}_raw"  # {n} = output number 1..16
    invalid: tuple[float, ...] = (0.0,)  # 0 µs = output not driven
    outputs: int = 16


@dataclass(frozen=True)
class ModeSource:
    source: str = "HEARTBEAT"
    field: str = "custom_mode"
    reason: str = ""  # DataFlash MODE.Rsn


@dataclass(frozen=True)
class ErrSource:
    source: str = "ERR"
    subsystem: str = "Subsys"
    code: str = "ECode"


@dataclass(frozen=True)
class ArdusubSources:
    parameters: ParamSource = ParamSource()
    motors: MotorSource = MotorSource()
    voltage: tuple[FieldRef, ...] = ()
    own_depth: tuple[FieldRef, ...] = ()  # ArduSub's own depth estimates, first usable wins
    pressure: FieldRef | None = None  # the depth sensor's absolute pressure
    pressure_reference_param: str = "BARO2_GND_PRESS"  # that sensor's stored surface pressure
    depth: str = "pressure"  # "pressure" (referenced to own depth) or "own"
    mode: ModeSource | None = None
    err: ErrSource | None = None
    ev: FieldRef | None = None
    curve: str = "t200"

    def __post_init__(self):
        if self.depth not in ("pressure", "own"):
            raise ValueError(f"depth must be \"pressure\" or \"own\", got {self.depth!r}")
        if "{n}" not in self.motors.field:
            raise ValueError("motors.field must contain {n} (the output number)")


def sources_from_dict(d: dict[str, Any], where: str) -> ArdusubSources:
    return config.from_dict(ArdusubSources, d, f"{where}: [ardusub]")


@functools.lru_cache(maxsize=1)
def tables() -> dict[str, Any]:
    """``mares_logs/data/ardusub.toml``."""
    return config.read_toml(config.packaged_data("ardusub.toml"))


# -- parameters ------------------------------------------------------------------------
@dataclass
class ParamLog:
    """Every parameter record: name -> (times [s, log clock], values), in time order."""

    source: str
    history: dict[str, tuple[np.ndarray, np.ndarray]]

    def __contains__(self, name: str) -> bool:
        return name in self.history

    def first(self, name: str) -> float | None:
        h = self.history.get(name)
        return float(h[1][0]) if h is not None else None

    def at(self, name: str, t: np.ndarray, default: float) -> np.ndarray:
        """The value in force at each time; before the first record, the first value (a
        parameter logged after start held before: PARM dumps / GCS downloads come late)."""
        h = self.history.get(name)
        if h is None:  # a read-only view: no per-sample array for a constant
            return np.broadcast_to(np.float64(default), t.shape)
        ts, vs = h
        i = np.clip(np.searchsorted(ts, t, side="right") - 1, 0, ts.size - 1)
        return vs[i]

    def changes(self) -> list[dict[str, Any]]:
        out = []
        for name, (ts, vs) in self.history.items():
            for k in np.flatnonzero(np.diff(vs) != 0) + 1:
                out.append({"t": float(ts[k]), "name": name, "old": float(vs[k - 1]), "new": float(vs[k])})
        return sorted(out, key=lambda c: c["t"])

    def values(self) -> dict[str, float]:
        """Each parameter's first value (the log's configuration at start)."""
        return {n: float(v[0]) for n, (_, v) in sorted(self.history.items())}


def read_parameters(raw: RawLog, src: ParamSource) -> ParamLog:
    table = raw.tables.get(src.source)
    if table is None or src.name not in table.fields or src.value not in table.fields:
        return ParamLog(src.source, {})
    names, vals, t = table.fields[src.name], table.fields[src.value], table.t
    order = np.argsort(t, kind="stable")
    hist: dict[str, list[tuple[float, float]]] = {}
    for i in order:
        v = float(vals[i])
        if not math.isfinite(v):
            continue
        hist.setdefault(str(names[i]).strip("\x00 "), []).append((float(t[i]), v))
    return ParamLog(src.source, {n: (np.array([a for a, _ in h]), np.array([b for _, b in h]))
                                 for n, h in hist.items() if n})


# -- helpers ---------------------------------------------------------------------------
def _field(raw: RawLog, ref: FieldRef, used) -> tuple[np.ndarray, np.ndarray, RawTable] | None:
    """(t, value·scale) of the finite, non-invalid samples, in time order; None if absent."""
    table = raw.tables.get(ref.source)
    if table is None or ref.field not in table.fields:
        return None
    a = table.fields[ref.field]
    if a.dtype.kind not in "fiub":
        return None
    a = a.astype(float, copy=False)
    ok = np.isfinite(a) & np.isfinite(table.t)
    if len(ref.invalid) == 1:
        ok &= a != ref.invalid[0]
    elif ref.invalid:
        ok &= ~np.isin(a, np.asarray(ref.invalid, dtype=float))
    t, v = (table.t, a * ref.scale) if ok.all() else (table.t[ok], a[ok] * ref.scale)
    used.setdefault(table.name, set()).add(ref.field)
    if t.size > 1 and not np.all(t[1:] >= t[:-1]):  # telemetry is nearly always in order
        order = np.argsort(t, kind="stable")
        t, v = t[order], v[order]
    return t, v, table


def _robust_sigma(x: np.ndarray) -> float:
    if x.size < 3:
        return float("nan")
    return float(1.4826 * np.median(np.abs(x - np.median(x))))


def _noise(depth: np.ndarray) -> float:
    """Sample-to-sample noise of a depth series [m] (robust, from first differences)."""
    return _robust_sigma(np.diff(depth)) / math.sqrt(2.0) if depth.size > 3 else float("nan")


def _near(t_from: np.ndarray, v_from: np.ndarray, t_to: np.ndarray,
          max_dt: float) -> tuple[np.ndarray, np.ndarray]:
    """``v_from`` linearly interpolated at ``t_to``; mask of the ``t_to`` within ``max_dt``
    of a ``t_from`` sample (no interpolation across gaps)."""
    if t_from.size == 0:
        return np.full(t_to.shape, np.nan), np.zeros(t_to.shape, bool)
    v = np.interp(t_to, t_from, v_from)
    j = np.clip(np.searchsorted(t_from, t_to), 1, max(t_from.size - 1, 1))
    d = np.minimum(np.abs(t_to - t_from[j - 1]), np.abs(t_from[np.minimum(j, t_from.size - 1)] - t_to))
    ok = (d <= max_dt) & (t_to >= t_from[0]) & (t_to <= t_from[-1])
    return v, ok


def _corr(a: np.ndarray, b: np.ndarray) -> float:
    if a.size < 10:
        return float("nan")
    a, b = a - a.mean(), b - b.mean()
    # elementwise sums, not BLAS dot: on a loaded machine BLAS threads cost more than the sum
    den = math.sqrt(float(np.sum(a * a)) * float(np.sum(b * b)))
    return float(np.sum(a * b) / den) if den > 0 else float("nan")


def _r(x: float, nd: int = 4) -> float | None:
    return None if x is None or not math.isfinite(x) else round(float(x), nd)


# -- the profile -----------------------------------------------------------------------
def apply_ardusub(raw: RawLog, src: ArdusubSources, signals: list[Signal], events: list, used: dict,
                  vehicle_given: str = "") -> dict[str, Any]:
    """Add per-motor, depth and event results to ``signals`` / ``events``; return the
    metadata (parameters, defaults assumed, vehicle, motors, curve, depth reference,
    plausibility) for the frame and ``info``."""
    tab = tables()
    dflt = tab["defaults"]
    params = read_parameters(raw, src.parameters)
    if params.history:
        used.setdefault(src.parameters.source, set()).update({src.parameters.name, src.parameters.value})
    assumed: list[str] = []
    notes: list[str] = []
    meta: dict[str, Any] = {
        "parameters": {"source": src.parameters.source, "count": len(params.history),
                       "values": params.values(), "changes": params.changes()},
        "defaults_assumed": assumed, "notes": notes,
    }
    if not params.history:
        notes.append(f"the log carries no parameters ({src.parameters.source} absent or empty): "
                     "every ArduSub parameter below is a default")

    # frame and vehicle ---------------------------------------------------------------
    fc = params.first("FRAME_CONFIG")
    frame = tab["frame"].get(str(int(fc))) if fc is not None else None
    motor_tab = _motor_outputs(raw, src.motors, params, frame, dflt, assumed)
    motors = motor_tab["motors"]
    if frame is None and fc is None:
        # no FRAME_CONFIG: the frame whose motor count matches the driven outputs
        guess = next((f for f in tab["frame"].values() if f["motors"] == len(motors)), None)
        if guess is not None:
            frame = guess
            assumed.append(f"FRAME_CONFIG absent: {guess['name']} assumed from {len(motors)} driven "
                           f"motor outputs")
    vehicle = _vehicle_choice(fc, frame, vehicle_given, assumed)
    meta["vehicle"] = vehicle
    meta["frame"] = {"FRAME_CONFIG": fc, "name": frame["name"] if frame else None,
                     "motors": frame["motors"] if frame else len(motors)}

    # voltage and curve -----------------------------------------------------------------
    curve = load_curve(src.curve)
    volt_t, volt_v, volt_src = _voltage(raw, src.voltage, float(dflt["min_battery_v"]), used)
    if volt_t is None:
        assumed.append(f"battery voltage: no usable reading ({volt_src}); {curve.nominal_voltage_v:g} V "
                       f"(nominal) used for the {curve.name.upper()} curve")
    else:
        lo, hi = curve.voltage_range
        outside = int(((volt_v < lo) | (volt_v > hi)).sum())
        if outside:
            notes.append(f"battery voltage outside the {curve.name.upper()} data's {lo:g}-{hi:g} V in "
                         f"{outside} of {volt_v.size} samples: clipped to that range")
    pwm_min = params.first("MOT_PWM_MIN")
    pwm_max = params.first("MOT_PWM_MAX")
    if not (pwm_min and pwm_max and pwm_max > pwm_min):
        assumed.append(f"MOT_PWM_MIN/MAX: {dflt['mot_pwm_min']:g}/{dflt['mot_pwm_max']:g} µs "
                       + ("(absent)" if pwm_min is None else f"(log has {pwm_min:g}/{pwm_max:g}: RC3 range)"))
        pwm_min, pwm_max = float(dflt["mot_pwm_min"]), float(dflt["mot_pwm_max"])

    # per-motor forces ------------------------------------------------------------------
    per_motor: dict[int, dict[str, Any]] = {}
    pwm_series: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
    missing_dir = []
    volt_at: dict[int, tuple] = {}  # battery voltage (and curve weights) at a table's times
    for m, out_n in motors.items():
        got = _field(raw, FieldRef(src.motors.source, src.motors.field.format(n=out_n),
                                   invalid=src.motors.invalid), used)
        if got is None or got[0].size == 0:
            continue
        t, pwm, table = got
        name = f"MOT_{m}_DIRECTION"
        if name not in params:
            missing_dir.append(m)
        d = params.at(name, t, float(dflt["direction"]))
        got_v = volt_at.get(id(t))
        if got_v is None or got_v[0].shape != t.shape:
            v = (np.broadcast_to(np.float64(curve.nominal_voltage_v), t.shape) if volt_t is None
                 else np.interp(t, volt_t, volt_v))
            got_v = volt_at[id(t)] = (v, curve.weights(v))
        f = d * curve.force(pwm, got_v[0], weights=got_v[1])
        col = f"thrust_m{m}_n"
        fieldname = src.motors.field.format(n=out_n)
        transform = f"MOT_{m}_DIRECTION * {curve.name}(PWM, battery V)"
        signals.append(Signal(col, t, f, Provenance(table.name, fieldname, None, transform)))
        signals.append(Signal(f"thrust_m{m}_raw", t, pwm,
                              Provenance(table.name, fieldname, None, "as logged")))
        pwm_series[m] = (t, pwm, d)
        dirs = sorted({float(d.min()), float(d.max())})
        per_motor[m] = {"column": col, "output": out_n, "field": f"{table.name}.{fieldname}",
                        "samples": int(t.size), "direction": dirs[0] if len(dirs) == 1 else dirs,
                        "direction_source": "log" if name in params else "default",
                        "pwm_range_us": [float(pwm.min()), float(pwm.max())]}
    if missing_dir:
        assumed.append("MOT_n_DIRECTION absent for motor(s) " + ", ".join(map(str, missing_dir))
                       + f": {dflt['direction']:+g} assumed")
    meta["motors"] = {"outputs": {str(m): o for m, o in motors.items()}, "how": motor_tab["how"],
                      "per_motor": {str(m): v for m, v in per_motor.items()},
                      "pwm_min_us": pwm_min, "pwm_max_us": pwm_max}
    meta["thrust_curve"] = {
        "curve": curve.name, "description": curve.description,
        "voltage_source": volt_src if volt_t is not None else None,
        "voltage_v": ({"median": _r(float(np.median(volt_v)), 3), "min": _r(float(volt_v.min()), 3),
                       "max": _r(float(volt_v.max()), 3)} if volt_t is not None
                      else {"nominal": curve.nominal_voltage_v}),
        "interpolation": "linear in voltage between the published "
                         f"{', '.join(f'{x:g}' for x in curve.voltage_v)} V curves, clipped to their range",
    }

    # depth -----------------------------------------------------------------------------
    sg_name = next((n for n in ("BARO_SPEC_GRAV", "GND_SPEC_GRAV") if n in params), None)
    sg = params.first(sg_name) if sg_name else float(dflt["spec_grav"])
    if sg_name is None:
        assumed.append(f"BARO_SPEC_GRAV / GND_SPEC_GRAV absent: {sg:g} (fresh water) assumed")
    pa_per_m = float(dflt["pa_per_m"]) * sg
    meta["fluid"] = {"spec_grav": sg, "source": sg_name or "default", "pa_per_m": pa_per_m,
                     "density_kg_m3": 1000.0 * sg,
                     "note": "ArduSub depth = (p0 - p) / (9800 * SPEC_GRAV): rho = 1000 * SPEC_GRAV, g = 9.8"}
    depth_meta = _depth(raw, src, params, pa_per_m, float(dflt["depth_noise_floor_m"]), signals, used, notes)
    meta["depth_reference"] = depth_meta

    # events ----------------------------------------------------------------------------
    meta["events"] = _events(raw, src, tab, events, used)

    # plausibility ----------------------------------------------------------------------
    meta["plausibility"] = _plausibility(signals, pwm_series, frame, pwm_min, pwm_max, depth_meta)
    return meta


def _motor_outputs(raw, msrc: MotorSource, params: ParamLog, frame, dflt, assumed) -> dict[str, Any]:
    """motor number -> output number, from SERVOn_FUNCTION (33..40 = Motor1..8) when the
    log has them, else output n = motor n for the driven outputs."""
    base, nmax = int(dflt["servo_function_motor1"]), int(dflt["max_motors"])
    funcs = {k: params.first(f"SERVO{k}_FUNCTION") for k in range(1, msrc.outputs + 1)}
    if any(v is not None for v in funcs.values()):
        motors = {int(v) - base + 1: k for k, v in funcs.items()
                  if v is not None and base <= int(v) < base + nmax}
        how = "SERVOn_FUNCTION (33..40 = Motor1..8)"
    else:
        table = raw.tables.get(msrc.source)
        count = frame["motors"] if frame else nmax
        motors = {}
        for n in range(1, count + 1):
            a = table.fields.get(msrc.field.format(n=n)) if table is not None else None
            if a is not None and np.any(~np.isin(a, np.asarray(msrc.invalid, dtype=float))):
                motors[n] = n
        how = "output n = motor n (the log has no SERVOn_FUNCTION)"
        assumed.append(f"SERVOn_FUNCTION absent: output n = motor n assumed for motors "
                       f"{', '.join(map(str, motors)) or 'none'}")
    return {"motors": dict(sorted(motors.items())), "how": how}


def _vehicle_choice(fc, frame, vehicle_given: str, assumed: list[str]) -> dict[str, Any]:
    name = frame["vehicle"] if frame else None
    if fc is not None:  # the vehicle package owns the FRAME_CONFIG -> shipped vehicle table
        from ..vehicle.params import vehicle_for_frame_config

        name = vehicle_for_frame_config(int(fc)) or name
    if fc is not None:
        why = f"FRAME_CONFIG = {int(fc)}" + (f" ({frame['name']})" if frame else " (unknown frame)")
    elif frame is not None:
        why = f"FRAME_CONFIG absent; {frame['name']} assumed from the driven motor outputs"
    else:
        why = "FRAME_CONFIG absent and motor count matches no known frame"
    out = {"name": name, "from": why, "file": f"vehicle_{name}.toml" if name else None}
    if vehicle_given:
        out.update({"name": vehicle_given, "from": f"--vehicle {vehicle_given} (log suggests "
                    f"{name or 'nothing'}: {why})"})
    return out


def _voltage(raw, refs, vmin: float, used):
    for ref in refs:
        got = _field(raw, ref, used)
        if got is None:
            continue
        t, v, table = got
        ok = v >= vmin
        if ok.any():
            return t[ok], v[ok], f"{table.name}.{ref.field}"
    where = ", ".join(f"{r.source}.{r.field}" for r in refs) or "no voltage source in the mapping"
    return None, None, where + f" (absent, or every reading below {vmin:g} V)"


def _own_depth(raw, src: ArdusubSources, used) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """Every own-depth source with samples that are not all exactly 0 (0 throughout =
    'no depth sensor' in ArduSub telemetry)."""
    out = []
    for ref in src.own_depth:
        got = _field(raw, ref, used)
        if got is not None and got[0].size and np.any(got[1] != 0):
            out.append((f"{got[2].name}.{ref.field}", got[0], got[1]))
    return out


def _depth(raw, src: ArdusubSources, params: ParamLog, pa_per_m: float, floor: float, signals,
           used, notes) -> dict[str, Any]:
    own = _own_depth(raw, src, used)
    press = _field(raw, src.pressure, used) if src.pressure is not None else None
    if press is not None and press[0].size == 0:
        press = None
    stored = params.first(src.pressure_reference_param)
    stored = stored if stored and stored > 0 else None
    out: dict[str, Any] = {"own_depth_sources": [n for n, _, _ in own]}
    t = depth = None
    if src.depth == "pressure" and press is not None:
        tp, p, ptab = press
        p0, how = None, ""
        if own:
            name, to, do = own[0]
            d_at, ok = _near(to, do, tp, max_dt=1.0)
            if ok.sum() >= 3:
                # ArduSub's depth = (p - p0)/(9800 SG) with its own p0: recover that p0
                p0s = p[ok] - pa_per_m * d_at[ok]
                p0 = float(np.median(p0s))
                how = (f"pressure reference from ArduSub's own depth ({name}), median over "
                       f"{int(ok.sum())} samples")
                out["reference_spread_pa"] = _r(_robust_sigma(p0s), 1)
        if p0 is None and stored is not None:
            p0 = stored
            how = f"the log's stored surface pressure {src.pressure_reference_param}"
        if p0 is None:
            n = min(10, p.size)
            p0 = float(np.median(p[:n]))
            how = (f"ASSUMED: median of the first {n} pressure samples (no own depth, no "
                   f"{src.pressure_reference_param}); wrong if the log starts underwater")
            notes.append("depth reference assumed at the log's start (surface start)")
        t, depth = tp, (p - p0) / pa_per_m
        out.update({"method": how, "source": f"{ptab.name}.{src.pressure.field}", "p0_pa": _r(p0, 1),
                    "formula": f"(p - {p0:.1f} Pa) / {pa_per_m:g} Pa/m"})
        if stored is not None:
            out[src.pressure_reference_param] = stored
            out["p0_minus_stored_pa"] = _r(p0 - stored, 1)
        signals.append(Signal("depth_m", t, depth, Provenance(ptab.name, src.pressure.field, None,
                                                              out["formula"])))
    elif own:
        name, t, depth = own[0]
        out.update({"method": f"ArduSub's own depth ({name})", "source": name})
        if src.depth == "pressure":
            out["method"] += " (no pressure source in the log)"
        signals.append(Signal("depth_m", t, depth, Provenance(name.split(".")[0], name.split(".")[1],
                                                              None, "ArduSub's own depth, + down")))
        if press is not None:  # the reference ArduSub used, implied by each sample
            tp, p, _ = press
            d_at, ok = _near(t, depth, tp, max_dt=0.2)
            if ok.sum() >= 3:
                p0s = p[ok] - pa_per_m * d_at[ok]
                out["implied_p0_pa"] = _r(float(np.median(p0s)), 1)
                out["reference_spread_pa"] = _r(_robust_sigma(p0s), 1)
                if stored is not None:
                    out[src.pressure_reference_param] = stored
                    out["p0_minus_stored_pa"] = _r(float(np.median(p0s)) - stored, 1)
    else:
        out["method"] = "none: no pressure and no own depth in the log"
        return out
    # cross-check against every other depth source
    checks = []
    for name, to, do in own:
        if name == out.get("source"):
            continue
        d_at, ok = _near(to, do, t, max_dt=1.0)
        if ok.sum() >= 3:
            diff = depth[ok] - d_at[ok]
            checks.append({"against": name, "samples": int(ok.sum()),
                           "median_diff_m": _r(float(np.median(diff))),
                           "max_abs_diff_m": _r(float(np.max(np.abs(diff))))})
    out["cross_checks"] = checks
    noise = _noise(depth)
    thr = max(3.0 * noise if math.isfinite(noise) else 0.0, floor)
    above = depth < -thr
    out["noise_m"] = _r(noise)
    out["depth_range_m"] = [_r(float(depth.min())), _r(float(depth.max()))]
    out["above_surface"] = {"threshold_m": _r(thr), "samples": int(above.sum()), "of": int(depth.size),
                            "min_depth_m": _r(float(depth.min())), "flag": bool(above.any())}
    if above.any():
        notes.append(f"depth reads above the surface by more than the noise ({int(above.sum())} samples, "
                     f"down to {depth.min():.3f} m): reference or sensor problem, not corrected")
    return out


def _code_text(tab, subsys: str, code: str) -> str:
    codes = tab["err_codes"].get(subsys, tab["err_codes"]["*"] if subsys not in tab["err_codes"] else {})
    text = codes.get(code) or codes.get("*")
    return text.format(code=code) if text else f"code {code}"


def _events(raw, src: ArdusubSources, tab, events: list, used) -> dict[str, Any]:
    fs_reasons = {str(x) for x in tab["failsafe"]["mode_reasons"]}
    fs_err = {str(x) for x in tab["failsafe"]["err_subsystems"]}
    counts = {"mode_change": 0, "failsafe": 0, "err": 0, "ev": 0}
    if src.mode is not None:
        table = raw.tables.get(src.mode.source)
        if table is not None and src.mode.field in table.fields:
            used.setdefault(table.name, set()).add(src.mode.field)
            keys = table.fields[src.mode.field]
            reasons = table.fields.get(src.mode.reason) if src.mode.reason else None
            if reasons is not None:
                used[table.name].add(src.mode.reason)
            order = np.argsort(table.t, kind="stable")
            kf = keys[order].astype(float)
            ok = np.isfinite(table.t[order]) & np.isfinite(kf)
            order, kf = order[ok], kf[ok]
            if reasons is None and order.size:
                # telemetry HEARTBEATs repeat the mode: only a new value is a change (DataFlash
                # MODE records are changes; a repeat there is a re-entry and kept)
                new = np.concatenate([[True], kf[1:] != kf[:-1]])
                order = order[new]
            for i in order:
                k = str(int(keys[i]))
                name = tab["modes"].get(k, f"mode {k}")
                text, kind = name, "mode_change"
                if reasons is not None:
                    r = str(int(reasons[i]))
                    rname = tab["mode_reasons"].get(r, f"reason {r}")
                    text = f"{name} ({rname})"
                    if r in fs_reasons:
                        kind = "failsafe"
                counts[kind] += 1
                events.append((float(table.t[i]), kind, text, table.name))
    if src.err is not None:
        table = raw.tables.get(src.err.source)
        if table is not None and src.err.subsystem in table.fields:
            used.setdefault(table.name, set()).update({src.err.subsystem, src.err.code})
            codes = table.fields.get(src.err.code)
            for i, (ti, s) in enumerate(zip(table.t, table.fields[src.err.subsystem])):
                s = str(int(s))
                c = str(int(codes[i])) if codes is not None else "?"
                sname = tab["err_subsystems"].get(s, f"subsystem {s}")
                kind = "failsafe" if s in fs_err else "other"
                counts["err"] += 1
                counts["failsafe"] += kind == "failsafe"
                text = f"{sname}: {_code_text(tab, s, c)} (ERR {s}/{c})"
                events.append((float(ti), kind, text, table.name))
    if src.ev is not None:
        table = raw.tables.get(src.ev.source)
        if table is not None and src.ev.field in table.fields:
            used.setdefault(table.name, set()).add(src.ev.field)
            for ti, e in zip(table.t, table.fields[src.ev.field]):
                e = str(int(e))
                counts["ev"] += 1
                events.append((float(ti), "other", tab["ev_ids"].get(e, f"event {e}"), table.name))
    return counts


def _plausibility(signals, pwm_series, frame, pwm_min, pwm_max, depth_meta) -> dict[str, Any]:
    out: dict[str, Any] = {}
    out["mixer"] = _mixer_check(pwm_series, frame, pwm_min, pwm_max)
    out["vertical_force_vs_heave"] = _heave_check(signals, frame)
    vert = next((g for g in out["mixer"] if g.get("group") == "vertical" and "suspect_motors" in g), None)
    if vert is not None:
        # the mixer cannot see an overall sign of the group: the heave response can
        flip = vert["suspect_motors"]
        rest = [m for m in vert["motors"] if m not in flip]
        alts = {}
        for label, ms in ((flip, flip), (rest, rest)):
            h = _heave_check(signals, frame, flip=set(ms))
            alts[", ".join(map(str, label))] = h.get("corr_with_heave_accel"), h.get("corr_with_heave_rate")
        out["vertical_force_vs_heave"]["if_reversed"] = {
            f"motors {k}": {"corr_with_heave_accel": a, "corr_with_heave_rate": r}
            for k, (a, r) in alts.items()}
    out["depth_sources"] = depth_meta.get("cross_checks", [])
    return out


#: the plausibility checks are statistics over the log: at most this many samples each
MAX_CHECK_SAMPLES = 5_000


def _common(pwm_series, motors, max_rows: int) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """Rows where every motor in ``motors`` has a sample at the same time (every k-th row
    when there are more than ``max_rows``: the checks are statistics)."""
    if any(m not in pwm_series for m in motors):
        return None
    t = pwm_series[motors[0]][0]
    if all(pwm_series[m][0] is t or np.array_equal(pwm_series[m][0], t) for m in motors[1:]):
        # the usual case: every motor from the same table, no invalid sample
        k = max(1, t.size // max_rows)
        return (t[::k], np.stack([pwm_series[m][1][::k] for m in motors], axis=1),
                np.stack([pwm_series[m][2][::k] for m in motors], axis=1))
    for m in motors[1:]:
        t = np.intersect1d(t, pwm_series[m][0])
    if t.size == 0:
        return None
    pw = np.stack([pwm_series[m][1][np.searchsorted(pwm_series[m][0], t)] for m in motors], axis=1)
    d = np.stack([pwm_series[m][2][np.searchsorted(pwm_series[m][0], t)] for m in motors], axis=1)
    return t, pw, d


def _mixer_check(pwm_series, frame, pwm_min, pwm_max) -> list[dict[str, Any]]:
    """Each motor group's outputs against the mixer: out = A·demand, so any v with vᵀA = 0
    gives vᵀout = 0 at every sample (Heavy verticals: out5 − out6 − out7 + out8; the four
    horizontals: their sum). With out_n = dir_n·(PWM_n − 1500)/range, a motor whose log
    direction is not the one ArduSub applied leaves a residual 2·v_n·out_n: flipping that
    motor's sign removes it. Reported when it cuts the residual by more than half."""
    if frame is None:
        return [{"result": "not checked: unknown frame"}]
    A = np.asarray(frame["factors"], dtype=float)
    vertical = list(frame["vertical"])
    groups = {"horizontal": [m for m in range(1, frame["motors"] + 1) if m not in vertical],
              "vertical": vertical}
    res = []
    for gname, ms in groups.items():
        entry: dict[str, Any] = {"group": gname, "motors": ms}
        sub = A[[m - 1 for m in ms]]
        _, s, vt = np.linalg.svd(sub.T)
        null = vt[np.sum(s > 1e-9):]
        if null.shape[0] == 0:
            entry["result"] = "not checkable: the mixer drives these motors independently"
            res.append(entry)
            continue
        com = _common(pwm_series, ms, 2 * MAX_CHECK_SAMPLES)
        if com is None:
            entry["result"] = "not checked: motors missing or never sampled together"
            res.append(entry)
            continue
        _, pw, d = com
        step = max(1, pw.shape[0] // (2 * MAX_CHECK_SAMPLES))  # a statistic: a subset does
        pw, d = pw[::step], d[::step]
        span = np.where(pw >= NEUTRAL_PWM_US, pwm_max - NEUTRAL_PWM_US, NEUTRAL_PWM_US - pwm_min)
        out = d * (pw - NEUTRAL_PWM_US) / span
        active = (np.abs(out).max(axis=1) > 0.05) & (np.abs(out).max(axis=1) < 0.98)  # moving, not clipped
        entry["samples"] = int(active.sum())
        if active.sum() < 10:
            entry["result"] = "not checked: fewer than 10 samples with the motors running unclipped"
            res.append(entry)
            continue
        o = out[active]
        v = null[0]
        scale = float(np.sqrt(np.mean(o ** 2)))
        signs = np.array(list(itertools.product((1.0, -1.0), repeat=len(ms))))
        r = o * v
        gram = np.einsum("ni,nj->ij", r, r) / r.shape[0]  # mean of (s . r)^2 = s G s for each s
        resid = np.sqrt(np.maximum(np.einsum("pi,ij,pj->p", signs, gram, signs), 0.0)) / scale
        base = float(resid[0])  # all +1: the directions as used
        # s and -s leave the same residual (an overall sign the mixer cannot see): keep the
        # one with fewer flips
        k = int(np.argmin(resid + 1e-9 * (signs < 0).sum(axis=1)))
        best, flip = float(resid[k]), [m for m, sg in zip(ms, signs[k]) if sg < 0]
        if len(flip) > len(ms) / 2:
            flip = [m for m in ms if m not in flip]
        other = [m for m in ms if m not in flip]
        entry["residual_rel"] = _r(base, 3)
        if base > 0.1 and best < 0.5 * base and flip:
            entry["suspect_motors"] = flip
            alt = f" (or, the same to the mixer, motors {', '.join(map(str, other))})" \
                if len(flip) == len(other) else ""
            entry["result"] = (f"motor(s) {', '.join(map(str, flip))}{alt} look reversed relative to "
                               f"MOT_n_DIRECTION as used (mixer residual {base:.2f} -> {best:.2f} "
                               "of the outputs' rms if reversed)")
        else:
            entry["result"] = "consistent with MOT_n_DIRECTION as used"
        res.append(entry)
    return res


def _heave_check(signals, frame, flip: set[int] = frozenset()) -> dict[str, Any]:
    """Sign of the total vertical force against the depth's acceleration (both + down):
    positive correlation is what a right sign gives; rate too (damping-dominated)."""
    by = {s.column: s for s in signals}
    vertical = list(frame["vertical"]) if frame else []
    cols = [f"thrust_m{m}_n" for m in vertical]
    if not vertical or any(c not in by for c in cols) or "depth_m" not in by:
        return {"result": "not checked: vertical motors or depth missing"}
    dep = by["depth_m"]
    t_f = by[cols[0]].t
    same = all(by[c].t is t_f or np.array_equal(by[c].t, t_f) for c in cols[1:])
    if not same:
        for c in cols[1:]:
            t_f = np.intersect1d(t_f, by[c].t)
    if t_f.size < 20 or dep.t.size < 20:
        return {"result": "not checked: too few samples"}
    fz = sum((-1.0 if m in flip else 1.0) * (by[c].values if same else
                                              by[c].values[np.searchsorted(by[c].t, t_f)])
             for m, c in zip(vertical, cols))
    dt = float(np.median(np.diff(dep.t)))
    if not dt > 0:
        return {"result": "not checked: depth timing"}
    start, end = max(dep.t[0], t_f[0]), min(dep.t[-1], t_f[-1])
    step = max(dt, 0.1, (end - start) / MAX_CHECK_SAMPLES)  # 10 Hz is plenty for heave
    grid = np.arange(start, end, step)
    if grid.size < 50:
        return {"result": "not checked: depth and thrust overlap too short"}
    z = np.interp(grid, dep.t, dep.values)
    win = max(int(round(1.0 / step)), 1)  # 1 s moving average before differentiating
    ker = np.ones(win) / win
    zs = np.convolve(z, ker, mode="same")
    w = np.gradient(zs, step)
    a = np.gradient(np.convolve(w, ker, mode="same"), step)
    f = np.convolve(np.interp(grid, t_f, fz), ker, mode="same")
    keep = slice(win, grid.size - win)
    f, w, a = f[keep], w[keep], a[keep]
    ca, cw = _corr(f, a), _corr(f, w)
    if float(np.std(zs)) < 0.05 or float(np.std(f)) < 0.5:
        return {"result": "not decidable: depth or total vertical force hardly varies",
                "corr_with_heave_accel": _r(ca, 3), "corr_with_heave_rate": _r(cw, 3),
                "depth_std_m": _r(float(np.std(zs))), "force_std_n": _r(float(np.std(f)), 2)}
    out = {"corr_with_heave_accel": _r(ca, 3), "corr_with_heave_rate": _r(cw, 3), "samples": int(f.size)}
    if ca > 0.1 or (ca > -0.05 and cw > 0.2):
        out["result"] = "consistent: more downward force, more downward acceleration"
    elif ca < -0.1:
        out["result"] = "OPPOSITE: the vertical force's sign disagrees with the heave acceleration"
    else:
        out["result"] = "undecided (weak correlation)"
    return out


def check_sources(d: dict[str, Any], where: str) -> ArdusubSources:
    try:
        return sources_from_dict(d, where)
    except ConfigError:
        raise
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{where}: [ardusub]: {exc}") from None
