"""MAVLink telemetry logs (.tlog) -> :class:`RawLog`, decoded in bulk.

A tlog (QGroundControl, Mission Planner, MAVProxy, BlueOS) is a sequence of records
``[8-byte big-endian µs Unix time][MAVLink 1 (0xFE) or 2 (0xFD) packet]``. Tables are
named by message type (``ATTITUDE``); numeric arrays are flattened (``voltages[0]``);
char arrays are ``str``. Messages with an instance field (pymavlink's
``instance_field``, e.g. ``BATTERY_STATUS.id``) also get one table per instance,
``NAME[i]``. The clock is Unix time from the record prefix.

Options (``decoder`` table of a mapping, or ``--decoder-option``):

``dialect``
    pymavlink dialect name (default ``ardupilotmega``; ``common``, ``all``, ... ).
``system`` / ``component``
    keep packets from this source only. ``"auto"`` (default): the vehicle, i.e. the
    source of the most autopilot HEARTBEATs (``autopilot`` not
    ``MAV_AUTOPILOT_INVALID``, type not GCS); next to an explicit number, ``"auto"``
    means that system's (component's) autopilot, or every source when it has none;
    ``"all"``: keep every source (then each table gets ``_sysid``/``_compid`` fields).
    Packets from other sources are counted in ``report.skipped["other_source"]``, per
    source in ``metadata["sources"]``.

Bad-CRC packets, packets of message ids the dialect does not know and undecodable
bytes are skipped and counted in ``report.skipped``; they never stop decoding.

The file is read in blocks (:data:`BLOCK_BYTES`), never past the size it had when opened, and
decoded straight into the final columns: peak memory is the decoded tables plus one block's
work, not several times the file (the result is the same for every block size).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError, LogFormatError
from ..paths import open_input_file
from . import mavlink_bulk as mb
from .raw import Decoder, DecodeReport, RawLog, RawTable

MAV_AUTOPILOT_INVALID = 8
MAV_TYPE_GCS = 6
HEARTBEAT_ID = 0

_OPTIONS = {"dialect", "system", "component"}


def _source_option(path: Path, name: str, value: Any) -> int | str:
    if value is None or value == "auto":
        return "auto"
    if value == "all":
        return "all"
    if isinstance(value, bool) or not isinstance(value, int | str):
        raise ConfigError(f"{path}: tlog option {name}={value!r}: expected 0-255, 'auto' or 'all'")
    try:
        v = int(value)
    except ValueError:
        raise ConfigError(f"{path}: tlog option {name}={value!r}: expected 0-255, 'auto' or 'all'") from None
    if not 0 <= v <= 255:
        raise ConfigError(f"{path}: tlog option {name}={value!r}: expected 0-255, 'auto' or 'all'")
    return v


#: Bytes read per block. Memory is bounded by one block's framing (a few times this) plus what
#: is decoded, in its wire types until the tables are assembled, instead of by ~5x the file
#: size when the whole file was framed at once; blocks this large keep numpy's per-call cost
#: negligible (one block per file up to 32 MiB: small files are read exactly as before).
BLOCK_BYTES = 16 << 20
#: The smallest block :func:`decode_tlog` accepts: a block must hold more than a
#: resynchronisation's look-ahead (:data:`mavlink_bulk.RESYNC_LOOKAHEAD`) to make progress.
MIN_BLOCK_BYTES = 4096


class _Column:
    """One decoded column, grown block by block in its final dtype.

    Growth is in place (``ndarray.resize``: ``realloc``, which moves large blocks by
    remapping pages, not by copying them), starting from an estimate made from the first
    block that has the message, so a large file's columns are neither copied nor
    concatenated at the end, and freed per-block pieces cannot fragment the heap. ``str``
    columns (object arrays, not resizable in place) are kept as parts and joined once."""

    def __init__(self, dtype: np.dtype, capacity: int):
        self.n = 0
        self.parts: list[np.ndarray] | None = [] if dtype.kind == "O" else None
        self.a = np.empty(0 if self.parts is not None else max(int(capacity), 16), dtype=dtype)

    def extend(self, x: np.ndarray) -> None:
        """Append ``x`` (cast to the column's dtype exactly as ``astype`` would)."""
        if self.parts is not None:
            self.parts.append(x)
            self.n += x.size
            return
        k = x.size
        if self.n + k > self.a.size:
            self.a.resize(max(self.n + k, self.a.size + self.a.size // 2), refcheck=False)
        with np.errstate(invalid="ignore"):  # signalling NaNs stay NaN, as in struct.unpack
            self.a[self.n:self.n + k] = x
        self.n += k

    def finish(self) -> np.ndarray:
        """The column, its spare capacity released."""
        if self.parts is not None:
            out = np.concatenate(self.parts) if self.parts else self.a
            self.parts = None
            return out
        self.a.resize(self.n, refcheck=False)
        return self.a


class _Message:
    """The good packets of one message type collected so far: times, sources, fields."""

    def __init__(self, capacity: int):
        self.capacity = capacity
        self.t = _Column(np.dtype(np.float64), capacity)
        self.sysid = _Column(np.dtype(np.uint8), capacity)
        self.compid = _Column(np.dtype(np.uint8), capacity)
        self.fields: dict[str, _Column] = {}

    def extend(self, t: np.ndarray, sub: mb.Packets, columns) -> None:
        self.t.extend(t)
        self.sysid.extend(sub.sysid)
        self.compid.extend(sub.compid)
        for name, col in columns:
            c = self.fields.get(name)
            if c is None:
                c = self.fields[name] = _Column(mb.wide_dtype(col.dtype), self.capacity)
            c.extend(col)


@dataclass
class _Collected:
    """What the blocks of one file add up to: counts (in file order, so notes list message ids
    exactly as a one-pass decode does) and the decoded columns per message id."""

    size: int = 0  # the file's size when opened (for capacity estimates)
    read: int = 0  # bytes read so far
    messages: dict[int, _Message] = field(default_factory=dict)
    packets: int = 0
    unknown: Counter = field(default_factory=Counter)
    bad_crc: int = 0
    bad_flags: int = 0
    sources: Counter = field(default_factory=Counter)  # (sysid, compid) -> good packets
    t_min: float | None = None


def _collect_block(arr: np.ndarray, starts: np.ndarray, dia: mb.Dialect, col: _Collected) -> None:
    """Check and decode the packets framed in one block into ``col``; nothing of the block is
    kept but copies of the good packets' fields (so the block's bytes can be freed)."""
    pk = mb.read_headers(arr, starts)
    known, crc_ok = mb.check_crc(arr, pk, dia)
    flags_ok = (pk.incompat & ~np.uint8(mb.IFLAG_SIGNED)) == 0
    col.packets += len(pk)
    if not known.all():
        col.unknown.update(pk.msgid[~known].tolist())
    col.bad_crc += int((known & ~crc_ok).sum())
    col.bad_flags += int((known & crc_ok & ~flags_ok).sum())
    good = known & crc_ok & flags_ok
    del known, crc_ok, flags_ok
    t_all = mb.tlog_times_us(arr, pk.start).astype(np.float64) * 1e-6
    t_min = float(t_all.min())
    col.t_min = t_min if col.t_min is None else min(col.t_min, t_min)
    counts = np.bincount(pk.sysid[good].astype(np.int64) * 256 + pk.compid[good], minlength=1)
    src_key = np.flatnonzero(counts)  # (sysid, compid) pairs as sysid * 256 + compid, ascending
    src_n = counts[src_key]
    for k, c in zip(src_key.tolist(), src_n.tolist()):
        col.sources[(k >> 8, k & 0xFF)] += c
    idx = np.flatnonzero(good)
    for msgid, order in mb.group_by(pk.msgid[idx]):
        sel = idx[order]
        sub = pk.subset(sel)
        msg = col.messages.get(msgid)
        if msg is None:  # this block's rate over the rest of the file, a little more
            left = max(col.size - col.read, 0)
            msg = col.messages[msgid] = _Message(sel.size + int(sel.size * 1.02 * left / max(arr.size, 1)))
        msg.extend(t_all[sel], sub, mb.payload_columns(arr, sub, dia.messages[msgid]))


def _read_into(fh, view: memoryview) -> int:
    """Fill ``view`` from ``fh``; fewer bytes only at the end of the file."""
    got = 0
    while got < len(view):
        k = fh.readinto(view[got:])
        if not k:
            break
        got += k
    return got


def _frame_file(path: Path, dia: mb.Dialect, col: _Collected, block_bytes: int,
                progress=None) -> tuple[mb.FrameScan, int]:
    """Frame and collect ``path`` block by block: (the framing's counts, bytes read).

    Reads at most the size the file had when it was opened (a log still being written, or
    anything else that grows, is read up to that size and no further); a file that shrinks
    ends where it ends. The bytes a block could not settle (a record cut by its end) are
    carried to the next one."""
    block_bytes = max(int(block_bytes), MIN_BLOCK_BYTES)
    scan = mb.FrameScan(starts=np.zeros(0, np.int64))
    fh, size = open_input_file(path, error=LogFormatError, what="log file")  # no FIFO or device: it would never end
    done = 0
    with fh:
        col.size = size
        carry = b""
        while True:
            want = min(block_bytes, size - done)
            buf = bytearray(len(carry) + want)
            buf[:len(carry)] = carry
            try:
                with memoryview(buf) as mv:
                    got = _read_into(fh, mv[len(carry):])
            except OSError as exc:
                raise LogFormatError(f"{path}: cannot read at byte {done} ({exc.strerror or exc})") from None
            done += got
            col.read = done
            if got < want:  # the file shrank while it was read
                del buf[len(carry) + got:]
            final = got < want or done >= size
            view, arr, off = memoryview(buf), np.frombuffer(buf, dtype=np.uint8), 0
            while True:  # more than one window only for blocks crowded with magic bytes
                starts, used, whole = mb.frame_block(view[off:], dia, scan, final)
                if starts.size:
                    _collect_block(arr, starts + off, dia, col)
                off += used
                if whole:
                    break
            carry = bytes(buf[off:])
            del buf, view, arr, starts
            if progress and size:
                progress(0.9 * done / size)
            if final:
                return scan, done


def vehicle_source(heartbeats: _Message | None, system: int | None = None,
                   component: int | None = None) -> tuple[int, int] | None:
    """(sysid, compid) sending the most autopilot HEARTBEATs (restricted to ``system`` /
    ``component`` when given), or None if there are none."""
    if heartbeats is None:
        return None
    sysid, compid = heartbeats.sysid.a[:heartbeats.sysid.n], heartbeats.compid.a[:heartbeats.compid.n]
    sel = np.ones(sysid.size, dtype=bool)
    if system is not None:
        sel &= sysid == system
    if component is not None:
        sel &= compid == component
    if not sel.any():
        return None
    autopilot = heartbeats.fields["autopilot"].a[:sysid.size][sel]
    typ = heartbeats.fields["type"].a[:sysid.size][sel]
    auto = (autopilot != MAV_AUTOPILOT_INVALID) & (typ != MAV_TYPE_GCS)
    if not auto.any():
        return None
    src = Counter(zip(sysid[sel][auto].tolist(), compid[sel][auto].tolist()))
    return max(src.items(), key=lambda kv: (kv[1], -kv[0][0], -kv[0][1]))[0]


def _table(lay: mb.MessageLayout, msg: _Message, want_sys, want_comp, multi_source: bool) -> RawTable | None:
    """One message type's table, its packets cut to the wanted source (None: no packet left)."""
    sysid, compid = msg.sysid.finish(), msg.compid.finish()
    keep = None
    if isinstance(want_sys, int):
        keep = sysid == want_sys
    if isinstance(want_comp, int):
        keep = (compid == want_comp) if keep is None else keep & (compid == want_comp)
    if keep is not None and keep.all():
        keep = None
    if keep is not None and not keep.any():
        return None

    def done(c: _Column) -> np.ndarray:
        a = c.finish()
        return a if keep is None else a[keep]

    t = done(msg.t)
    fields = {name: done(c) for name, c in msg.fields.items()}
    msg.fields.clear()
    if multi_source:
        fields["_sysid"] = sysid if keep is None else sysid[keep]
        fields["_compid"] = compid if keep is None else compid[keep]
    return RawTable(name=lay.name, t=t, fields=fields, schema_name=lay.name, encoding="mavlink")


def _add_instances(tables: dict[str, RawTable], lay: mb.MessageLayout, tab: RawTable) -> None:
    """One table per instance (``NAME[i]``) for messages with an instance field."""
    inst = lay.instance_field
    if not inst or inst not in tab.fields:
        return
    vals = tab.fields[inst]
    uniq = np.unique(vals).tolist()
    for v in uniq:
        nm = f"{lay.name}[{v}]"
        if len(uniq) == 1:  # one instance: share the arrays, no copy
            tables[nm] = RawTable(name=nm, t=tab.t, fields=dict(tab.fields), schema_name=lay.name,
                                  encoding="mavlink")
            continue
        m = vals == v
        tables[nm] = RawTable(name=nm, t=tab.t[m], fields={f: a[m] for f, a in tab.fields.items()},
                              schema_name=lay.name, encoding="mavlink")


def decode_tlog(path: str | Path, dialect: str = "ardupilotmega", system: int | str = "auto",
                component: int | str = "auto", progress=None, block_bytes: int = BLOCK_BYTES) -> RawLog:
    """Decode a .tlog file (see the module docstring for the options), ``block_bytes`` at a
    time: peak memory is about the decoded tables plus one block's work, whatever the file
    size, and the result is the same for every block size."""
    path = Path(path)
    system = _source_option(path, "system", system)
    component = _source_option(path, "component", component)
    dia = mb.load_dialect(dialect)
    col = _Collected()
    scan, n_read = _frame_file(path, dia, col, block_bytes, progress)
    report = DecodeReport()
    if scan.garbage_bytes:
        report.skip("garbage_bytes", scan.garbage_bytes)
        report.notes.append(f"{scan.resyncs} resynchronisation(s) after {scan.garbage_bytes} "
                            "bytes that were not tlog records")
    if scan.truncated_tail_bytes:
        report.stopped_early = True
        report.stopped_at_byte = n_read - scan.truncated_tail_bytes
        report.stop_reason = (f"last record cut off ({scan.truncated_tail_bytes} bytes at the end "
                              "of the file); everything before it was decoded")
    if col.packets == 0:
        raise LogFormatError(f"{path}: no MAVLink packets found (not a tlog, or damaged beyond use)")
    n_unknown = sum(col.unknown.values())
    if n_unknown:
        report.skip("unknown_msgid", n_unknown)
        report.notes.append("message ids not in dialect '" + dialect + "': "
                            + ", ".join(f"{i} ({c})" for i, c in col.unknown.most_common(8)))
    if col.bad_crc:
        report.skip("bad_crc", col.bad_crc)
    if col.bad_flags:
        report.skip("bad_incompat_flags", col.bad_flags)

    # source filter
    sources = dict(col.sources)
    meta: dict[str, Any] = {"dialect": dialect,
                            "sources": {f"{s}/{c}": k for (s, c), k in sorted(sources.items())}}
    heartbeats = col.messages.get(HEARTBEAT_ID)
    veh = vehicle_source(heartbeats)
    meta["vehicle_source"] = f"{veh[0]}/{veh[1]}" if veh else None
    # "auto" next to a given number: the autopilot of that system / on that component
    pick = veh
    if (system == "auto" and isinstance(component, int)) or (component == "auto" and isinstance(system, int)):
        pick = vehicle_source(heartbeats, system if isinstance(system, int) else None,
                              component if isinstance(component, int) else None)
    want_sys = (pick[0] if pick else "all") if system == "auto" else system
    want_comp = (pick[1] if pick else "all") if component == "auto" else component
    if "auto" in (system, component) and pick is None:
        report.notes.append("no autopilot HEARTBEAT from the requested source: 'auto' keeps every "
                            "source")
    meta["source_filter"] = {"system": want_sys, "component": want_comp}
    n_good = sum(sources.values())
    n_kept = sum(k for (s, c), k in sources.items()
                 if (not isinstance(want_sys, int) or s == want_sys)
                 and (not isinstance(want_comp, int) or c == want_comp))
    if n_good - n_kept:
        report.skip("other_source", n_good - n_kept)
        other = {k: v for k, v in meta["sources"].items()
                 if not _matches(k, want_sys, want_comp)}
        report.notes.append(f"kept source {want_sys}/{want_comp}; filtered out "
                            + ", ".join(f"{k} ({v} packets)" for k, v in other.items()))
    multi_source = not (isinstance(want_sys, int) and isinstance(want_comp, int))

    tables: dict[str, RawTable] = {}
    ids_kept = []
    msgids = sorted(col.messages)
    for k, msgid in enumerate(msgids):
        lay = dia.messages[msgid]
        tab = _table(lay, col.messages.pop(msgid), want_sys, want_comp, multi_source)
        if tab is None:
            continue  # only other sources sent this message
        ids_kept.append(msgid)
        tables[lay.name] = tab
        _add_instances(tables, lay, tab)
        if progress:
            progress(0.9 + 0.1 * (k + 1) / len(msgids))
    report.records_read = n_kept
    meta["units"] = {dia.messages[i].name: dia.messages[i].units for i in ids_kept
                     if dia.messages[i].units}
    meta["packets_total"] = col.packets
    return RawLog(path=path, format="tlog", tables=tables, clock="unix",
                  start_time_unix_s=col.t_min, report=report, metadata=meta)


def _matches(key: str, want_sys, want_comp) -> bool:
    s, c = (int(x) for x in key.split("/"))
    return ((not isinstance(want_sys, int) or s == want_sys)
            and (not isinstance(want_comp, int) or c == want_comp))


class TlogDecoder(Decoder):
    name = "tlog"
    extensions = (".tlog",)

    def sniff(self, path: Path, head: bytes) -> bool:
        """A plausible µs Unix timestamp followed by a MAVLink magic byte, twice in a row
        when the head is long enough."""
        if len(head) < 9 or head[8] not in (mb.MAGIC_V1, mb.MAGIC_V2):
            return False
        us = int.from_bytes(head[:8], "big")
        if not mb.MIN_TLOG_US <= us < mb.MAX_TLOG_US:
            return False
        L = mb._packet_len(head, 8, len(head))
        q = 8 + L
        if L and q + 9 <= len(head):
            return head[q + 8] in (mb.MAGIC_V1, mb.MAGIC_V2)
        return True

    def decode(self, path: Path, options: dict[str, Any] | None = None, progress=None) -> RawLog:
        opts = dict(options or {})
        unknown = set(opts) - _OPTIONS
        if unknown:
            raise ConfigError(f"{path}: unknown tlog option(s) {', '.join(sorted(unknown))} "
                              f"(known: {', '.join(sorted(_OPTIONS))})")
        return decode_tlog(path, dialect=opts.get("dialect", "ardupilotmega"),
                           system=opts.get("system", "auto"), component=opts.get("component", "auto"),
                           progress=progress)


DECODER = TlogDecoder()
