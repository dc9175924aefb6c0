"""The standard frame: column declaration, :class:`Frame`, validation, Parquet I/O."""

from .assemble import AssemblyReport, Signal, TimeReport, assemble
from .columns import COLUMN_BY_NAME, COLUMNS, EVENT_KINDS, MODES, REQUIRED, SURGE_SOURCES, Column
from .core import Frame, FrameMeta, Provenance, empty_events
from .io import load_frame, save_frame
from .select import parse_time, select_time
from .validate import problems, validate

__all__ = [
    "AssemblyReport", "COLUMNS", "COLUMN_BY_NAME", "Column", "EVENT_KINDS", "Frame", "FrameMeta",
    "MODES", "Provenance", "REQUIRED", "SURGE_SOURCES", "Signal", "TimeReport", "assemble",
    "empty_events", "load_frame", "parse_time", "problems", "save_frame", "select_time", "validate",
]
