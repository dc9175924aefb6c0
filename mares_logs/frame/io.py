"""Parquet storage of frames, with units and provenance in the file's metadata; CSV export with
the units in the header; the output format chosen by the file's extension."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow as pa

from .. import __version__
from ..outputs import atomic_path
from ..outputs import output_format as _output_format
from ..parquet_meta import read_with_meta, write_table
from .columns import COLUMN_BY_NAME, family_of
from .core import Frame, FrameMeta, empty_events
from .table import FrameTable
from .validate import validate

META_KEY = b"mares_logs.frame"


def _column_meta(names) -> dict[str, dict[str, str]]:
    out = {}
    for name in names:
        col = COLUMN_BY_NAME.get(name)
        if col is not None:
            out[name] = {"unit": col.unit, "sign": col.sign, "meaning": col.meaning}
    return out


def _validity(ok: np.ndarray) -> pa.Buffer:
    return pa.py_buffer(np.packbits(ok, bitorder="little"))


def _arrow_column(values: np.ndarray) -> pa.Array:
    """One column for Parquet: NaN and None stored as null (as pandas stores them), text as
    string. Built from buffers: ``pa.array`` on a numpy array imports pandas, which a log ->
    Parquet conversion otherwise never needs (0.35-0.4 s)."""
    n = values.size
    if values.dtype == np.float64:
        values = np.ascontiguousarray(values)
        ok = ~np.isnan(values)
        return pa.Array.from_buffers(pa.float64(), n, [_validity(ok), pa.py_buffer(values)],
                                     null_count=int(n - np.count_nonzero(ok)))
    items = values.tolist() if values.dtype.kind == "O" else None
    if items is not None and set(map(type, items)) <= {str, type(None), float} and all(
            v != v for v in items if type(v) is float):  # text, and gaps as None or NaN
        ok = np.array([type(v) is str for v in items], dtype=bool)
        enc = [v.encode() for v in values[ok].tolist()]
        lengths = np.zeros(n, dtype=np.int64)
        lengths[ok] = np.fromiter(map(len, enc), dtype=np.int64, count=len(enc))
        offsets = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(lengths, out=offsets[1:])
        return pa.Array.from_buffers(pa.large_string(), n, [_validity(ok), pa.py_buffer(offsets),
                                                             pa.py_buffer(b"".join(enc))],
                                     null_count=int(n - np.count_nonzero(ok)))
    return pa.array(values, from_pandas=True)  # other types (only in frames built by hand)


def arrow_table(frame: Frame | FrameTable) -> pa.Table:
    """The frame's rows as an Arrow table, column by column: the same table whether the frame
    is a pandas :class:`Frame` or a :class:`FrameTable` (tested)."""
    names = frame.column_names
    return pa.Table.from_arrays([_arrow_column(np.asarray(frame.column(n))) for n in names],
                                names=[str(n) for n in names])


def _event_records(frame: Frame | FrameTable) -> list[dict]:
    if isinstance(frame, FrameTable):
        return frame.event_records()
    return frame.events.replace({np.nan: None}).to_dict(orient="records")


def save_frame(frame: Frame | FrameTable, path: str | Path, *, protect=()) -> Path:
    """Write ``frame`` to Parquet. Units, sign conventions, provenance and events go in
    the schema metadata under ``mares_logs.frame`` (JSON). Atomic (temporary file +
    rename); refuses to overwrite the frame's source log or any ``protect`` path."""
    path = Path(path)
    table = arrow_table(frame)
    meta = {
        "format_version": 1,
        "tool_version": __version__,
        "columns": _column_meta(table.column_names),
        "meta": frame.meta.to_dict(),
        "events": _event_records(frame),
    }
    table = table.replace_schema_metadata({META_KEY: json.dumps(meta, default=str).encode()})
    with atomic_path(path, protect=[frame.meta.source_path, *protect], what="frame") as tmp:
        write_table(table, tmp)
    return path


def load_frame(path: str | Path, *, check: bool = True) -> Frame:
    """Read a frame written by :func:`save_frame` (and validate it)."""
    import pandas as pd

    table, info = read_with_meta(path, META_KEY, "a frame")
    data = table.to_pandas()
    events = pd.DataFrame(info.get("events") or [])
    if events.empty:
        events = empty_events()
    frame = Frame(data=data, events=events, meta=FrameMeta.from_dict(info.get("meta", {})))
    if check:
        validate(frame)
    return frame


FRAME_OUTPUTS = (".parquet", ".csv")


def output_format(path: str | Path, allowed: tuple[str, ...] = FRAME_OUTPUTS) -> str:
    """The output format of ``path`` by its extension ("parquet", "csv"); any other extension
    is refused (:func:`mares_logs.outputs.output_format`: never a Parquet file under a .csv name)."""
    return _output_format(path, allowed)


def column_unit(name: str) -> str:
    """The unit of a frame column for a CSV header ("" for text and unknown columns)."""
    col = COLUMN_BY_NAME.get(name)
    if col is None:
        fam = family_of(name)
        col = fam[0].column(fam[1]) if fam is not None else None
    if col is None or not col.unit:
        return ""
    return "native" if col.unit.startswith("log native") else col.unit


def csv_header(name: str, unit: str) -> str:
    return f"{name} [{unit}]" if unit else name


def save_frame_csv(frame: Frame | FrameTable, path: str | Path) -> Path:
    """The frame's data as CSV, one row per sample time, header ``name [unit]`` (``depth_m [m]``);
    empty cells where a signal was not sampled. Events and provenance stay in the Parquet form."""
    if isinstance(frame, FrameTable):
        frame = frame.to_frame()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    data = frame.data.rename(columns={c: csv_header(c, column_unit(c)) for c in frame.data.columns})
    data.to_csv(path, index=False, float_format=None)
    return path


def write_frame(frame: Frame | FrameTable, path: str | Path) -> Path:
    """Save ``frame`` as Parquet or CSV, by the extension of ``path`` (:func:`output_format`)."""
    return save_frame_csv(frame, path) if output_format(path) == "csv" else save_frame(frame, path)
