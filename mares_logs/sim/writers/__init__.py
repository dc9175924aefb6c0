"""Writers of simulated logs into standard files third-party tools open: MCAP (mcap.py),
MAVLink telemetry .tlog (tlog.py), ArduPilot DataFlash .bin (dataflash.py), ROS 1 .bag
(rosbag.py) and a folder of CSV files (csv.py)."""

from __future__ import annotations

from pathlib import Path

from ...errors import ConfigError
from ..closed_loop import SimResult

FORMATS = ("mcap", "tlog")  # written by default (the shipped samples)
ALL_FORMATS = ("mcap", "tlog", "bin", "bag", "csv")
EXTENSIONS = {"mcap": ".mcap", "tlog": ".tlog", "bin": ".bin", "bag": ".bag", "csv": "_csv"}  # csv: a folder


def write_logs(result: SimResult, out_dir: str | Path, formats: tuple[str, ...] | list[str] = FORMATS,
               stem: str | None = None) -> dict[str, Path]:
    """Write ``result`` as ``<out_dir>/<stem>.<ext>`` for each format; returns format -> path."""
    from .csv import write_csv_folder
    from .dataflash import write_dataflash
    from .mcap import write_mcap
    from .rosbag import write_rosbag1
    from .tlog import write_tlog

    writers = {"mcap": write_mcap, "tlog": write_tlog, "bin": write_dataflash, "bag": write_rosbag1,
               "csv": write_csv_folder}
    unknown = [f for f in formats if f not in writers]
    if unknown:
        raise ConfigError(f"unknown log format(s) {unknown}; known: {list(writers)}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    stem = stem or result.mission.name
    paths = {}
    for fmt in formats:
        p = out / f"{stem}{EXTENSIONS[fmt]}"
        writers[fmt](result, p)
        paths[fmt] = p
    return paths
