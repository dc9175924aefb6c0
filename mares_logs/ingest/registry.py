"""Which decoders exist, and format detection by content (extension as a tie-breaker).

A decoder module that is not part of this build (the MAVLink decoders land separately)
is replaced by a placeholder that still recognises its files, so that such a file gets
a clear "not available in this build" error instead of "unknown format". Only a module
that is itself missing degrades this way; any other import error propagates.
"""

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


class UnavailableDecoder(Decoder):
    """Stands in for a decoder module missing from this build: recognises, never decodes."""

    def __init__(self, name: str, extensions: tuple[str, ...], magic: tuple[bytes, ...], module: str):
        self.name, self.extensions, self._magic, self.module = name, extensions, magic, module

    def sniff(self, path: Path, head: bytes) -> bool:
        if path.suffix.lower() in self.extensions:
            return True
        return any(head.startswith(m) for m in self._magic)

    def decode(self, path, options=None, progress=None):
        raise LogFormatError(f"{path}: {self.name} support not available in this build "
                             f"(module {self.module} is missing)")


#: What a missing module would have handled (name, extensions, leading bytes).
_PLACEHOLDERS = {
    "mares_logs.ingest.dataflash": ("dataflash", (".bin", ".log"), (b"\xa3\x95",)),
    "mares_logs.ingest.tlog": ("tlog", (".tlog",), ()),
}


def _load(module: str) -> Decoder:
    try:
        return importlib.import_module(module).DECODER
    except ModuleNotFoundError as exc:
        if exc.name != module or module not in _PLACEHOLDERS:
            raise
        name, exts, magic = _PLACEHOLDERS[module]
        return UnavailableDecoder(name, exts, magic, module)


def decoders() -> list[Decoder]:
    return [_load(name) for name in DECODER_MODULES]


def available(decoder: Decoder) -> bool:
    return not isinstance(decoder, UnavailableDecoder)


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
    found = decoders()
    # real decoders sniff by content first; placeholders only claim what nothing else does
    matches = [d for d in found if available(d) and d.sniff(path, head)]
    if not matches:
        matches = [d for d in found if not available(d) and d.sniff(path, head)]
    if not matches:
        raise LogFormatError(f"{path}: not a recognised log format (expected MCAP, MAVLink .tlog or "
                             "DataFlash .bin; use --format to force one)")
    if len(matches) > 1:
        by_ext = [d for d in matches if path.suffix.lower() in d.extensions]
        if by_ext:
            return by_ext[0]
    return matches[0]
