"""Which decoders exist, and format detection by content (extension as a tie-breaker)."""

from __future__ import annotations

import importlib
from pathlib import Path

from ..errors import InputError, LogFormatError
from .raw import Decoder

#: Modules that export ``DECODER``; order matters for sniffing (most specific first).
DECODER_MODULES = (
    "mares_logs.ingest.mcap_decoder",
    "mares_logs.ingest.dataflash",
    "mares_logs.ingest.tlog",
    "mares_logs.ingest.rosbag",  # ROS 1 .bag, ROS 2 .db3 (rosbags)
    "mares_logs.ingest.ulog",  # PX4 ULog (pyulog)
    "mares_logs.ingest.tables",  # CSV / Parquet tables
)


def _load(module: str) -> list[Decoder]:
    mod = importlib.import_module(module)
    return list(mod.DECODERS) if hasattr(mod, "DECODERS") else [mod.DECODER]


def decoders() -> list[Decoder]:
    return [d for name in DECODER_MODULES for d in _load(name)]


def decoder_by_name(name: str) -> Decoder:
    for d in decoders():
        if d.name == name:
            return d
    raise InputError(f"unknown log format '{name}' (known: {', '.join(d.name for d in decoders())})")


def detect(path: str | Path) -> Decoder:
    """The decoder for ``path``, by content; raises a one-line error naming the file."""
    from ..paths import check_input_file, open_input_file

    path = check_input_file(path, what="log file", allow_dir=True)  # no FIFO (would block), loops named
    if path.is_dir():
        found = [d for d in decoders() if d.sniff_dir(path)]
        if not found or any(p.suffix.lower() in SINGLE_FILE_SUFFIXES for p in path.iterdir() if p.is_file()):
            raise LogFormatError(f"{path}: is a directory that holds no log (expected a ROS 2 bag folder "
                                 "with .db3 files, or a folder of only .csv / .parquet tables); give the "
                                 "log file itself")
        return found[0]
    fh, _ = open_input_file(path, what="log file")
    try:
        with fh:
            head = fh.read(4096)
    except OSError as exc:
        raise InputError(f"{path}: cannot read ({exc.strerror or exc})") from None
    if not head:
        raise LogFormatError(f"{path}: file is empty")
    matches = [d for d in decoders() if d.sniff(path, head)]
    if not matches:
        raise LogFormatError(f"{path}: not a recognised log format (expected MCAP, MAVLink .tlog, "
                             "DataFlash .bin, ROS .bag / .db3, PX4 .ulg, .csv or .parquet; use --format to "
                             "force one)")
    if len(matches) > 1:
        by_ext = [d for d in matches if path.suffix.lower() in d.extensions]
        if by_ext:
            return by_ext[0]
    return matches[0]


#: files that are logs by themselves: a folder holding one is a folder of logs, not one log
SINGLE_FILE_SUFFIXES = (".mcap", ".tlog", ".bin", ".bag", ".ulg", ".ulog")


def folder_decoder(path: str | Path) -> Decoder | None:
    """The decoder of a folder that is ONE log (a ROS 2 bag folder, a folder of CSV / Parquet
    tables), or None (not a folder, or a folder of separate logs such as a fleet)."""
    path = Path(path)
    if not path.is_dir():
        return None
    try:
        if any(p.suffix.lower() in SINGLE_FILE_SUFFIXES for p in path.iterdir() if p.is_file()):
            return None
    except OSError:
        return None
    return next((d for d in decoders() if d.sniff_dir(path)), None)
