"""Parquet files that carry mares-logs metadata (frames, EKF traces): one writer and one reader for both."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from .errors import InputError


def write_table(table: pa.Table, path: str | Path) -> None:
    """Write ``table`` to ``path`` (zstd). Float columns use the BYTE_STREAM_SPLIT encoding
    (made for floating-point data: zstd then finds the repeated exponent bytes) and no
    dictionary; text columns a dictionary. Measured on the 1-h benchmark tlog's frame
    (180,000 rows x 25 columns): 0.09 s and 2.6 MB -> 0.06 s and 1.1 MB, read back equal.
    With dictionaries tried on every column (pyarrow's default) the MCAP benchmark frame took
    0.33 s: on float signals, nearly all distinct, it builds a dictionary and then gives up."""
    text = [f.name for f in table.schema
            if pa.types.is_string(f.type) or pa.types.is_large_string(f.type) or pa.types.is_dictionary(f.type)]
    floats = [f.name for f in table.schema if pa.types.is_floating(f.type)]
    pq.write_table(table, path, compression="zstd", use_dictionary=text or False,
                   use_byte_stream_split=floats or False)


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
