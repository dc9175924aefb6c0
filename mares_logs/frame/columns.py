"""The standard frame's columns, declared once.

Everything else derives from :data:`COLUMNS`: validation (:mod:`.validate`), the
machine-readable schema in ``schemas/frame.schema.json`` (:mod:`.schema`), the README
column table, and the Parquet metadata. ``tests/test_frame_schema.py`` fails when the
committed schema drifts from this declaration.

Conventions (docs/method.md): Earth frame NED, so depth z is positive DOWN; body frame x
forward, z down; pitch θ positive NOSE UP; vertical thruster forces positive along
+z_body (pushing the vehicle down); horizontal thruster forces positive forward.

Per-thruster columns are a *family*, declared once in :data:`FAMILIES`:
``thrust_<name>_n`` and ``thrust_<name>_raw`` for any thruster name ``[a-z][a-z0-9_]*``
of the vehicle file (MARES: stern, bow, port, stbd, declared in :data:`COLUMNS` as well,
with their own meaning and symbol; BlueROV2: m1..m6, Heavy: m1..m8). A family member's
force is positive along that thruster's ``direction`` in the vehicle file.
:data:`COLUMN_BY_NAME` resolves family members too, so validation and mapping accept them.

Multi-rate data stays multi-rate: a signal has values at its own sample times and NaN
elsewhere. The frame never forward-fills.
"""

from __future__ import annotations

import re
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, replace

#: Allowed values of the ``mode`` column.
MODES = ("normal", "stern_only", "bow_only", "other")
#: Allowed values of the ``surge_source`` column.
SURGE_SOURCES = ("measured", "estimated", "commanded")


@dataclass(frozen=True)
class Column:
    """Declaration of one frame column.

    ``bounds`` are physical plausibility limits (inclusive) used by validation; values
    outside are reported as errors, NaN is always allowed for optional columns.
    """

    name: str
    dtype: str  # "float64" or "string"
    unit: str  # SI unit, "1" for dimensionless, "" for text
    sign: str  # sign convention, "" where none applies
    meaning: str
    required: bool = False
    symbol: str = ""
    bounds: tuple[float, float] | None = None
    allowed: tuple[str, ...] | None = None
    group: str = ""


_T_LIM = 1e7  # s: about 4 months, larger means a broken clock
_F_LIM = 1e4  # N: no small-AUV thruster comes near it

COLUMNS: tuple[Column, ...] = (
    Column("t_s", "float64", "s", "increasing",
           "Time since log start; strictly increasing after ingest", required=True,
           symbol="t", bounds=(0.0, _T_LIM), group="time"),
    # -- navigation ---------------------------------------------------------------------
    Column("depth_m", "float64", "m", "+ down",
           "Depth of the vehicle's reference point as reported by the depth sensor "
           "(NED z; no lever-arm correction at ingest)", required=True,
           symbol="z", bounds=(-20.0, 12000.0), group="navigation"),
    Column("pitch_rad", "float64", "rad", "+ nose up", "Pitch angle",
           symbol="θ", bounds=(-3.1416, 3.1416), group="navigation"),
    Column("pitch_rate_rad_s", "float64", "rad/s", "+ nose going up", "Pitch rate (body y rate)",
           symbol="q", bounds=(-20.0, 20.0), group="navigation"),
    Column("roll_rad", "float64", "rad", "+ starboard down", "Roll angle",
           symbol="φ", bounds=(-3.1416, 3.1416), group="navigation"),
    Column("yaw_rad", "float64", "rad", "+ clockwise seen from above (NED)", "Yaw (heading)",
           symbol="ψ", bounds=(-6.2832, 6.2832), group="navigation"),
    Column("surge_mps", "float64", "m/s", "+ forward",
           "Surge speed u (body x); see surge_source for how it was obtained",
           symbol="u", bounds=(-10.0, 10.0), group="navigation"),
    Column("surge_source", "string", "", "",
           "How surge_mps was obtained at this sample: measured, estimated or commanded",
           allowed=SURGE_SOURCES, group="navigation"),
    Column("heave_mps", "float64", "m/s", "+ down (body z)",
           "Heave speed w, only when measured (DVL)", symbol="w", bounds=(-10.0, 10.0),
           group="navigation"),
    Column("roll_rate_rad_s", "float64", "rad/s", "+ starboard going down", "Roll rate (body x rate)",
           symbol="p", bounds=(-20.0, 20.0), group="navigation"),
    Column("yaw_rate_rad_s", "float64", "rad/s", "+ clockwise seen from above", "Yaw rate (body z rate)",
           symbol="r", bounds=(-20.0, 20.0), group="navigation"),
    # -- actuation -------------------------------------------------------------------------
    Column("thrust_stern_n", "float64", "N", "+ pushes vehicle down (+z body)",
           "Stern vertical thruster commanded force", symbol="f_s",
           bounds=(-_F_LIM, _F_LIM), group="actuation"),
    Column("thrust_bow_n", "float64", "N", "+ pushes vehicle down (+z body)",
           "Bow vertical thruster commanded force", symbol="f_b",
           bounds=(-_F_LIM, _F_LIM), group="actuation"),
    Column("thrust_port_n", "float64", "N", "+ forward",
           "Port horizontal thruster commanded force", symbol="f_p",
           bounds=(-_F_LIM, _F_LIM), group="actuation"),
    Column("thrust_stbd_n", "float64", "N", "+ forward",
           "Starboard horizontal thruster commanded force", symbol="f_r",
           bounds=(-_F_LIM, _F_LIM), group="actuation"),
    Column("thrust_stern_raw", "float64", "log native (e.g. µs PWM)", "",
           "Raw stern thruster output as logged (PWM or other), before conversion",
           group="actuation"),
    Column("thrust_bow_raw", "float64", "log native (e.g. µs PWM)", "",
           "Raw bow thruster output as logged", group="actuation"),
    Column("thrust_port_raw", "float64", "log native (e.g. µs PWM)", "",
           "Raw port thruster output as logged", group="actuation"),
    Column("thrust_stbd_raw", "float64", "log native (e.g. µs PWM)", "",
           "Raw starboard thruster output as logged", group="actuation"),
    # -- guidance ------------------------------------------------------------------------
    Column("depth_ref_m", "float64", "m", "+ down", "Depth reference", symbol="z_d",
           bounds=(-20.0, 12000.0), group="guidance"),
    Column("pitch_ref_rad", "float64", "rad", "+ nose up", "Pitch reference", symbol="θ_d",
           bounds=(-3.1416, 3.1416), group="guidance"),
    Column("surge_ref_mps", "float64", "m/s", "+ forward", "Surge speed reference",
           symbol="u_d", bounds=(-10.0, 10.0), group="guidance"),
    Column("mode", "string", "", "",
           "Controller mode reported at this sample: normal (two vertical thrusters), "
           "stern_only, bow_only, or other (manual, unknown, vendor modes)",
           allowed=MODES, group="guidance"),
)



@dataclass(frozen=True)
class ColumnFamily:
    """A column per member (e.g. per thruster): ``prefix + <member> + suffix``.

    ``template`` is the Column every member gets (its ``name`` is the pattern, its
    ``meaning`` may use ``{member}``); ``member_pattern`` is the regular expression a
    member name must match.
    """

    prefix: str
    suffix: str
    member_pattern: str
    template: Column

    @property
    def pattern(self) -> str:
        return f"^{re.escape(self.prefix)}({self.member_pattern}){re.escape(self.suffix)}$"

    def member(self, name: str) -> str | None:
        m = re.match(self.pattern, name)
        return m.group(1) if m else None

    def column(self, member: str) -> Column:
        return replace(self.template, name=f"{self.prefix}{member}{self.suffix}",
                       meaning=self.template.meaning.format(member=member))


#: thruster names as in the vehicle file's [[thruster]] name
THRUSTER_NAME = "[a-z][a-z0-9_]*"

FAMILIES: tuple[ColumnFamily, ...] = (
    ColumnFamily("thrust_", "_n", THRUSTER_NAME, Column(
        "thrust_<thruster>_n", "float64", "N", "+ along the thruster's direction (vehicle file)",
        "Commanded force of thruster '{member}' (vehicle file [[thruster]] name)",
        symbol="f_i", bounds=(-_F_LIM, _F_LIM), group="actuation")),
    ColumnFamily("thrust_", "_raw", THRUSTER_NAME, Column(
        "thrust_<thruster>_raw", "float64", "log native (e.g. µs PWM)", "",
        "Raw output of thruster '{member}' as logged (PWM or other), before conversion",
        group="actuation")),
)


def family_of(name: str) -> tuple[ColumnFamily, str] | None:
    """The family ``name`` belongs to and its member name, or None."""
    for fam in FAMILIES:
        member = fam.member(name)
        if member is not None:
            return fam, member
    return None


def thruster_columns(names) -> list[str]:
    """Force column names of the given thrusters, in order (``thrust_<name>_n``)."""
    return [f"thrust_{n}_n" for n in names]


class _Columns(Mapping):
    """Declared columns by name; family members (``thrust_m3_n``...) resolve on lookup.

    Iterating gives the declared columns only (a family has no fixed member list).
    """

    def __init__(self, cols: tuple[Column, ...]):
        self._cols = {c.name: c for c in cols}

    def __getitem__(self, name: str) -> Column:
        col = self._cols.get(name)
        if col is not None:
            return col
        fam = family_of(name) if isinstance(name, str) else None
        if fam is None:
            raise KeyError(name)
        return fam[0].column(fam[1])

    def __iter__(self) -> Iterator[str]:
        return iter(self._cols)

    def __len__(self) -> int:
        return len(self._cols)

    def __contains__(self, name: object) -> bool:
        return name in self._cols or (isinstance(name, str) and family_of(name) is not None)


COLUMN_BY_NAME: Mapping[str, Column] = _Columns(COLUMNS)
REQUIRED: tuple[str, ...] = tuple(c.name for c in COLUMNS if c.required)
FLOAT_COLUMNS: tuple[str, ...] = tuple(c.name for c in COLUMNS if c.dtype == "float64")
STRING_COLUMNS: tuple[str, ...] = tuple(c.name for c in COLUMNS if c.dtype == "string")

#: Kinds of entries in the frame's event table.
#: "failsafe": the vehicle's own failsafe fired or cleared (ArduSub ERR FAILSAFE_*, or a
#: mode change for a failsafe reason), shown apart from operator messages.
EVENT_KINDS = ("mode_change", "message", "fault", "failsafe", "other")

#: Event table columns: (name, dtype, meaning).
EVENT_COLUMNS = (
    ("t_s", "float64", "Time since log start [s]"),
    ("kind", "string", "One of " + ", ".join(EVENT_KINDS)),
    ("text", "string", "Operator message, new mode name, or description"),
    ("source", "string", "Topic or message the event came from"),
)
