"""Parquet files that carry mares-logs metadata (frames, EKF traces): one writer and one reader for both."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from .errors import InputError


def write_table(table: pa.Table, path: str | Path) -> None:
    """Write ``table`` to ``path`` (zstd). Dictionary encoding only for text columns: on
    float signals (nearly all distinct) pyarrow tries a dictionary page, gives up and falls
    back, which made writing a 1-h frame 3-4x slower and the file larger (measured on the
    MCAP benchmark frame: 0.33 s, 12.9 MB with dictionaries everywhere; 0.09 s, 10.7 MB)."""
    text = [f.name for f in table.schema
            if pa.types.is_string(f.type) or pa.types.is_large_string(f.type) or pa.types.is_dictionary(f.type)]
    pq.write_table(table, path, compression="zstd", use_dictionary=text or False)


def read_with_meta(path: str | Path, key: bytes, what: str) -> tuple[pa.Table, dict[str, Any]]:
    """The table and the JSON metadata stored under ``key``; one-line InputErrors naming
    the file when it is missing, not Parquet, or not a ``what`` written by mares-logs."""
    from .paths import check_input_file

    path = check_input_file(path, what="Parquet file")
    try:
        table = pq.read_table(path)
    except Exception as exc:  # pyarrow raises several unrelated types
        raise InputError(f"{path}: not a readable Parquet file ({exc.__class__.__name__}: {exc})") from None
    raw = (table.schema.metadata or {}).get(key)
    if raw is None:
        raise InputError(f"{path}: Parquet file is not {what} written by mares-logs")
    try:
        return table, json.loads(raw)
    except ValueError:
        raise InputError(f"{path}: the mares-logs metadata of this Parquet file is corrupted") from None
