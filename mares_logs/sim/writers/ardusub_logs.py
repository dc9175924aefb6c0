"""Write a simulated ArduSub ROV run: tlog, DataFlash .bin and the truth MCAP."""

from __future__ import annotations

from pathlib import Path

from ...errors import ConfigError
from ..ardusub.loop import RovResult

ROV_FORMATS = ("tlog", "bin", "truth")
ROV_EXTENSIONS = {"tlog": ".tlog", "bin": ".bin", "truth": ".truth.mcap"}


def write_rov_logs(result: RovResult, out_dir: str | Path, formats=ROV_FORMATS,
                   stem: str | None = None) -> dict[str, Path]:
    """``<out_dir>/<stem><ext>`` for each format; returns format -> path."""
    from .ardusub_dataflash import write_ardusub_dataflash
    from .ardusub_tlog import write_ardusub_tlog
    from .ardusub_truth import write_ardusub_truth

    writers = {"tlog": write_ardusub_tlog, "bin": write_ardusub_dataflash, "truth": write_ardusub_truth}
    unknown = [f for f in formats if f not in writers]
    if unknown:
        raise ConfigError(f"unknown format(s) {unknown} for an ArduSub vehicle; known: {list(writers)}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    stem = stem or result.mission.name
    paths = {}
    for fmt in formats:
        p = out / f"{stem}{ROV_EXTENSIONS[fmt]}"
        writers[fmt](result, p)
        paths[fmt] = p
    return paths
