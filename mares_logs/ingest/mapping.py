"""Mapping files: which raw table/field becomes which frame column, and how its units change.

A mapping is a TOML file (README, "Mapping files", documents every key) loaded strictly
into the frozen dataclasses below, then applied to a :class:`~mares_logs.ingest.raw.RawLog`
by :func:`apply_mapping`, which returns frame :class:`~mares_logs.frame.Signal` objects,
an events table and a :class:`MappingReport` of what was mapped, what was not and what
was dropped (counted, never silently).

Per ``[[column]]`` entry, each sample goes through (in this order):

1. drop raw values that are non-finite, listed in ``invalid`` or outside ``valid_range``
   (counted as ``invalid``);
2. store the raw value in ``raw_column`` if given;
3. ``v = raw · scale + offset``;
4. ``unit``: conversion of the result to SI (``"deg"`` → rad, ``"mm"`` → m, ``"hPa"`` → Pa...);
5. ``transform`` (``pressure_to_depth``, ``pwm_to_force``, ``quaternion_to_pitch``...);
6. ``v = v · sign``;
7. drop values outside the frame column's physical bounds (counted as ``out_of_bounds``).

A combined entry (``combine_fields = [...]`` + ``combine = "sum"|"mean"``, e.g. the two
thrusters of a vertical pair) runs steps 1 and 3-5 on each field separately (invalid values
counted per field in ``invalid_by_field``), multiplies each field's result by its
``combine_signs`` entry, keeps only the samples where every field is valid (the others are
dropped and counted once in ``invalid``: a sum with a missing term would be a wrong force,
not a smaller one), sums or averages the fields, then applies steps 6 and 7. Its
``raw_column`` holds the FIRST field's raw value as logged, at the kept samples.

Several entries may name the same column: they are alternatives, tried in file order;
the first whose source table and fields exist with at least one valid sample is used.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from .. import config
from ..errors import ConfigError
from ..frame import COLUMN_BY_NAME, EVENT_KINDS, MODES, Provenance, Signal
from ..frame.columns import STRING_COLUMNS
from ..frame.core import EXTENSION_PREFIX
from . import transforms as tf
from .raw import RawLog, RawTable

#: transform name -> needs a quaternion (4 fields)
TRANSFORMS = ("none", "deg_to_rad", "negate", "pressure_to_depth", "pwm_to_force",
              "quaternion_to_roll", "quaternion_to_pitch", "quaternion_to_yaw")

#: ``combine`` -> how the converted fields of a ``combine_fields`` entry become one value
COMBINE: dict[str, Any] = {"sum": np.sum, "mean": np.mean}

#: ``unit`` shorthand: factor to SI applied after scale/offset.
UNITS: dict[str, float] = {
    "": 1.0, "si": 1.0, "rad": 1.0, "rad/s": 1.0, "m": 1.0, "m/s": 1.0, "Pa": 1.0, "N": 1.0,
    "deg": math.pi / 180.0, "deg/s": math.pi / 180.0, "cdeg": math.pi / 18000.0,
    "cdeg/s": math.pi / 18000.0, "mrad": 1e-3, "mrad/s": 1e-3,
    "mm": 1e-3, "cm": 1e-2, "km": 1e3, "mm/s": 1e-3, "cm/s": 1e-2, "knot": 1852.0 / 3600.0,
    "hPa": 100.0, "mbar": 100.0, "kPa": 1e3, "bar": 1e5, "psi": 6894.757293168,
}


# -- the mapping file, as frozen dataclasses --------------------------------------------
#: decoder names a mapping's ``formats`` may list (mares_logs.ingest.registry)
FORMAT_NAMES = ("mcap", "tlog", "dataflash", "rosbag1", "rosbag2", "ulog", "csv", "parquet")


@dataclass(frozen=True)
class MappingInfo:
    name: str
    description: str = ""
    formats: tuple[str, ...] = ()
    detect_tables: tuple[str, ...] = ()  # all must be present (table or schema names)
    detect_any: tuple[str, ...] = ()  # at least one must be present
    #: text the log must contain: each {source = TABLE, field = FIELD, prefix = TEXT} needs a
    #: value of TABLE.FIELD among its first rows starting with TEXT (e.g. a writer's MSG banner)
    detect_text: tuple[dict[str, str], ...] = dataclasses.field(
        default=(), metadata={config.OMIT_DEFAULT: True})
    priority: int = 0

    def __post_init__(self):
        bad = [f for f in self.formats if f not in FORMAT_NAMES]
        if bad:
            raise ValueError(f"formats: unknown format(s) {bad}; known: {list(FORMAT_NAMES)}")
        for i, d in enumerate(self.detect_text):
            if set(d) != {"source", "field", "prefix"} or not all(d.values()):
                raise ValueError(f"detect_text[{i}]: give source, field and prefix (non-empty), got {d}")

    @property
    def detected_by(self) -> list[str]:
        return [*(self.detect_tables or self.detect_any),
                *(f"{d['source']}.{d['field']} '{d['prefix']}…'" for d in self.detect_text)]


@dataclass(frozen=True)
class Params:
    fluid_density_kg_m3: Any = "vehicle"  # number, or "vehicle" (rigid_body.rho_kg_m3)
    gravity_m_s2: Any = "vehicle"  # number, or "vehicle" (rigid_body.g_m_s2)
    surface_pressure_pa: Any = "auto"  # number, or "auto": median of the first samples
    surface_samples: int = 10
    thrust_curve: Any = "vehicle"  # "vehicle" or {pwm_us = [...], force_n = [...]}

    def __post_init__(self):
        for key, (lo, hi) in (("fluid_density_kg_m3", (900.0, 1300.0)), ("gravity_m_s2", (9.0, 10.5))):
            v = getattr(self, key)
            if v != "vehicle" and (isinstance(v, bool) or not isinstance(v, int | float)
                                   or not lo <= v <= hi):
                raise ValueError(f"{key} must be a number in [{lo:g}, {hi:g}] or \"vehicle\", got {v!r}")
        v = self.surface_pressure_pa
        if v != "auto" and (isinstance(v, bool) or not isinstance(v, int | float) or not 0 <= v <= 2e5):
            raise ValueError(f"surface_pressure_pa must be a number in [0, 200000] Pa or \"auto\", got {v!r}")
        if self.surface_samples < 1:
            raise ValueError("surface_samples must be >= 1")
        tc = self.thrust_curve
        if tc != "vehicle":
            if not isinstance(tc, dict) or set(tc) != {"pwm_us", "force_n"}:
                raise ValueError("thrust_curve must be \"vehicle\" or a table {pwm_us = [...], "
                                 "force_n = [...]}")
            from ..vehicle.params import ThrustCurve

            ThrustCurve(tuple(float(x) for x in tc["pwm_us"]), tuple(float(x) for x in tc["force_n"]))


@dataclass(frozen=True)
class ColumnMap:
    name: str
    source: str = ""  # table name: topic, message type, or NAME[instance]
    source_schema: str = ""  # or: any table with this schema / message type name
    field: str = ""  # flattened field path (quaternion transforms: the prefix of .x .y .z .w)
    fields: tuple[str, ...] = ()  # quaternion transforms: the 4 component fields explicitly
    combine_fields: tuple[str, ...] = ()  # >= 2 fields of the table, converted each, then combined
    combine: str = ""  # with combine_fields: "sum" (forces of a thruster pair) or "mean"
    combine_signs: tuple[float, ...] = ()  # with combine_fields: per-field factor (default all +1)
    quaternion_order: str = "xyzw"  # order of ``fields``: "xyzw" (ROS) or "wxyz" (MAVLink q1..q4)
    frame: str = "ned"  # quaternion frame pair: "ned" (NED/FRD) or "enu" (ROS ENU/FLU)
    scale: float = 1.0
    offset: float = 0.0
    unit: str = ""
    transform: str = "none"
    sign: float = 1.0
    invalid: tuple[float, ...] = ()
    valid_range: tuple[float, float] | None = None
    raw_column: str = ""
    constant: str = ""  # text columns: this value at every sample time of the source
    values: dict[str, str] = dataclasses.field(default_factory=dict)  # text columns: raw text/number -> value

    def __post_init__(self):
        if self.name not in COLUMN_BY_NAME and not self.name.startswith(EXTENSION_PREFIX):
            raise ValueError(f"unknown frame column '{self.name}' (see README column table, or prefix "
                             f"it '{EXTENSION_PREFIX}')")
        if self.name in ("t_s", "mode"):
            raise ValueError(f"column '{self.name}' cannot be mapped with [[column]]"
                             + (" (use the [mode] table)" if self.name == "mode" else ""))
        if bool(self.source) == bool(self.source_schema):
            raise ValueError(f"column '{self.name}': give exactly one of source or source_schema")
        if self.transform not in TRANSFORMS:
            raise ValueError(f"column '{self.name}': unknown transform '{self.transform}' "
                             f"(known: {', '.join(TRANSFORMS)})")
        if self.unit not in UNITS:
            raise ValueError(f"column '{self.name}': unknown unit '{self.unit}' "
                             f"(known: {', '.join(u for u in UNITS if u)})")
        if self.frame not in tf.QUATERNION_FRAMES:
            raise ValueError(f"column '{self.name}': frame must be 'ned' or 'enu'")
        if self.quaternion_order not in ("xyzw", "wxyz"):
            raise ValueError(f"column '{self.name}': quaternion_order must be 'xyzw' or 'wxyz'")
        if self.is_quaternion and self.combine_fields:
            raise ValueError(f"column '{self.name}': combine_fields cannot be used with quaternion "
                             "transforms")
        if self.is_quaternion:
            if self.fields and len(self.fields) != 4:
                raise ValueError(f"column '{self.name}': fields must list 4 quaternion components")
            if not self.fields and not self.field:
                raise ValueError(f"column '{self.name}': quaternion transforms need field (prefix of "
                                 ".x .y .z .w) or fields")
        elif self.combine_fields:
            self._check_combine()
        elif not self.field and not self.constant:
            raise ValueError(f"column '{self.name}': missing key 'field'")
        if not self.combine_fields and (self.combine or self.combine_signs):
            raise ValueError(f"column '{self.name}': combine / combine_signs need combine_fields")
        if self.raw_column and self.raw_column not in COLUMN_BY_NAME \
                and not self.raw_column.startswith(EXTENSION_PREFIX):
            raise ValueError(f"column '{self.name}': unknown raw_column '{self.raw_column}'")
        text = self.name in STRING_COLUMNS
        if (self.constant or self.values) and not text:
            raise ValueError(f"column '{self.name}': constant/values are for text columns only")
        if self.valid_range is not None and not self.valid_range[0] <= self.valid_range[1]:
            raise ValueError(f"column '{self.name}': valid_range must be [low, high]")
        if not math.isfinite(self.scale) or not math.isfinite(self.offset) or not math.isfinite(self.sign):
            raise ValueError(f"column '{self.name}': scale, offset and sign must be finite")

    def _check_combine(self) -> None:
        where = f"column '{self.name}'"
        if self.field or self.fields:
            raise ValueError(f"{where}: give either field or combine_fields, not both")
        if self.name in STRING_COLUMNS:
            raise ValueError(f"{where}: combine_fields is for numeric columns only")
        if len(self.combine_fields) < 2 or len(set(self.combine_fields)) != len(self.combine_fields):
            raise ValueError(f"{where}: combine_fields must list at least 2 different fields")
        if self.combine not in COMBINE:
            raise ValueError(f"{where}: combine must be one of {', '.join(COMBINE)} "
                             f"(with combine_fields), got '{self.combine}'")
        if self.combine_signs:
            if len(self.combine_signs) != len(self.combine_fields):
                raise ValueError(f"{where}: combine_signs must have one entry per combine_fields entry")
            if not all(math.isfinite(x) for x in self.combine_signs):
                raise ValueError(f"{where}: combine_signs must be finite")

    @property
    def is_combined(self) -> bool:
        return bool(self.combine_fields)

    @property
    def field_label(self) -> str:
        """How the report and provenance name the source field(s)."""
        if self.is_combined:
            return f"{self.combine}({', '.join(self.combine_fields)})"
        return self.field or ",".join(self.component_fields())

    @property
    def is_quaternion(self) -> bool:
        return self.transform.startswith("quaternion_to_")

    @property
    def source_label(self) -> str:
        return self.source or f"schema:{self.source_schema}"

    def component_fields(self) -> tuple[str, ...]:
        """Fields read: one, the combined ones, or the quaternion's 4 in x, y, z, w order."""
        if self.is_combined:
            return self.combine_fields
        if not self.is_quaternion:
            return (self.field,) if self.field else ()
        if self.fields:
            f = self.fields
            return f if self.quaternion_order == "xyzw" else (f[1], f[2], f[3], f[0])
        return tuple(f"{self.field}.{c}" for c in "xyzw")


@dataclass(frozen=True)
class EventMap:
    source: str = ""
    source_schema: str = ""
    field: str = "text"
    kind: str = "message"
    kind_field: str = ""  # take the kind from this field instead (unknown kinds -> "other")

    def __post_init__(self):
        if bool(self.source) == bool(self.source_schema):
            raise ValueError("[[event]]: give exactly one of source or source_schema")
        if self.kind not in EVENT_KINDS:
            raise ValueError(f"[[event]]: kind must be one of {list(EVENT_KINDS)}, got '{self.kind}'")

    @property
    def source_label(self) -> str:
        return self.source or f"schema:{self.source_schema}"


@dataclass(frozen=True)
class ModeMap:
    source: str = ""
    source_schema: str = ""
    field: str = "mode"
    values: dict[str, str] = dataclasses.field(default_factory=dict)  # raw value (as text) -> mode
    default: str = "other"  # for raw values not in ``values``
    events: bool = True  # add a mode_change event where the mode changes

    def __post_init__(self):
        if bool(self.source) == bool(self.source_schema):
            raise ValueError("[mode]: give exactly one of source or source_schema")
        for k, v in list(self.values.items()) + [("default", self.default)]:
            if v not in MODES:
                raise ValueError(f"[mode]: value for '{k}' must be one of {list(MODES)}, got '{v}'")

    @property
    def source_label(self) -> str:
        return self.source or f"schema:{self.source_schema}"


@dataclass(frozen=True)
class Mapping:
    info: MappingInfo
    columns: tuple[ColumnMap, ...] = ()
    events: tuple[EventMap, ...] = ()
    mode: ModeMap | None = None
    decoder: dict[str, Any] = dataclasses.field(default_factory=dict)
    params: Params = dataclasses.field(default_factory=Params)
    path: str = ""
    #: ``[ardusub]``: where an ArduSub log keeps parameters, motor outputs, battery
    #: voltage, depth, modes and ERR/EV (see :mod:`mares_logs.ingest.ardusub`)
    ardusub: Any = None

    @property
    def name(self) -> str:
        return self.info.name

    def with_params(self, **overrides: Any) -> Mapping:
        try:
            return dataclasses.replace(self, params=dataclasses.replace(self.params, **overrides))
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"mapping '{self.name}': invalid parameter override ({exc})") from None


_TOP_KEYS = {"mapping", "decoder", "params", "column", "event", "mode", "ardusub"}


def mapping_from_dict(data: dict[str, Any], where: str = "mapping") -> Mapping:
    """Strict: unknown keys, wrong types and invalid values are :class:`ConfigError`."""
    unknown = sorted(set(data) - _TOP_KEYS)
    if unknown:
        raise ConfigError(f"{where}: unknown top-level key(s) {unknown}; known: {sorted(_TOP_KEYS)}")
    if "mapping" not in data:
        raise ConfigError(f"{where}: missing [mapping] table (with at least name = \"...\")")
    info = config.from_dict(MappingInfo, data["mapping"], f"{where}: [mapping]")
    decoder = data.get("decoder", {})
    if not isinstance(decoder, dict):
        raise ConfigError(f"{where}: [decoder] must be a table")
    params = config.from_dict(Params, data.get("params", {}), f"{where}: [params]")
    cols_raw = data.get("column", [])
    if not isinstance(cols_raw, list):
        raise ConfigError(f"{where}: 'column' must be an array of tables ([[column]])")
    columns = tuple(config.from_dict(ColumnMap, c, f"{where}: [[column]] #{i + 1}"
                                     + (f" ({c.get('name')})" if isinstance(c, dict) else ""))
                    for i, c in enumerate(cols_raw))
    ev_raw = data.get("event", [])
    if not isinstance(ev_raw, list):
        raise ConfigError(f"{where}: 'event' must be an array of tables ([[event]])")
    events = tuple(config.from_dict(EventMap, e, f"{where}: [[event]] #{i + 1}")
                   for i, e in enumerate(ev_raw))
    mode = config.from_dict(ModeMap, data["mode"], f"{where}: [mode]") if "mode" in data else None
    ardusub = None
    if "ardusub" in data:
        from .ardusub import check_sources

        if not isinstance(data["ardusub"], dict):
            raise ConfigError(f"{where}: [ardusub] must be a table")
        ardusub = check_sources(data["ardusub"], where)
    return Mapping(info=info, columns=columns, events=events, mode=mode, decoder=dict(decoder),
                   params=params, path=where, ardusub=ardusub)


def load_mapping(path: str | Path) -> Mapping:
    """Read and validate a mapping TOML file."""
    path = Path(path)
    data = config.read_toml(path)
    return mapping_from_dict(data, str(path))


# -- presets -------------------------------------------------------------------------------
def preset_paths() -> list[Path]:
    folder = resources.files("mares_logs.ingest") / "presets"
    return sorted(Path(str(p)) for p in folder.iterdir() if p.name.endswith(".toml"))


def presets() -> list[Mapping]:
    out = []
    for p in preset_paths():
        out.append(mapping_from_dict(config.read_toml(p), f"preset {p.name}"))
    return out


def preset_by_name(name: str) -> Mapping:
    for m in presets():
        if m.name == name:
            return m
    raise ConfigError(f"unknown mapping preset '{name}' (built-in: {', '.join(m.name for m in presets())})")


def normalise_schema(name: str) -> str:
    """ROS 2 schema names with and without ``/msg/`` compare equal."""
    return name.replace("/msg/", "/")


def _names_present(raw: RawLog) -> set[str]:
    names = set(raw.tables)
    names.update(normalise_schema(t.schema_name) for t in raw.tables.values() if t.schema_name)
    return names


def preset_matches(m: Mapping, raw: RawLog) -> bool:
    if m.info.formats and raw.format not in m.info.formats:
        return False
    present = _names_present(raw)
    if any(normalise_schema(n) not in present for n in m.info.detect_tables):
        return False
    if m.info.detect_any and not any(normalise_schema(n) in present for n in m.info.detect_any):
        return False
    for d in m.info.detect_text:
        if not _has_text(raw, d["source"], d["field"], d["prefix"]):
            return False
    return bool(m.info.detect_tables or m.info.detect_any or m.info.detect_text)


def _has_text(raw: RawLog, table: str, field: str, prefix: str, rows: int = 20) -> bool:
    t = raw.tables.get(table)
    values = t.fields.get(field) if t is not None else None
    if values is None:
        return False
    return any(isinstance(v, str) and v.startswith(prefix) for v in values[:rows])


def select_preset(raw: RawLog, candidates: list[Mapping] | None = None) -> tuple[Mapping | None, str]:
    """The best built-in preset for ``raw`` and a sentence saying why (or why none)."""
    cands = presets() if candidates is None else candidates
    matching = [m for m in cands if preset_matches(m, raw)]
    if not matching:
        fmt = [m.name for m in cands if not m.info.formats or raw.format in m.info.formats]
        return None, (f"no built-in preset matches this {raw.format} log (tried: "
                      f"{', '.join(fmt) or 'none for this format'})")

    def score(m: Mapping) -> tuple[int, int]:
        return (m.info.priority, len({c.name for c in m.columns if _resolve_table(raw, c) is not None}))

    matching.sort(key=score, reverse=True)
    best = matching[0]
    why = f"preset '{best.name}' (matched {', '.join(best.info.detected_by)}"
    if len(matching) > 1:
        why += f"; also matched: {', '.join(m.name for m in matching[1:])}"
    return best, why + ")"


# -- applying a mapping ----------------------------------------------------------------------
@dataclass
class ColumnReport:
    column: str
    source: str
    field: str
    transform: str
    samples_in: int = 0
    samples_out: int = 0
    invalid: int = 0  # non-finite raw, listed in `invalid`, outside `valid_range`, bad quaternion
    out_of_bounds: int = 0  # outside the frame column's physical bounds after conversion
    note: str = ""
    #: combined entries: each field's own invalid raw values (a sample can count in several)
    invalid_by_field: dict[str, int] = dataclasses.field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        d = dict(self.__dict__)
        d["invalid_by_field"] = dict(self.invalid_by_field)
        return d


@dataclass
class MappingReport:
    mapping: str = ""
    columns: list[ColumnReport] = dataclasses.field(default_factory=list)
    missing: dict[str, str] = dataclasses.field(default_factory=dict)  # column -> why no entry could be used
    unmapped_tables: list[str] = dataclasses.field(default_factory=list)
    unmapped_fields: dict[str, list[str]] = dataclasses.field(default_factory=dict)
    events: int = 0
    notes: list[str] = dataclasses.field(default_factory=list)
    #: the ``[ardusub]`` step's results (parameters, defaults assumed, vehicle, motors,
    #: thrust curve, depth reference, plausibility); empty for other mappings
    ardusub: dict[str, Any] = dataclasses.field(default_factory=dict)

    @property
    def mapped(self) -> list[str]:
        return [c.column for c in self.columns]

    def dropped_total(self) -> int:
        return sum(c.invalid + c.out_of_bounds for c in self.columns)

    def to_dict(self) -> dict[str, Any]:
        return {"mapping": self.mapping, "columns": [c.to_dict() for c in self.columns],
                "missing": dict(self.missing), "unmapped_tables": list(self.unmapped_tables),
                "unmapped_fields": {k: list(v) for k, v in self.unmapped_fields.items()},
                "events": self.events, "notes": list(self.notes), "ardusub": self.ardusub}


@dataclass
class MappingResult:
    signals: list[Signal]
    event_tuples: list[tuple[float, str, str, str]]  # (t on the log's clock [s], kind, text, source)
    report: MappingReport

    @property
    def events(self):
        """The events as a DataFrame (columns t_s, kind, text, source; t_s on the log's clock)."""
        from ..frame.table import events_frame

        return events_frame(self.event_tuples)


def _resolve_table(raw: RawLog, source: Any) -> RawTable | None:
    """Table named ``source.source`` or the largest table with schema ``source.source_schema``."""
    if source.source:
        return raw.tables.get(source.source)
    want = normalise_schema(source.source_schema)
    cands = [t for t in raw.tables.values() if normalise_schema(t.schema_name) == want]
    return max(cands, key=len) if cands else None


class _Context:
    """Lazily resolved vehicle-dependent parameters."""

    def __init__(self, params: Params, vehicle):
        self.params = params
        self._vehicle = vehicle

    @property
    def vehicle(self):
        if self._vehicle is None:
            from ..vehicle import load_vehicle

            self._vehicle = load_vehicle()
        return self._vehicle

    def rho(self) -> float:
        v = self.params.fluid_density_kg_m3
        return float(self.vehicle.rigid_body.rho_kg_m3 if v == "vehicle" else v)

    def g(self) -> float:
        v = self.params.gravity_m_s2
        return float(self.vehicle.rigid_body.g_m_s2 if v == "vehicle" else v)

    def thrust_curve(self):
        tc = self.params.thrust_curve
        if tc == "vehicle":
            return self.vehicle.thrust_curve
        from ..vehicle.params import ThrustCurve

        return ThrustCurve(tuple(float(x) for x in tc["pwm_us"]), tuple(float(x) for x in tc["force_n"]))


def _numeric(a: np.ndarray) -> np.ndarray | None:
    if a.dtype.kind in "fiub":
        return a.astype(float, copy=False)
    try:
        return np.array([np.nan if v is None else float(v) for v in a], dtype=float)
    except (TypeError, ValueError):
        return None


def _describe_transform(c: ColumnMap, ctx: _Context, p0: float | None) -> str:
    parts = []
    if c.scale != 1.0 or c.offset != 0.0:
        parts.append(f"raw*{c.scale:g}{c.offset:+g}")
    if c.unit and UNITS[c.unit] != 1.0:
        parts.append(f"{c.unit}->SI")
    if c.transform == "pressure_to_depth":
        parts.append(f"(p - {p0:.1f} Pa)/({ctx.rho():g}*{ctx.g():g})")
    elif c.transform != "none":
        parts.append(c.transform + (f"[{c.frame}]" if c.is_quaternion else ""))
    if c.is_combined:
        signs = c.combine_signs or (1.0,) * len(c.combine_fields)
        terms = [("-" if s < 0 else "+") + (f"{abs(s):g}*" if abs(s) != 1.0 else "") + f
                 for s, f in zip(signs, c.combine_fields)]
        expr = " ".join(terms).removeprefix("+")
        parts.append(f"per field, then {c.combine}({expr})")
    if c.sign != 1.0:
        parts.append(f"*{c.sign:g}")
    return ", ".join(parts) or "as logged"


def _valid_raw(c: ColumnMap, a: np.ndarray) -> np.ndarray:
    """Step 1 on one field: finite, not listed in ``invalid``, inside ``valid_range``."""
    ok = np.isfinite(a)
    if c.invalid:
        ok &= ~np.isin(a, np.asarray(c.invalid, dtype=float))
    if c.valid_range is not None:
        ok &= (a >= c.valid_range[0]) & (a <= c.valid_range[1])
    return ok


def _convert(c: ColumnMap, raw_v: np.ndarray, ctx: _Context) -> tuple[np.ndarray, float | None]:
    """Steps 3-5 on one field: scale/offset, unit to SI, transform (not ``sign``).
    Returns the values and the surface pressure p0 [Pa] when pressure_to_depth used one."""
    v = tf.scale_offset(raw_v, c.scale, c.offset) * UNITS[c.unit]
    p0 = None
    if c.transform == "deg_to_rad":
        v = tf.deg_to_rad(v)
    elif c.transform == "negate":
        v = tf.negate(v)
    elif c.transform == "pressure_to_depth":
        sp = ctx.params.surface_pressure_pa
        p0 = tf.surface_pressure_auto(v, ctx.params.surface_samples) if sp == "auto" else float(sp)
        ok = tf.plausible_pressure(v, p0)
        v = tf.pressure_to_depth(np.where(ok, v, np.nan), ctx.rho(), ctx.g(), p0)  # NaN: out of bounds
    elif c.transform == "pwm_to_force":
        v = tf.pwm_to_force(v, ctx.thrust_curve())
    return v, p0


def _surface_note(ctx: _Context, p0s: list[float]) -> str:
    how = "(median of the first samples)" if ctx.params.surface_pressure_pa == "auto" else "(given)"
    return f"surface pressure {', '.join(f'{p:.1f}' for p in p0s)} Pa {how}"


def _map_numeric(c: ColumnMap, table: RawTable, ctx: _Context, rep: ColumnReport,
                 signals: list[Signal]) -> bool:
    comps = c.component_fields()
    missing = [f for f in comps if f not in table.fields]
    if missing:
        rep.note = f"field(s) {', '.join(missing)} not in {table.name}"
        return False
    arrays = [_numeric(table.fields[f]) for f in comps]
    if any(a is None for a in arrays):
        bad = [f for f, a in zip(comps, arrays) if a is None]
        rep.note = f"field {', '.join(bad)} of {table.name} is not numeric"
        return False
    t = table.t
    rep.samples_in = int(t.size)
    ok = np.isfinite(t)
    if c.is_quaternion:
        for a in arrays:
            ok &= np.isfinite(a)
    else:  # one field, or each combined field on its own (counted per field)
        for f, a in zip(comps, arrays):
            ok_f = _valid_raw(c, a)
            if c.is_combined:
                rep.invalid_by_field[f] = int((~ok_f).sum())
            ok &= ok_f
    rep.invalid = int((~ok).sum())
    t = t[ok]
    arrays = [a[ok] for a in arrays]
    if t.size == 0:
        rep.note = f"no valid samples in {table.name}.{c.field_label}"
        if rep.invalid_by_field:
            rep.note += " (invalid: " + ", ".join(f"{f} {n}" for f, n in rep.invalid_by_field.items()) + ")"
        return False
    p0 = None
    if c.is_quaternion:
        roll, pitch, yaw = tf.quaternion_to_euler(*arrays, frame=c.frame)
        v = {"quaternion_to_roll": roll, "quaternion_to_pitch": pitch, "quaternion_to_yaw": yaw}[c.transform]
        bad = ~np.isfinite(v)  # zero-norm quaternions
        if bad.any():
            rep.invalid += int(bad.sum())
            t, v = t[~bad], v[~bad]
        v = v * c.sign
    else:
        if c.raw_column:  # combined: the first field's raw value (README, "Mapping files")
            signals.append(Signal(c.raw_column, t.copy(), arrays[0].copy(),
                                  Provenance(table.name, comps[0], None, "as logged")))
        converted = [_convert(c, a, ctx) for a in arrays]
        p0s = [p for _, p in converted if p is not None]
        if p0s:
            p0 = p0s[0]
            rep.note = _surface_note(ctx, p0s)
        if c.is_combined:
            signs = c.combine_signs or (1.0,) * len(comps)
            v = COMBINE[c.combine](np.stack([s * vi for s, (vi, _) in zip(signs, converted)]), axis=0)
        else:
            v = converted[0][0]
        v = v * c.sign
    col = COLUMN_BY_NAME.get(c.name)
    if col is not None and col.bounds is not None:
        inside = (v >= col.bounds[0]) & (v <= col.bounds[1])
        if not inside.all():
            rep.out_of_bounds = int((~inside).sum())
            t, v = t[inside], v[inside]
    rep.samples_out = int(t.size)
    rep.transform = _describe_transform(c, ctx, p0)
    if t.size == 0:
        rep.note = (rep.note + "; " if rep.note else "") + "every sample outside the column's bounds"
        return False
    prov = Provenance(table.name, c.field_label, None, rep.transform)
    signals.append(Signal(c.name, t, v, prov))
    return True


def _as_text(a: np.ndarray) -> np.ndarray:
    """Field values as text keys: integers without '.0' (so values = {"2" = ...} matches 2.0)."""
    out = np.empty(a.size, dtype=object)
    for i, v in enumerate(a):
        if v is None or (isinstance(v, float) and not math.isfinite(v)):
            out[i] = None
        elif isinstance(v, float | np.floating) and float(v).is_integer():
            out[i] = str(int(v))
        else:
            out[i] = str(v)
    return out


def _map_text(c: ColumnMap, table: RawTable, rep: ColumnReport, signals: list[Signal]) -> bool:
    t = table.t
    rep.samples_in = int(t.size)
    if c.constant:
        v = np.full(t.size, c.constant, dtype=object)
    else:
        if c.field not in table.fields:
            rep.note = f"field {c.field} not in {table.name}"
            return False
        v = _as_text(table.fields[c.field])
        if c.values:
            v = np.array([c.values.get(x) if x is not None else None for x in v], dtype=object)
    col = COLUMN_BY_NAME.get(c.name)
    ok = np.array([x is not None for x in v], dtype=bool) & np.isfinite(t)
    if col is not None and col.allowed is not None:
        ok &= np.array([x in col.allowed for x in v], dtype=bool)
    rep.invalid = int((~ok).sum())
    t, v = t[ok], v[ok]
    rep.samples_out = int(t.size)
    rep.transform = f"constant '{c.constant}'" if c.constant else ("value map" if c.values else "as logged")
    if t.size == 0:
        rep.note = f"no valid values in {table.name}.{c.field}"
        return False
    signals.append(Signal(c.name, t, v, Provenance(table.name, c.field, None, rep.transform)))
    return True


def _map_mode(m: ModeMap, raw: RawLog, report: MappingReport, signals, events, used) -> None:
    table = _resolve_table(raw, m)
    rep = ColumnReport("mode", m.source_label, m.field, "value map")
    if table is None or m.field not in table.fields:
        report.missing["mode"] = (f"{m.source_label} not in log" if table is None
                                  else f"field {m.field} not in {table.name}")
        return
    used.setdefault(table.name, set()).add(m.field)
    rep.source = table.name
    keys = _as_text(table.fields[m.field])
    t = table.t
    rep.samples_in = int(t.size)
    ok = np.array([k is not None for k in keys], dtype=bool) & np.isfinite(t)
    rep.invalid = int((~ok).sum())
    t, keys = t[ok], keys[ok]
    if m.values:
        modes = np.array([m.values.get(k, m.default) for k in keys], dtype=object)
    else:  # the field already holds mode names
        modes = np.array([k if k in MODES else m.default for k in keys], dtype=object)
    rep.samples_out = int(t.size)
    if t.size == 0:
        report.missing["mode"] = f"no valid values in {table.name}.{m.field}"
        return
    report.columns.append(rep)
    signals.append(Signal("mode", t, modes, Provenance(table.name, m.field, None, "value map")))
    if m.events:
        order = np.argsort(t, kind="stable")
        ts, ms, ks = t[order], modes[order], keys[order]
        prev = None
        for ti, mi, ki in zip(ts, ms, ks):
            if mi != prev:
                text = mi if mi != m.default or not m.values else f"{mi} ({m.field}={ki})"
                events.append((float(ti), "mode_change", text, table.name))
                prev = mi


def _map_events(e: EventMap, raw: RawLog, report: MappingReport, events, used) -> None:
    table = _resolve_table(raw, e)
    if table is None or e.field not in table.fields:
        report.notes.append(f"[[event]] {e.source_label}.{e.field}: not in log")
        return
    used.setdefault(table.name, set()).update({e.field} | ({e.kind_field} if e.kind_field else set()))
    texts = _as_text(table.fields[e.field])
    kinds = _as_text(table.fields[e.kind_field]) if e.kind_field and e.kind_field in table.fields else None
    for i, (ti, txt) in enumerate(zip(table.t, texts)):
        if txt is None or not np.isfinite(ti):
            continue
        kind = e.kind
        if kinds is not None:
            kind = kinds[i] if kinds[i] in EVENT_KINDS else "other"
        events.append((float(ti), kind, txt, table.name))


def _apply_ardusub(raw, mapping: Mapping, report: MappingReport, signals, events, used, done,
                   vehicle_label: str) -> None:
    """The ``[ardusub]`` step; its signals get column reports like ``[[column]]`` ones."""
    from .ardusub import apply_ardusub

    new: list[Signal] = []
    meta = apply_ardusub(raw, mapping.ardusub, new, events, used, vehicle_given=vehicle_label)
    for sig in new:
        if sig.column in done:  # a [[column]] entry already gave it: that one wins
            continue
        signals.append(sig)
        done.add(sig.column)
        table = raw.tables.get(sig.provenance.source)
        n_in = len(table) if table is not None else int(sig.t.size)
        report.columns.append(ColumnReport(sig.column, sig.provenance.source, sig.provenance.field,
                                           sig.provenance.transform, n_in, int(sig.t.size),
                                           n_in - int(sig.t.size)))
    report.ardusub = meta
    report.notes.extend(meta.get("notes", []))


def apply_mapping(raw: RawLog, mapping: Mapping, vehicle=None, vehicle_label: str = "") -> MappingResult:
    """Apply ``mapping`` to ``raw``: signals on the log's clock, events, report.

    ``vehicle`` (a :class:`~mares_logs.vehicle.params.VehicleParams`) supplies the thrust
    curve and fluid density when the mapping's parameters say ``"vehicle"``; the shipped
    default vehicle is loaded if it is needed and not given. ``vehicle_label``: how the
    user named the vehicle (``--vehicle``), recorded by the ``[ardusub]`` step as the
    override of the log's own FRAME_CONFIG choice.
    """
    ctx = _Context(mapping.params, vehicle)
    report = MappingReport(mapping=mapping.name)
    signals: list[Signal] = []
    events: list[tuple[float, str, str, str]] = []
    used: dict[str, set[str]] = {}
    done: set[str] = set()
    why_not: dict[str, list[str]] = {}
    for c in mapping.columns:
        if c.name in done:
            continue
        table = _resolve_table(raw, c)
        if table is None:
            why_not.setdefault(c.name, []).append(f"{c.source_label} not in log")
            continue
        rep = ColumnReport(c.name, table.name, c.field_label, c.transform)
        if c.name in STRING_COLUMNS:
            ok = _map_text(c, table, rep, signals)
        else:
            try:
                ok = _map_numeric(c, table, ctx, rep, signals)
            except ValueError as exc:  # e.g. a thrust curve the vehicle file rejects
                raise ConfigError(f"{mapping.path}: column '{c.name}': {exc}") from None
        if ok:
            done.add(c.name)
            report.columns.append(rep)
            used.setdefault(table.name, set()).update(f for f in c.component_fields() if f)
            if c.raw_column:
                report.columns.append(ColumnReport(c.raw_column, table.name, c.component_fields()[0],
                                                   "as logged",
                                                   rep.samples_in, rep.samples_in - rep.invalid,
                                                   rep.invalid))
        else:
            why_not.setdefault(c.name, []).append(f"{c.source_label}: {rep.note}")
    if mapping.ardusub is not None:
        _apply_ardusub(raw, mapping, report, signals, events, used, done, vehicle_label)
    if mapping.mode is not None:
        _map_mode(mapping.mode, raw, report, signals, events, used)
    for e in mapping.events:
        _map_events(e, raw, report, events, used)
    for name, reasons in why_not.items():
        if name not in done:
            report.missing[name] = "; ".join(reasons)
    report.events = len(events)
    report.unmapped_tables = sorted(n for n in raw.tables if n not in used)
    for name, fields in used.items():
        rest = [f for f in raw.tables[name].fields if f not in fields]
        if rest:
            report.unmapped_fields[name] = rest
    return MappingResult(signals=signals, event_tuples=[(float(e[0]), *e[1:]) for e in events], report=report)
