"""The standard frame: column declaration, :class:`Frame`, validation, Parquet I/O."""

from .assemble import AssemblyReport, Signal, TimeReport, assemble, assemble_table
from .columns import COLUMN_BY_NAME, COLUMNS, EVENT_KINDS, MODES, REQUIRED, SURGE_SOURCES, Column
from .core import Frame, FrameMeta, Provenance, empty_events
from .io import FRAME_OUTPUTS, load_frame, output_format, save_frame, save_frame_csv, write_frame
from .select import parse_time, select_time
from .table import FrameTable
from .validate import problems, validate

__all__ = [
    "AssemblyReport", "COLUMNS", "COLUMN_BY_NAME", "Column", "EVENT_KINDS", "FRAME_OUTPUTS", "Frame", "FrameMeta",
    "FrameTable", "MODES", "Provenance", "REQUIRED", "SURGE_SOURCES", "Signal", "TimeReport", "assemble",
    "assemble_table", "empty_events", "load_frame", "output_format", "parse_time", "problems", "save_frame",
    "save_frame_csv", "select_time", "validate", "write_frame",
]
