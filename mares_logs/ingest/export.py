"""Export of one raw log table (a topic or message type, as decoded) to CSV or Parquet:
``mares-analyze ingest LOG --raw TABLE -o out.csv``, what ulog2csv / mavlogdump users expect."""

from __future__ import annotations

import difflib
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import InputError
from .raw import RawLog


def find_table(raw: RawLog, name: str):
    """The table called ``name`` (exact, else case-insensitive), or an InputError naming the
    closest tables."""
    if name in raw.tables:
        return raw.tables[name]
    folded = {k.lower(): k for k in raw.tables}
    if name.lower() in folded:
        return raw.tables[folded[name.lower()]]
    close = [folded[k] for k in difflib.get_close_matches(name.lower(), list(folded), n=5, cutoff=0.6)]
    hint = f"closest: {', '.join(close)}" if close else f"{len(raw.tables)} tables: 'mares-analyze info LOG' lists them"
    raise InputError(f"{raw.path}: no table '{name}' ({hint})")


def raw_table_dataframe(raw: RawLog, name: str) -> pd.DataFrame:
    """One raw table as columns: ``t_s`` (seconds since the log's first record), ``t_log`` (the
    log's own clock: Unix seconds or seconds since boot) and every field; array fields become
    ``field[0]``, ``field[1]`` ..."""
    table = find_table(raw, name)
    t0 = raw.time_origin() or 0.0
    cols: dict[str, np.ndarray] = {"t_s": table.t - t0, "t_log": table.t}
    for field, values in table.fields.items():
        v = np.asarray(values)
        if v.ndim > 1:
            flat = v.reshape(v.shape[0], -1)
            for i in range(flat.shape[1]):
                cols[f"{field}[{i}]"] = flat[:, i]
        else:
            cols[field] = v
    return pd.DataFrame(cols)


def write_raw_table(raw: RawLog, name: str, path: str | Path) -> tuple[Path, int]:
    """Write one raw table to ``path`` (.csv or .parquet, by extension); (path, rows)."""
    from ..frame.io import csv_header, output_format

    path = Path(path)
    fmt = output_format(path)
    df = raw_table_dataframe(raw, name)
    path.parent.mkdir(parents=True, exist_ok=True)
    if fmt == "csv":
        units = {"t_s": "s", "t_log": "s"}
        df.rename(columns={c: csv_header(c, units.get(c, "")) for c in df.columns}).to_csv(path, index=False)
    else:
        df.to_parquet(path, index=False)
    return path, len(df)
