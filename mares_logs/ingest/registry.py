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
)


def _load(module: str) -> Decoder:
    return importlib.import_module(module).DECODER


def decoders() -> list[Decoder]:
    return [_load(name) for name in DECODER_MODULES]


def decoder_by_name(name: str) -> Decoder:
    for d in decoders():
        if d.name == name:
            return d
    raise InputError(f"unknown log format '{name}' (known: {', '.join(d.name for d in decoders())})")


def detect(path: str | Path) -> Decoder:
    """The decoder for ``path``, by content; raises a one-line error naming the file."""
    from ..paths import check_input_file

    path = check_input_file(path, what="log file")  # no FIFO (would block), loops named
    try:
        with path.open("rb") as fh:
            head = fh.read(4096)
    except OSError as exc:
        raise InputError(f"{path}: cannot read ({exc.strerror or exc})") from None
    if not head:
        raise LogFormatError(f"{path}: file is empty")
    matches = [d for d in decoders() if d.sniff(path, head)]
    if not matches:
        raise LogFormatError(f"{path}: not a recognised log format (expected MCAP, MAVLink .tlog or "
                             "DataFlash .bin; use --format to force one)")
    if len(matches) > 1:
        by_ext = [d for d in matches if path.suffix.lower() in d.extensions]
        if by_ext:
            return by_ext[0]
    return matches[0]
