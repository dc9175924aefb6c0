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
MESSAGE_OP = 0x05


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


def walk_indexed(buf: bytes, known_ops: np.ndarray, message_offsets: np.ndarray) -> ChunkRecords | None:
    """The records of ``buf`` found through the chunk's MessageIndex offsets, or None when the
    index does not describe ``buf`` exactly (then :func:`walk` it).

    Every indexed offset must hold a Message record; the records between and around them
    (Schema, Channel... which the index does not list) are walked one by one, and each such
    stretch must end exactly where the next indexed message starts, the last one exactly at
    the end of ``buf``: the result is then the very list :func:`walk` gives, without a Python
    step per message. A missing, partial or damaged index only costs the walk."""
    n = len(buf)
    offs = np.sort(message_offsets.astype(np.int64))
    if offs.size == 0 or offs[0] < 0 or int(offs[-1]) + 9 > n or (offs[1:] == offs[:-1]).any():
        return None
    b = np.frombuffer(buf, dtype=np.uint8)
    if not (b[offs] == MESSAGE_OP).all():
        return None
    length = _gather(b, offs + 1, "<u8")
    if (length > n).any():
        return None
    length = length.astype(np.int64)
    ends = offs + 9 + length
    gap_from = np.concatenate(([0], ends))
    gap_to = np.concatenate((offs, [n]))
    if (gap_from > gap_to).any():  # overlapping records: not an index of this chunk
        return None
    extra_off: list[int] = []
    extra_len: list[int] = []
    unpack = _REC_HEAD.unpack_from
    for a, z in zip(gap_from[gap_from < gap_to].tolist(), gap_to[gap_from < gap_to].tolist()):
        pos = a
        while pos + 9 <= z:
            op, ln = unpack(buf, pos)
            if not known_ops[op] or op == MESSAGE_OP:  # an unindexed message: the index is partial
                return None
            extra_off.append(pos)
            extra_len.append(ln)
            pos += 9 + ln
        if pos != z:
            return None
    if extra_off:
        offs = np.concatenate((offs, np.array(extra_off, dtype=np.int64)))
        order = np.argsort(offs, kind="stable")
        offs = offs[order]
        length = np.concatenate((length, np.array(extra_len, dtype=np.int64)))[order]
    return ChunkRecords(offs, b[offs], length, True)


def message_fields(buf: bytes, offset: np.ndarray, publish_time: bool) -> tuple[np.ndarray, np.ndarray]:
    """Channel id (uint16) and the chosen timestamp [ns] (int64) of the message records at
    ``offset`` (each at least ``MESSAGE_HEAD_BYTES`` long)."""
    b = np.frombuffer(buf, dtype=np.uint8)
    cid = _gather(b, offset + 9, "<u2")
    t = _gather(b, offset + (23 if publish_time else 15), "<u8").astype(np.int64)
    return cid, t


__all__ = ["MESSAGE_HEAD_BYTES", "MESSAGE_OP", "ChunkRecords", "message_fields", "walk", "walk_indexed"]
