"""The :class:`Frame`: the one table every ingester produces and every later stage reads."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from .columns import COLUMN_BY_NAME, EVENT_COLUMNS, STRING_COLUMNS

if TYPE_CHECKING:  # pandas is imported where a Frame is built (ingest writes Parquet without it)
    import pandas as pd

EXTENSION_PREFIX = "x_"
"""Columns starting with this prefix are non-standard extensions: kept, not validated."""


@dataclass(frozen=True)
class Provenance:
    """Where a frame column came from."""

    source: str  # topic, message type or channel, e.g. "SCALED_PRESSURE2" or "/nav/depth"
    field: str  # field path inside the message, e.g. "press_abs"
    native_rate_hz: float | None = None  # median sample rate of the source
    transform: str = ""  # human-readable conversion, e.g. "(p - p0) / (rho g)"

    def to_dict(self) -> dict[str, Any]:
        return {"source": self.source, "field": self.field,
                "native_rate_hz": self.native_rate_hz, "transform": self.transform}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Provenance:
        return cls(d.get("source", ""), d.get("field", ""), d.get("native_rate_hz"),
                   d.get("transform", ""))


@dataclass(frozen=True)
class FrameMeta:
    """Frame-level metadata, stored in the Parquet file's metadata."""

    start_time_unix_s: float | None = None  # absolute time of t_s = 0, when the log has one
    source_path: str = ""
    source_format: str = ""  # e.g. "mcap", "tlog", "dataflash", "simulation"
    mapping: str = ""  # name of the mapping/preset used at ingest
    vehicle: str = ""  # vehicle name, when known
    provenance: dict[str, Provenance] = field(default_factory=dict)
    ingest_report: dict[str, Any] = field(default_factory=dict)  # counts of what was dropped
    extra: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {
            "start_time_unix_s": self.start_time_unix_s,
            "source_path": self.source_path,
            "source_format": self.source_format,
            "mapping": self.mapping,
            "vehicle": self.vehicle,
            "provenance": {k: v.to_dict() for k, v in self.provenance.items()},
            "ingest_report": self.ingest_report,
            "extra": self.extra,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> FrameMeta:
        return cls(
            start_time_unix_s=d.get("start_time_unix_s"),
            source_path=d.get("source_path", ""),
            source_format=d.get("source_format", ""),
            mapping=d.get("mapping", ""),
            vehicle=d.get("vehicle", ""),
            provenance={k: Provenance.from_dict(v) for k, v in d.get("provenance", {}).items()},
            ingest_report=d.get("ingest_report", {}),
            extra=d.get("extra", {}),
        )


def empty_events() -> pd.DataFrame:
    import pandas as pd

    return pd.DataFrame({name: pd.Series([], dtype="float64" if dt == "float64" else "object")
                         for name, dt, _ in EVENT_COLUMNS})


@dataclass(frozen=True)
class Frame:
    """Time-indexed vehicle data in SI units (see :mod:`mares_logs.frame.columns`).

    ``data`` has one row per distinct sample time (column ``t_s``); each signal is NaN
    at the times it was not sampled. ``events`` holds sparse text events (mode changes,
    operator messages) with their own ``t_s``.
    """

    data: pd.DataFrame
    events: pd.DataFrame = field(default_factory=empty_events)
    meta: FrameMeta = field(default_factory=FrameMeta)

    # -- convenience accessors (read-only views; never fill or resample) ----------------
    @property
    def t(self) -> np.ndarray:
        return self.data["t_s"].to_numpy(dtype=float)

    @property
    def duration_s(self) -> float:
        t = self.t
        return float(t[-1] - t[0]) if t.size else 0.0

    @property
    def column_names(self) -> list[str]:
        return list(self.data.columns)

    def column(self, name: str) -> np.ndarray:
        """One column's values, all rows (NaN / None where not sampled)."""
        return self.data[name].to_numpy()

    def has(self, column: str) -> bool:
        """True if the column exists and has at least one sample."""
        if column not in self.data:
            return False
        col = self.data[column]
        return bool(col.notna().any())

    def series(self, column: str) -> tuple[np.ndarray, np.ndarray]:
        """The samples of one signal at its own times: (t_s, values), NaN rows removed."""
        if column not in self.data:
            return np.empty(0), np.empty(0)
        col = self.data[column]
        mask = col.notna().to_numpy()
        values = col.to_numpy()[mask]
        if column not in STRING_COLUMNS:
            values = values.astype(float)
        return self.t[mask], values

    def native_rate_hz(self, column: str) -> float | None:
        t, _ = self.series(column)
        if t.size < 2:
            return None
        dt = np.median(np.diff(t))
        return float(1.0 / dt) if dt > 0 else None

    def columns_present(self) -> list[str]:
        return [c for c in self.data.columns if self.has(c)]

    def with_meta(self, **changes: Any) -> Frame:
        return replace(self, meta=replace(self.meta, **changes))

    def unit(self, column: str) -> str:
        return COLUMN_BY_NAME[column].unit if column in COLUMN_BY_NAME else ""
