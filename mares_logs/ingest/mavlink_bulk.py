"""Bulk MAVLink packet decoding with numpy, from pymavlink's own message definitions.

A telemetry log is a stream of packets; every packet of one message type has the
same fixed payload layout (MAVLink 2 may cut trailing zero bytes, which the receiver
pads back). So instead of parsing packet by packet (pymavlink's ``parse_char``),
this module

1. walks the packet chain once to find where each packet starts (:func:`frame_packets`,
   the only per-packet Python loop, a few integer operations per packet),
2. reads every header field for all packets at once with fancy indexing,
3. checks the X.25 CRC of all packets of one length together, one byte column at a
   time (:func:`x25_crc_bulk`; the table-driven form of MAVLink's ``crc_accumulate``),
4. decodes each message type's payloads in one ``numpy`` structured-dtype view
   (:func:`decode_payloads`), the dtype built from the dialect's ``native_format``,
   ``ordered_fieldnames`` and ``array_lengths`` (the wire order, fields sorted by
   type size, exactly as pymavlink unpacks them).

Results equal pymavlink's ``recv_match`` field for field (tests/test_tlog.py checks
this on real and generated logs). Nothing here raises on damaged input: damaged bytes
are counted and skipped.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np

from ..errors import ConfigError

MAGIC_V1 = 0xFE
MAGIC_V2 = 0xFD
HEADER_V1 = 6  # magic, len, seq, sysid, compid, msgid
HEADER_V2 = 10  # magic, len, incompat, compat, seq, sysid, compid, msgid(3)
SIGNATURE_LEN = 13
IFLAG_SIGNED = 0x01

#: Tlog timestamps further than this from the previous good one are taken as garbage
#: when resynchronising (pymavlink's ``scan_timestamp`` uses the same 3-day window).
RESYNC_WINDOW_S = 3 * 24 * 3600
#: A tlog timestamp must lie in [2000-01-01, 2100-01-01) to start a record after garbage.
MIN_TLOG_US = 946_684_800 * 10**6
MAX_TLOG_US = 4_102_444_800 * 10**6


def _x25_table() -> np.ndarray:
    """Table for the reflected CRC-16/MCRF4XX (MAVLink's X.25, poly 0x8408, init 0xFFFF)."""
    tab = np.zeros(256, dtype=np.uint16)
    for i in range(256):
        c = i
        for _ in range(8):
            c = (c >> 1) ^ 0x8408 if c & 1 else c >> 1
        tab[i] = c
    return tab


X25_TABLE = _x25_table()
_X25_LIST = X25_TABLE.tolist()


def _x25_table2() -> np.ndarray:
    """Two bytes per step: after 16 input bits the whole 16-bit register has been shifted
    out, so the new register depends only on ``x = crc ^ (b0 | b1 << 8)``:
    ``crc' = (T[x & 0xFF] >> 8) ^ T[((x >> 8) ^ T[x & 0xFF]) & 0xFF]``."""
    x = np.arange(65536, dtype=np.uint32)
    t1 = X25_TABLE[x & 0xFF].astype(np.uint32)
    return ((t1 >> 8) ^ X25_TABLE[((x >> 8) ^ t1) & 0xFF]).astype(np.uint16)


X25_TABLE2 = _x25_table2()


def byte_rows(arr: np.ndarray, offsets: np.ndarray, width: int) -> np.ndarray:
    """(N, width) copy of ``arr[o:o + width]`` for each offset, in one gather over a
    sliding-window view; bytes past the end of ``arr`` read as 0."""
    n = arr.size
    out_n = offsets.size
    if width <= 0 or out_n == 0:
        return np.zeros((out_n, max(width, 0)), dtype=np.uint8)
    if n < width:
        arr = np.concatenate([arr, np.zeros(width - n, np.uint8)])
        n = width
    win = np.lib.stride_tricks.sliding_window_view(arr, width)
    lim = n - width
    rows = win[np.minimum(offsets, lim)]
    over = np.flatnonzero(offsets > lim)
    for i in over.tolist():  # only packets cut by the end of the file
        o = int(offsets[i])
        have = max(0, min(width, n - o))
        rows[i, :have] = arr[o:o + have]
        rows[i, have:] = 0
    return rows


def x25_crc(data: bytes | bytearray | memoryview, crc: int = 0xFFFF) -> int:
    """Scalar X.25 CRC (for resynchronisation checks on single packets)."""
    tab = _X25_LIST
    for b in data:
        crc = (crc >> 8) ^ tab[(crc ^ b) & 0xFF]
    return crc


def x25_crc_bulk(arr: np.ndarray, starts: np.ndarray, length: int, extra: np.ndarray) -> np.ndarray:
    """CRC of ``length`` bytes from each offset in ``starts`` (all the same length),
    followed by one ``extra`` byte per packet (the message's CRC_EXTRA), vectorised
    over packets: the loop runs over 16-bit words (two byte columns at a time)."""
    crc = np.full(starts.size, 0xFFFF, dtype=np.uint16)
    width = length + (length & 1)
    rows = byte_rows(arr, starts, width)
    words = rows.view("<u2")
    tab, tab2 = X25_TABLE, X25_TABLE2
    for j in range(length // 2):
        crc = tab2[crc ^ words[:, j]]
    if length & 1:
        crc = (crc >> 8) ^ tab[(crc ^ rows[:, length - 1]) & 0xFF]
    crc = (crc >> 8) ^ tab[(crc ^ extra) & 0xFF]
    return crc


# ---------------------------------------------------------------------------------------
# Dialects: pymavlink's generated modules, reduced to what bulk decoding needs.

_NUMPY_OF_STRUCT = {"B": "u1", "b": "i1", "H": "<u2", "h": "<i2", "I": "<u4", "i": "<i4",
                    "Q": "<u8", "q": "<i8", "f": "<f4", "d": "<f8"}


@dataclass(frozen=True)
class MessageLayout:
    """One message type's wire layout, from a pymavlink message class."""

    msgid: int
    name: str
    crc_extra: int
    size: int  # full (untruncated) payload size [bytes]
    dtype: np.dtype  # structured dtype of the payload, wire order, little-endian
    fieldnames: tuple[str, ...]  # declared order (what pymavlink's message exposes)
    char_fields: frozenset[str]  # decoded to str
    array_lengths: dict[str, int]  # numeric arrays (flattened to name[i])
    instance_field: str | None
    units: dict[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class Dialect:
    name: str
    messages: dict[int, MessageLayout]


def _layout(cls) -> MessageLayout:
    fmt = bytes(cls.native_format).decode()
    if fmt.startswith("<"):
        fmt = fmt[1:]
    fields = []
    chars, arrays = set(), {}
    for name, ch, alen in zip(cls.ordered_fieldnames, fmt, cls.array_lengths):
        if ch == "c":
            fields.append((name, f"S{max(alen, 1)}"))
            chars.add(name)
        elif alen:
            fields.append((name, _NUMPY_OF_STRUCT[ch], (alen,)))
            arrays[name] = alen
        else:
            fields.append((name, _NUMPY_OF_STRUCT[ch]))
    dt = np.dtype(fields)
    if dt.itemsize != cls.unpacker.size:  # pragma: no cover - would be a pymavlink change
        raise ConfigError(f"MAVLink message {cls.msgname}: layout size {dt.itemsize} != "
                          f"pymavlink's {cls.unpacker.size}")
    return MessageLayout(msgid=cls.id, name=cls.msgname, crc_extra=cls.crc_extra, size=dt.itemsize,
                         dtype=dt, fieldnames=tuple(cls.fieldnames), char_fields=frozenset(chars),
                         array_lengths=arrays, instance_field=getattr(cls, "instance_field", None),
                         units=dict(getattr(cls, "fieldunits_by_name", {}) or {}))


@lru_cache(maxsize=8)
def load_dialect(name: str = "ardupilotmega") -> Dialect:
    """The MAVLink 2 dialect ``name`` from pymavlink (``pymavlink.dialects.v20.<name>``)."""
    if not isinstance(name, str) or not name.replace("_", "").isalnum():
        raise ConfigError(f"MAVLink dialect {name!r}: not a dialect name (e.g. 'ardupilotmega', 'common')")
    try:
        mod = importlib.import_module(f"pymavlink.dialects.v20.{name}")
    except ImportError:
        raise ConfigError(f"MAVLink dialect '{name}' not found in pymavlink (pymavlink.dialects.v20."
                          f"{name}); try 'ardupilotmega', 'common' or 'all'") from None
    msgs = {int(k): _layout(cls) for k, cls in mod.mavlink_map.items()}
    return Dialect(name=name, messages=msgs)


# ---------------------------------------------------------------------------------------
# Framing

#: The most bytes :func:`_plausible_record` reads from a candidate position: its timestamp (8),
#: the longest packet (255 payload + 10 header + 2 CRC + 13 signature) and the next record's
#: timestamp and magic byte (9). A block's candidates closer than this to its end wait for the
#: next block, so a resynchronisation decides exactly as it would on the whole file.
RESYNC_LOOKAHEAD = 8 + 255 + HEADER_V2 + 2 + SIGNATURE_LEN + 9


@dataclass
class FrameScan:
    """Where packets start, and what the walk had to skip.

    Also the state carried from one block to the next by :func:`frame_block`: the last framed
    packet's timestamp (the resynchronisation window) and whether a search for the next
    plausible record is under way at the start of the next block."""

    starts: np.ndarray  # int64 offsets of each packet's magic byte
    garbage_bytes: int = 0
    resyncs: int = 0
    truncated_tail_bytes: int = 0
    last_us: int | None = None  # timestamp of the last packet framed so far
    searching: bool = False  # the next block starts inside garbage (search from its first byte)


def _packet_len(buf: bytes, m: int, n: int) -> int:
    """Total packet length at ``m`` (magic byte), or 0 if the header is cut off."""
    if m + 2 >= n:
        return 0
    if buf[m] == MAGIC_V1:
        return buf[m + 1] + HEADER_V1 + 2
    sig = SIGNATURE_LEN if buf[m + 2] & IFLAG_SIGNED else 0
    return buf[m + 1] + HEADER_V2 + 2 + sig


def _packet_crc_ok(buf: bytes, m: int, plen_total: int, dialect: Dialect) -> bool | None:
    """CRC check of one packet; None when the message id is not in the dialect."""
    if buf[m] == MAGIC_V1:
        hdr, msgid = HEADER_V1, buf[m + 5]
    else:
        hdr, msgid = HEADER_V2, buf[m + 7] | (buf[m + 8] << 8) | (buf[m + 9] << 16)
    lay = dialect.messages.get(msgid)
    if lay is None:
        return None
    payload_end = m + hdr + buf[m + 1]
    crc = x25_crc(buf[m + 1:payload_end])
    crc = x25_crc(bytes((lay.crc_extra,)), crc)
    return crc == (buf[payload_end] | (buf[payload_end + 1] << 8))


def _plausible_record(buf: bytes, p: int, n: int, dialect: Dialect, last_us: int | None) -> bool:
    """Could a tlog record (timestamp + packet) start at ``p``? Used only after garbage."""
    m = p + 8
    if m >= n or buf[m] not in (MAGIC_V1, MAGIC_V2):
        return False
    us = int.from_bytes(buf[p:m], "big")
    if not MIN_TLOG_US <= us < MAX_TLOG_US:
        return False
    if last_us is not None and abs(us - last_us) > RESYNC_WINDOW_S * 10**6:
        return False
    L = _packet_len(buf, m, n)
    if L == 0 or m + L > n:
        return False
    ok = _packet_crc_ok(buf, m, L, dialect)
    if ok is None:  # unknown message: accept only if the next record lines up too
        q = m + L
        return q == n or (q + 8 < n and buf[q + 8] in (MAGIC_V1, MAGIC_V2))
    return ok


@dataclass
class _Links:
    """Every byte of a block that could be a magic byte, with where its packet would end and
    which candidate starts the record after it (-1: the chain breaks there)."""

    cand: np.ndarray  # int64 offsets of candidate magic bytes
    end: np.ndarray  # int64 start of the record after each candidate's packet
    complete: np.ndarray  # bool: the packet (and its header) lies inside the block
    nxt: list  # index of the next record's candidate, or -1 (a list: the walk's hot lookup)


#: At most this many candidate magic bytes are linked at once (about 100 bytes of arrays and
#: list each): a block made of nothing but 0xFD/0xFE bytes is framed in windows holding this
#: many candidates instead of costing ~100x its size.
MAX_CANDIDATES = 1 << 19
_SCAN_SLICE = 1 << 20  # bytes compared at once when looking for candidates


def _candidates(arr: np.ndarray, limit: int) -> np.ndarray:
    """Offsets (>= 8) of the bytes that could be a magic byte, at most ``limit + 1`` of them,
    found one slice at a time (the comparisons' temporaries stay small)."""
    parts, count = [], 0
    for a in range(8, arr.size, _SCAN_SLICE):
        s = arr[a:a + _SCAN_SLICE]
        c = np.flatnonzero((s == MAGIC_V1) | (s == MAGIC_V2)).astype(np.int64)
        c += a
        parts.append(c)
        count += c.size
        if count > limit:
            break
    return np.concatenate(parts) if parts else np.zeros(0, np.int64)


def _links(arr: np.ndarray, cand: np.ndarray) -> _Links:
    """The links of every candidate packet start, computed for the whole window at once."""
    n = arr.size
    if cand.size == 0:
        return _Links(cand, cand, np.zeros(0, bool), [])
    last = n - 1  # header bytes of a packet cut by the end read as the last byte (never used:
    # such a packet is not complete)
    v2 = arr[cand] == MAGIC_V2
    plen = arr[np.minimum(cand + 1, last)].astype(np.int64)
    signed = (arr[np.minimum(cand + 2, last)] & IFLAG_SIGNED) != 0
    length = np.where(v2, plen + HEADER_V2 + 2 + np.where(signed, SIGNATURE_LEN, 0), plen + HEADER_V1 + 2)
    del v2, plen, signed
    end = cand + length
    del length
    complete = (end <= n) & (cand + 2 < n)
    nxt = np.searchsorted(cand, end + 8)
    nxt_c = np.minimum(nxt, cand.size - 1)
    # a link exists when the next record starts with a candidate whose packet is complete
    linked = complete & (nxt < cand.size) & (cand[nxt_c] == end + 8) & complete[nxt_c]
    del nxt_c
    nxt_l = np.where(linked, nxt, -1).tolist()  # the only per-packet Python list
    return _Links(cand, end, complete, nxt_l)


def frame_tlog(buf: bytes, dialect: Dialect) -> FrameScan:
    """Walk ``[8-byte BE µs time][packet]`` records of a whole file; resynchronise after
    garbage (:func:`frame_block` with the file as one final block)."""
    scan = FrameScan(starts=np.zeros(0, np.int64))
    view, off, starts = memoryview(buf), 0, []
    while True:
        s, used, whole = frame_block(view[off:], dialect, scan, final=True)
        starts.append(s + off)
        off += used
        if whole:
            break
    scan.starts = np.concatenate(starts)
    return scan


def frame_block(buf: bytes | bytearray | memoryview, dialect: Dialect, scan: FrameScan,
                final: bool) -> tuple[np.ndarray, int, bool]:
    """Frame one block of a tlog: (packet starts in ``buf``, bytes of ``buf`` settled, whether
    the whole block was looked at).

    The bytes after the settled part (a record cut by the block's end, or candidates of a
    resynchronisation too close to the end to be judged) are to be prepended to the next block;
    ``scan`` carries the counters and the walk's state, so framing a file block by block gives
    exactly what framing it whole gives. ``final``: ``buf`` ends where the file ends. A block
    with more than :data:`MAX_CANDIDATES` candidate magic bytes is framed only up to the first
    candidate past them (the third value is False): call again with the unsettled rest.

    Every byte that could be a magic byte is a candidate packet start; for all of them at
    once, numpy computes where the packet would end and which candidate would start the
    next record. Following that chain from the first record is then a list walk (one
    integer lookup per packet). A packet whose CRC is bad is still stepped over by its
    declared length (as pymavlink does, so the two agree packet for packet); only where
    the chain breaks (the next record does not start with a magic byte) is the stream
    searched forward for the next position holding a plausible timestamp and a packet
    with a valid CRC.
    """
    arr = np.frombuffer(buf, dtype=np.uint8)
    cand = _candidates(arr, MAX_CANDIDATES)
    whole = cand.size <= MAX_CANDIDATES
    if not whole:  # a window of the block; the rest is framed by the next call
        arr, cand, final = arr[:int(cand[MAX_CANDIDATES])], cand[:MAX_CANDIDATES], False
    n = arr.size
    lk = _links(arr, cand)
    cand, end, complete, nxt_l = lk.cand, lk.end, lk.complete, lk.nxt
    ncand = cand.size
    # resynchronisation candidates at or after this position are judged in the next block
    limit = n if final else n - RESYNC_LOOKAHEAD
    out: list[int] = []
    append = out.append
    p = 0
    searching, first, cut = scan.searching, 0, False  # first: the earliest candidate record start
    while True:
        if not searching:
            if p + 8 >= n:
                break
            i = int(np.searchsorted(cand, p + 8))
            if i < ncand and cand[i] == p + 8:
                if complete[i]:
                    while True:  # follow the chain (the hot loop: one list lookup per packet)
                        append(i)
                        j = nxt_l[i]
                        if j < 0:
                            break
                        i = j
                    p = int(end[i])
                    continue
                if not final:  # a record cut by the block's end: carried to the next block
                    break
                cut = True  # a packet running past the end of the file
            searching, first = True, p + 1
        # garbage, or a cut-off packet: search forward for the next plausible record
        if out:
            s0 = int(cand[out[-1]])
            scan.last_us = int.from_bytes(buf[s0 - 8:s0], "big")
        found = -1
        k = int(np.searchsorted(cand, first + 8))
        while k < ncand:
            c = int(cand[k]) - 8
            if c >= limit:
                break
            if _plausible_record(buf, c, n, dialect, scan.last_us):
                found = c
                break
            k += 1
        if found < 0 and not final:  # judge the rest in the next block, with more bytes
            resume = max(first, limit)
            scan.garbage_bytes += resume - p
            p = resume
            break
        scan.resyncs += 1
        searching = False
        if found < 0:
            if cut:
                scan.truncated_tail_bytes += n - p
            else:
                scan.garbage_bytes += n - p
            p = n
            break
        scan.garbage_bytes += found - p
        p = found
    if final and p < n:  # fewer than 9 bytes left: a record cut inside its timestamp
        scan.truncated_tail_bytes += n - p
    if out:
        s0 = int(cand[out[-1]])
        scan.last_us = int.from_bytes(buf[s0 - 8:s0], "big")
    scan.searching = searching
    starts = cand[np.asarray(out, dtype=np.int64)] if out else np.zeros(0, np.int64)
    return starts, (n if final else p), whole


# ---------------------------------------------------------------------------------------
# Headers, CRC, payloads

@dataclass
class Packets:
    """Header fields of framed packets (one entry per packet, file order)."""

    start: np.ndarray  # int64 offset of the magic byte
    v2: np.ndarray  # bool
    plen: np.ndarray  # int64 payload length on the wire
    hdr: np.ndarray  # int64 header length
    incompat: np.ndarray  # uint8
    sysid: np.ndarray  # uint8
    compid: np.ndarray  # uint8
    msgid: np.ndarray  # int64

    def __len__(self) -> int:
        return int(self.start.size)

    def subset(self, mask: np.ndarray) -> Packets:
        return Packets(*(getattr(self, f)[mask] for f in
                         ("start", "v2", "plen", "hdr", "incompat", "sysid", "compid", "msgid")))


def read_headers(arr: np.ndarray, starts: np.ndarray) -> Packets:
    s = starts
    v2 = arr[s] == MAGIC_V2
    plen = arr[s + 1].astype(np.int64)
    hdr = np.where(v2, HEADER_V2, HEADER_V1).astype(np.int64)
    incompat = np.where(v2, arr[s + 2], 0).astype(np.uint8)
    sysid = np.where(v2, arr[s + 5], arr[s + 3]).astype(np.uint8)
    compid = np.where(v2, arr[s + 6], arr[s + 4]).astype(np.uint8)
    # v2 msgid bytes at 7,8,9; v1 msgid at 5 (indices are in range: the packet is complete)
    lo = np.where(v2, arr[s + 7], arr[s + 5]).astype(np.int64)
    mid = np.where(v2, arr[np.where(v2, s + 8, s)], 0).astype(np.int64)
    hi = np.where(v2, arr[np.where(v2, s + 9, s)], 0).astype(np.int64)
    msgid = lo | (mid << 8) | (hi << 16)
    return Packets(start=s, v2=v2, plen=plen, hdr=hdr, incompat=incompat, sysid=sysid,
                   compid=compid, msgid=msgid)


def dense_ids(keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``np.unique(keys, return_inverse=True)`` for non-negative integer keys, by counting
    when they are below 2**20 (message ids: no sort of every packet)."""
    if keys.size == 0 or int(keys.min()) < 0 or int(keys.max()) >= 1 << 20:
        return np.unique(keys, return_inverse=True)
    present = np.flatnonzero(np.bincount(keys))
    lut = np.zeros(int(present[-1]) + 1, dtype=np.int64)
    lut[present] = np.arange(present.size)
    return present.astype(keys.dtype), lut[keys]


def group_by(keys: np.ndarray):
    """Yield (key, indices) for each distinct key, indices ascending (file order)."""
    if keys.size == 0:
        return
    lo = int(keys.min())
    if int(keys.max()) - lo < 1 << 16:  # message ids, lengths: a 16-bit radix sort (3x faster)
        order = np.argsort((keys - lo).astype(np.uint16), kind="stable")
    else:
        order = np.argsort(keys, kind="stable")
    k = keys[order]
    cut = np.flatnonzero(k[1:] != k[:-1]) + 1
    for a, b in zip(np.r_[0, cut].tolist(), np.r_[cut, k.size].tolist()):
        yield k[a].item(), order[a:b]


def check_crc(arr: np.ndarray, pk: Packets, dialect: Dialect) -> tuple[np.ndarray, np.ndarray]:
    """(known, crc_ok) per packet: is the msgid in the dialect, does its CRC match."""
    n = len(pk)
    ids, inv = dense_ids(pk.msgid)
    lays = [dialect.messages.get(i) for i in ids.tolist()]
    known = np.array([x is not None for x in lays], dtype=bool)[inv] if n else np.zeros(0, bool)
    extra = np.array([x.crc_extra if x else 0 for x in lays], dtype=np.uint16)[inv] if n else \
        np.zeros(0, np.uint16)
    ok = np.zeros(n, dtype=bool)
    body = np.where(known, pk.hdr - 1 + pk.plen, -1)  # bytes covered by the CRC, after the magic
    for L, sel in group_by(body):
        if L < 0:
            continue
        crc = x25_crc_bulk(arr, pk.start[sel] + 1, int(L), extra[sel])
        at = pk.start[sel] + 1 + L
        stored = arr[at].astype(np.uint16) | (arr[at + 1].astype(np.uint16) << 8)
        ok[sel] = crc == stored
    return known, ok


def payload_columns(arr: np.ndarray, pk: Packets, lay: MessageLayout):
    """Yield (field, column) for all payloads of one message type, in declared field order
    (arrays flattened to ``name[i]``): char fields decoded to ``str``, numbers as views in
    their wire type into one fresh buffer, for the caller to widen or cast into place
    (:func:`wide_dtype`), so a large file's blocks need no intermediate copy per field.

    Payloads shorter than the layout (MAVLink 2 trailing-zero truncation, MAVLink 1
    without extensions) are zero-padded, longer ones cut, as pymavlink does.
    """
    n = len(pk)
    raw = byte_rows(arr, pk.start + pk.hdr, lay.size)
    short = np.flatnonzero(pk.plen < lay.size)
    if short.size:  # zero what lies beyond each short payload (its CRC and the next record)
        sub = raw[short]
        sub[np.arange(lay.size)[None, :] >= pk.plen[short][:, None]] = 0
        raw[short] = sub
    rec = raw.view(lay.dtype).reshape(n)
    for name in lay.fieldnames:
        col = rec[name]
        if name in lay.char_fields:
            yield name, decode_chars(col)
        elif name in lay.array_lengths:
            for i in range(lay.array_lengths[name]):
                yield f"{name}[{i}]", col[:, i]
        else:
            yield name, col


def decode_payloads(arr: np.ndarray, pk: Packets, lay: MessageLayout) -> dict[str, np.ndarray]:
    """All payloads of one message type -> {field: column} (declared field order), numbers
    widened (:func:`_widen`)."""
    return {name: col if col.dtype == object else _widen(col)
            for name, col in payload_columns(arr, pk, lay)}


def wide_dtype(dtype: np.dtype) -> np.dtype:
    """The dtype a decoded column has: float64 for floats (exactly what pymavlink's Python
    floats hold), integers in native byte order, str as objects."""
    if dtype.kind == "f":
        return np.dtype(np.float64)
    if dtype.kind == "O":
        return dtype
    return dtype.newbyteorder("=")


def _widen(col: np.ndarray) -> np.ndarray:
    """float32 -> float64 (exactly what pymavlink's Python floats hold); ints kept."""
    if col.dtype.kind == "f":
        with np.errstate(invalid="ignore"):  # signalling NaNs stay NaN, as in struct.unpack
            return col.astype(np.float64)
    return np.ascontiguousarray(col).astype(col.dtype.newbyteorder("="))


def decode_chars(col: np.ndarray) -> np.ndarray:
    """Fixed char arrays -> str, as pymavlink does (up to the first NUL, ASCII, invalid
    bytes replaced)."""
    out = np.empty(col.size, dtype=object)
    cache: dict[bytes, str] = {}
    for i, b in enumerate(col.tolist()):
        s = cache.get(b)
        if s is None:
            s = cache[b] = b.split(b"\x00", 1)[0].decode("ascii", errors="replace")
        out[i] = s
    return out


def tlog_times_us(arr: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """The 8-byte big-endian µs timestamp before each packet."""
    return byte_rows(arr, starts - 8, 8).view(">u8").reshape(-1).astype(np.uint64)


def layout_summary(lay: MessageLayout) -> dict[str, Any]:  # pragma: no cover - debugging aid
    return {"msgid": lay.msgid, "name": lay.name, "size": lay.size, "dtype": str(lay.dtype)}
