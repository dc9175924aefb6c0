"""CSV export of simulated logs: a folder ``<name>_csv/`` with one CSV file per topic of the
MCAP layout (``mares_depth.csv``, ``mares_attitude.csv``, ...; written with pandas, read back
by :mod:`mares_logs.ingest.tables`).

Each file has the column ``time_unix_s`` (Unix time [s], the MCAP log_time) and the topic's
fields with the MCAP file's names and SI units; numbers are written with the shortest text
that reads back to the same float64, so the frame ingested from the folder (preset
``mares-csv``) equals the MCAP file's. The mission and the injected faults are not in the
export.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ...outputs import atomic_open
from ..closed_loop import SimResult
from .mcap import _message_rows
from .messages import MESSAGES

TIME_COLUMN = "time_unix_s"


def file_name(topic: str) -> str:
    """``/mares/depth`` -> ``mares_depth.csv`` (the table name is the file's stem)."""
    return topic.strip("/").replace("/", "_") + ".csv"


def write_csv_folder(result: SimResult, path: str | Path) -> Path:
    path = Path(path)
    path.mkdir(parents=True, exist_ok=True)
    rows: dict[str, list] = {mt.key: [] for mt in MESSAGES}
    for t_ns, _, _, key, payload in _message_rows(result):
        rows[key].append({TIME_COLUMN: np.float64(t_ns) * 1e-9, **payload})
    for mt in MESSAGES:
        df = pd.DataFrame(rows[mt.key], columns=[TIME_COLUMN, *(f.name for f in mt.fields)])
        with atomic_open(path / file_name(mt.topic), "w", what="sample log", encoding="utf-8") as fh:
            df.to_csv(fh, index=False, lineterminator="\n")
    return path
