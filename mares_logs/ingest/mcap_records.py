"""Record framing of a decompressed MCAP chunk, as arrays (format only, no meaning).

A chunk is a run of records ``opcode u8 | length u64 | body``. Walking it needs one Python
step per record (each length says where the next record starts); everything else about the
records (opcodes, channel ids, timestamps, payload bounds) is then read for all of them at
once with numpy, instead of a Python call per message. On a 1-h log of 540 000 JSON messages
this halves the decoder's framing time (issue 16).

Message record body (MCAP spec): ``channel_id u16 | sequence u32 | log_time u64 |
publish_time u64 | data``, so in a record starting at ``o`` the channel id is at ``o + 9``,
log_time at ``o + 15``, publish_time at ``o + 23`` and the data at ``o + 31``.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np

_REC_HEAD = struct.Struct("<BQ")
MESSAGE_HEAD_BYTES = 22  # channel_id + sequence + log_time + publish_time


@dataclass(frozen=True)
class ChunkRecords:
    """The well-framed records of one chunk, in file order.

    ``offset`` [byte] where each record starts in the chunk, ``op`` its opcode, ``length``
    [byte] its body length; ``intact`` is False when the chunk ends in a malformed record
    (runs past the end, unknown opcode, or a partial header): records before it are kept."""

    offset: np.ndarray  # int64
    op: np.ndarray  # uint8
    length: np.ndarray  # int64
    intact: bool


def _gather(b: np.ndarray, at: np.ndarray, dtype: str) -> np.ndarray:
    """Little-endian integers of ``dtype`` starting at byte positions ``at`` of ``b``."""
    width = np.dtype(dtype).itemsize
    if at.size == 0:
        return np.empty(0, dtype=dtype)
    idx = at[:, None] + np.arange(width)
    return np.ascontiguousarray(b[idx]).view(dtype).ravel()


def walk(buf: bytes, known_ops: np.ndarray) -> ChunkRecords:
    """The records of ``buf``; ``known_ops`` is a 256-entry bool table of acceptable opcodes.

    The walk stops at the first record that runs past the end of ``buf`` or has an opcode
    outside ``known_ops`` (what follows a bad record cannot be trusted to be framed)."""
    n = len(buf)
    starts: list[int] = []
    append, unpack = starts.append, _REC_HEAD.unpack_from
    pos = 0
    while pos + 9 <= n:
        append(pos)
        pos += 9 + unpack(buf, pos)[1]
    intact = pos == n
    if pos > n:  # the last record runs past the end
        starts.pop()
    offset = np.array(starts, dtype=np.int64)
    b = np.frombuffer(buf, dtype=np.uint8)
    op = b[offset] if offset.size else np.empty(0, dtype=np.uint8)
    bad = ~known_ops[op]
    if bad.any():
        k = int(np.argmax(bad))
        offset, op, intact = offset[:k], op[:k], False
    length = _gather(b, offset + 1, "<u8").astype(np.int64)
    return ChunkRecords(offset, op, length, intact)


def message_fields(buf: bytes, offset: np.ndarray, publish_time: bool) -> tuple[np.ndarray, np.ndarray]:
    """Channel id (uint16) and the chosen timestamp [ns] (int64) of the message records at
    ``offset`` (each at least ``MESSAGE_HEAD_BYTES`` long)."""
    b = np.frombuffer(buf, dtype=np.uint8)
    cid = _gather(b, offset + 9, "<u2")
    t = _gather(b, offset + (23 if publish_time else 15), "<u8").astype(np.int64)
    return cid, t


__all__ = ["MESSAGE_HEAD_BYTES", "ChunkRecords", "message_fields", "walk"]
