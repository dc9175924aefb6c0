"""ROS bags -> :class:`RawLog`: ROS 1 ``.bag`` (format 2.0) and ROS 2 ``.db3`` (SQLite storage).

Messages are deserialized with the ``rosbags`` library (pure Python, no ROS install) from the
message definitions the bag carries (ROS 1 connection records; ROS 2 ``message_definitions``
table), or, for ROS 2 bags written before definitions were stored, from rosbags' built-in
ROS 2 types. They are flattened exactly like ROS 2 messages in MCAP files
(:mod:`.mcap_decoder`): table = topic, ``schema_name`` = the ROS 2 style type name
(``sensor_msgs/msg/Imu``; ROS 1 ``sensor_msgs/Imu`` is normalised by rosbags), fields =
flattened paths (``orientation.x``, ``header.stamp.sec``, ``header.stamp.nanosec``;
``uint8[]`` blobs only as ``NAME.len``). So the ROS presets and user mappings written for
MCAP work on bags unchanged (a ROS 1 header also has ``header.seq``).

Damage: a ROS 1 bag is read record by record from the start (rosbags' own reader needs the
index written at the end, which a truncated bag has lost): a truncated or corrupted bag
yields every message before the damage and the report says at which byte and why reading
stopped; a chunk that does not decompress is skipped and counted. A ROS 2 ``.db3`` is read
through rosbags' SQLite storage reader; a damaged database keeps the rows read before SQLite
reported the damage.

Options (``[decoder]`` / ``-O``): ``time`` (``"log_time"``: the bag's receive time, default;
``"header"``: the message's ``header.stamp``), ``max_array`` (default 64), ``topics``
(list: decode only these), ``max_fields`` (1024) and ``max_message_bytes`` (8 MiB): the MCAP
decoder's caps on hostile input, counted the same way (``message_fields_capped``,
``message_too_large``).
"""

from __future__ import annotations

import bz2
import contextlib
import struct
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError, LogFormatError
from ..paths import check_input_file, open_input_file
from .mcap_decoder import CAP_OPTIONS, _Flattener, _TableBuilder, check_cap_options, report_caps
from .raw import ChannelInfo, Decoder, DecodeReport, RawLog, RawTable

ROS1_MAGIC = b"#ROSBAG V2.0\n"
SQLITE_MAGIC = b"SQLite format 3\x00"

OP_MSG_DATA, OP_BAG_HEADER, OP_INDEX_DATA, OP_CHUNK, OP_CHUNK_INFO, OP_CONNECTION = 0x02, 0x03, 0x04, 0x05, 0x06, 0x07
#: a record header or a chunk larger than this is taken as a corrupted length
MAX_RECORD_BYTES = 256 << 20

DEFAULT_OPTIONS: dict[str, Any] = {"time": "log_time", "max_array": 64, "topics": None, **CAP_OPTIONS}


def _options(options: dict[str, Any] | None, path: Path, what: str) -> dict[str, Any]:
    opts = dict(DEFAULT_OPTIONS)
    for k, v in (options or {}).items():
        if k not in DEFAULT_OPTIONS:
            raise ConfigError(f"{path}: unknown {what} decoder option '{k}' (known: {', '.join(DEFAULT_OPTIONS)})")
        opts[k] = v
    if opts["time"] not in ("log_time", "header"):
        raise ConfigError(f"{path}: {what} decoder option time must be 'log_time' or 'header', got {opts['time']!r}")
    if isinstance(opts["max_array"], bool) or not isinstance(opts["max_array"], int) or opts["max_array"] < 0:
        raise ConfigError(f"{path}: {what} decoder option max_array must be a non-negative integer")
    check_cap_options(opts, path, what)
    if opts["topics"] is not None and (not isinstance(opts["topics"], list | tuple) or not all(
            isinstance(t, str) for t in opts["topics"])):
        raise ConfigError(f"{path}: {what} decoder option topics must be a list of topic names")
    return opts


class _Topic:
    """One connection's messages, collected then decoded."""

    def __init__(self, topic: str, msgtype: str, encoding: str):
        self.topic, self.msgtype, self.encoding = topic, msgtype, encoding
        self.times: list[int] = []  # every message's (for the channel list)
        self.kept_t: list[int] = []  # the messages kept for decoding (datas)
        self.datas: list[bytes] = []
        self.error = ""  # why its messages cannot be decoded (no type definition...)
        self.wanted = True
        self.count = 0


class _Collector:
    """Shared by both bag formats: deserialize, flatten, build tables and the channel list."""

    def __init__(self, path: Path, opts: dict[str, Any], report: DecodeReport, deserialize):
        self.path, self.opts, self.report = path, opts, report
        self.deserialize = deserialize  # (data, msgtype) -> message object
        self.flat = _Flattener(int(opts["max_array"]), int(opts["max_fields"]))
        self.topics = None if opts["topics"] is None else set(opts["topics"])
        self.max_message = int(opts["max_message_bytes"])
        self.too_large: dict[str, int] = {}

    def add(self, c: _Topic, t_ns: int, data) -> None:
        """One message of ``c``: counted and timed; kept for decoding unless its topic was not
        requested or it is larger than ``max_message_bytes`` (both counted, as in MCAP files)."""
        c.count += 1
        c.times.append(t_ns)
        if not c.wanted:
            self.report.skip("topic_not_requested")
        elif len(data) > self.max_message:
            self.report.skip("message_too_large")
            self.too_large[c.topic] = self.too_large.get(c.topic, 0) + 1
        else:
            c.kept_t.append(t_ns)
            c.datas.append(bytes(data))

    def result(self, fmt: str, conns: list[_Topic], metadata: dict[str, Any]) -> RawLog:
        rep = self.report
        tables: dict[str, RawTable] = {}
        channels = []
        for c in conns:
            tb = None
            n_err = 0
            if c.wanted and not c.error and c.datas:
                builder = _TableBuilder(c.topic, c.msgtype, c.encoding)
                rows, good_t = [], []
                for t, d in zip(c.kept_t, c.datas):
                    try:
                        r: dict[str, Any] = {}
                        self.flat.flatten(self.deserialize(d, c.msgtype), r)
                    except Exception:  # rosbags raises struct/index/serde errors on bad bytes
                        n_err += 1
                        continue
                    rows.append(r)
                    good_t.append(t)
                if n_err:
                    rep.skip("message_decode_error", n_err)
                    rep.notes.append(f"{c.topic}: {n_err} messages could not be decoded")
                if rows:
                    builder.add_rows(good_t, rows)
                    name = c.topic if c.topic not in tables else f"{c.topic}[{len(tables)}]"
                    tb = tables[name] = builder.build(1e-9, rep)
            elif c.error and c.datas:
                rep.skip("undecodable_type", len(c.datas))
                rep.notes.append(f"{c.topic}: {c.error}")
            why = c.error or ("" if c.wanted else "not requested (decoder option topics)")
            if n_err:
                why = (why + "; " if why else "") + f"{n_err} message(s) could not be decoded"
            t_all = np.asarray(c.times, dtype=np.int64).astype(np.float64) * 1e-9
            channels.append(ChannelInfo.from_times(c.topic, t_all, schema_name=c.msgtype, encoding=c.encoding,
                                                   count=c.count, decoded=len(tb) if tb is not None else 0,
                                                   error=why))
            c.datas, c.kept_t = [], []
        report_caps(rep, self.flat, self.too_large, self.max_message)
        if self.opts["time"] == "header":
            _header_times(tables, rep)
        firsts = [float(tb.t.min()) for tb in tables.values() if tb.t.size]
        clock = "unix" if firsts and min(firsts) > 1e9 else "relative"
        return RawLog(path=self.path, format=fmt, tables=tables, clock=clock, report=rep, metadata=metadata,
                      channels=channels)


def _header_times(tables: dict[str, RawTable], rep: DecodeReport) -> None:
    without = []
    for name, tb in tables.items():
        sec, ns = tb.fields.get("header.stamp.sec"), tb.fields.get("header.stamp.nanosec")
        if sec is None or ns is None or sec.dtype.kind != "f" or ns.dtype.kind != "f":
            without.append(name)
            continue
        tb.t = sec + ns * 1e-9
    if without:
        rep.notes.append(f"time = header: {len(without)} tables without header.stamp keep the bag's time "
                         f"(e.g. {', '.join(without[:3])})")


# -- ROS 1 --------------------------------------------------------------------------------------
def _fields(buf: bytes) -> dict[str, bytes]:
    """A ROS 1 record header: ``len name=value`` fields."""
    out, p, n = {}, 0, len(buf)
    while p < n:
        if p + 4 > n:
            raise ValueError("header field length runs past the header")
        (ln,) = struct.unpack_from("<I", buf, p)
        if p + 4 + ln > n:
            raise ValueError("header field runs past the header")
        name, sep, value = buf[p + 4:p + 4 + ln].partition(b"=")
        if not sep:
            raise ValueError("header field without '='")
        out[name.decode("ascii", errors="replace")] = value
        p += 4 + ln
    return out


class _Ros1Bag:
    """One pass over a ROS 1 bag, record by record."""

    def __init__(self, path: Path, opts: dict[str, Any], progress):
        from rosbags.typesys import Stores, get_typestore

        self.path, self.opts, self.progress = path, opts, progress
        self.report = DecodeReport()
        self.typestore = get_typestore(Stores.EMPTY)
        self.conns: dict[int, _Topic] = {}
        self.by_topic: dict[tuple[str, str], _Topic] = {}
        self.size = path.stat().st_size
        self.coll = _Collector(path, opts, self.report, self.typestore.deserialize_ros1)

    def _stop(self, pos: int, why: str) -> None:
        self.report.stopped_early = True
        self.report.stopped_at_byte = pos
        self.report.stop_reason = why

    def _connection(self, hdr: dict[str, bytes], data: bytes) -> None:
        (cid,) = struct.unpack("<I", hdr["conn"])
        if cid in self.conns:
            return
        f = _fields(data)
        topic = (f.get("topic") or hdr.get("topic") or b"").decode("utf-8", errors="replace")
        ros1_type = f.get("type", b"").decode("utf-8", errors="replace")
        msgdef = f.get("message_definition", b"").decode("utf-8", errors="replace")
        from rosbags.typesys import get_types_from_msg

        c = None
        msgtype = ros1_type
        error = ""
        try:
            types = get_types_from_msg(msgdef, ros1_type)
            msgtype = next(iter(types)) if types else ros1_type
            with contextlib.suppress(Exception):  # a type already registered (same name) is kept
                self.typestore.register(types)
            if msgtype not in self.typestore.fielddefs:
                error = f"message type {ros1_type}: definition conflicts with another connection's"
        except Exception as exc:  # rosbags raises TypesysError (and others) on bad definitions
            error = f"cannot parse the message definition of {ros1_type or 'an unnamed type'} ({str(exc)[:120]})"
        key = (topic, msgtype)
        c = self.by_topic.get(key)
        if c is None:
            c = self.by_topic[key] = _Topic(topic, msgtype, "ros1")
            c.error = error
            c.wanted = self.coll.topics is None or topic in self.coll.topics
        self.conns[cid] = c

    def _message(self, hdr: dict[str, bytes], data: bytes) -> None:
        self.report.records_read += 1
        try:
            (cid,) = struct.unpack("<I", hdr["conn"])
            sec, nsec = struct.unpack("<II", hdr["time"])
        except (KeyError, struct.error):
            self.report.skip("record_malformed")
            return
        c = self.conns.get(cid)
        if c is None:
            self.report.skip("message_unknown_connection")
            return
        self.coll.add(c, sec * 1_000_000_000 + nsec, data)

    def _records(self, buf: bytes, top: bool, base: int) -> int | None:
        """Records in ``buf``; returns the offset where damage stopped reading (None: all read)."""
        pos, n = 0, len(buf)
        while pos < n:
            if pos + 4 > n:
                return pos
            (hl,) = struct.unpack_from("<I", buf, pos)
            if hl > MAX_RECORD_BYTES or pos + 4 + hl + 4 > n:
                return pos
            try:
                hdr = _fields(buf[pos + 4:pos + 4 + hl])
            except ValueError:
                return pos
            (dl,) = struct.unpack_from("<I", buf, pos + 4 + hl)
            start = pos + 8 + hl
            if dl > MAX_RECORD_BYTES or start + dl > n:
                return pos
            self._record(hdr, buf[start:start + dl], base + pos)
            pos = start + dl
        return None

    def _record(self, hdr: dict[str, bytes], data: bytes, offset: int) -> None:
        op = hdr.get("op", b"\xff")[:1]
        op = op[0] if op else 0xFF
        try:
            if op == OP_MSG_DATA:
                self._message(hdr, data)
            elif op == OP_CONNECTION:
                self._connection(hdr, data)
            elif op == OP_CHUNK:
                self._chunk(hdr, data, offset)
        except (KeyError, ValueError, struct.error):
            self.report.skip("record_malformed")
            self.report.notes.append(f"malformed record (op {op:#04x}) at byte {offset} skipped")

    def _chunk(self, hdr: dict[str, bytes], data: bytes, offset: int) -> None:
        comp = hdr.get("compression", b"none").decode("ascii", errors="replace")
        (size,) = struct.unpack("<I", hdr["size"])
        try:
            if comp == "none":
                raw = data
            elif comp == "bz2":
                d = bz2.BZ2Decompressor()
                raw = d.decompress(data, max_length=size + 1)
            elif comp == "lz4":
                import lz4.frame

                raw = lz4.frame.LZ4FrameDecompressor().decompress(data, max_length=size + 1)
            else:
                self.report.skip(f"chunk_compression_unsupported:{comp}")
                return
        except Exception:  # OSError from bz2, RuntimeError from lz4: corrupted payload
            self.report.skip("chunk_decompress_failed")
            self.report.notes.append(f"chunk at byte {offset}: {comp} decompression failed, chunk skipped")
            return
        if len(raw) != size:
            self.report.skip("chunk_size_mismatch")
            self.report.notes.append(f"chunk at byte {offset}: {len(raw)} bytes instead of {size}, chunk skipped")
            return
        bad = self._records(raw, False, offset)
        if bad is not None:
            self.report.skip("chunk_malformed_tail")
            self.report.notes.append(f"chunk at byte {offset}: malformed record at chunk offset {bad}; "
                                     "the rest of the chunk skipped")

    def _partial_chunk(self, hdr: dict[str, bytes], data: bytes, offset: int) -> None:
        """The cut last chunk of a truncated bag: the complete records at its start are kept."""
        comp = hdr.get("compression", b"none").decode("ascii", errors="replace")
        try:
            if comp == "none":
                raw = data
            elif comp == "bz2":
                raw = bz2.BZ2Decompressor().decompress(data)
            elif comp == "lz4":
                import lz4.frame

                raw = lz4.frame.LZ4FrameDecompressor().decompress(data)
            else:
                return
        except Exception:  # the cut stream is not decodable at all: nothing more to keep
            return
        before = self.report.records_read
        self._records(raw, False, offset)
        kept = self.report.records_read - before
        if kept:
            self.report.notes.append(f"cut chunk at byte {offset}: {kept} complete message(s) before the cut kept")

    def run(self) -> RawLog:
        fh, self.size = open_input_file(self.path, error=LogFormatError, what="log file")  # read up to that size
        with fh:
            if fh.read(len(ROS1_MAGIC)) != ROS1_MAGIC:
                raise LogFormatError(f"{self.path}: not a ROS 1 bag (version 2.0 expected; bad magic)")
            pos = len(ROS1_MAGIC)
            last = 0
            while True:
                head = fh.read(4)
                if not head:
                    if pos == len(ROS1_MAGIC):
                        self._stop(pos, "file ends after the magic, before the bag header record (truncated)")
                    break
                if len(head) < 4:
                    self._stop(pos, "file ends inside a record header (truncated)")
                    break
                (hl,) = struct.unpack("<I", head)
                if hl > MAX_RECORD_BYTES or pos + 8 + hl > self.size:
                    self._stop(pos, f"record header of {hl} bytes runs past the end of the file "
                                    f"({self.size} bytes): truncated or corrupted")
                    break
                try:
                    hdr = _fields(fh.read(hl))
                except ValueError as exc:
                    self._stop(pos, f"corrupted record header ({exc})")
                    break
                (dl,) = struct.unpack("<I", fh.read(4))
                if dl > MAX_RECORD_BYTES or pos + 8 + hl + dl > self.size:
                    self._stop(pos, f"record of {dl} bytes runs past the end of the file ({self.size} bytes): "
                                    "truncated or corrupted")
                    if hdr.get("op", b"")[:1] == bytes([OP_CHUNK]) and dl <= MAX_RECORD_BYTES:
                        self._partial_chunk(hdr, fh.read(max(0, self.size - (pos + 8 + hl))), pos)
                    break
                op = hdr.get("op", b"")[:1]
                if op and op[0] == OP_INDEX_DATA:  # index records: not needed, skip without reading
                    fh.seek(dl, 1)
                else:
                    self._record(hdr, fh.read(dl), pos)
                pos += 8 + hl + dl
                if self.progress is not None and pos - last > (1 << 20):
                    last = pos
                    self.progress(min(1.0, pos / max(self.size, 1)))
        if self.progress is not None:
            self.progress(1.0)
        conns = list(self.by_topic.values())
        return self.coll.result("rosbag1", conns, {"rosbag": {"connections": len(self.conns)}})


class Ros1BagDecoder(Decoder):
    name = "rosbag1"
    extensions = (".bag",)
    default_options = DEFAULT_OPTIONS

    def sniff(self, path: Path, head: bytes) -> bool:
        return head.startswith(ROS1_MAGIC)

    def decode(self, path: Path, options: dict[str, Any] | None = None, progress=None) -> RawLog:
        path = Path(path)
        opts = _options(options, path, "ROS 1 bag")  # options first: a wrong option is named whatever the path
        path = check_input_file(path, error=LogFormatError, what="log file", allow_dir=True)
        if path.is_dir():
            raise LogFormatError(f"{path}: is a directory; a ROS 1 bag is one .bag file")
        try:
            return _Ros1Bag(path, opts, progress).run()
        except OSError as exc:
            raise LogFormatError(f"{path}: cannot read ({exc.strerror or exc})") from None


# -- ROS 2 (SQLite storage) ---------------------------------------------------------------------
def _db3_files(path: Path) -> list[Path]:
    """The storage files of a ROS 2 bag: the .db3 file given, or those of a bag folder (in the
    order metadata.yaml lists them when it is readable)."""
    if not path.is_dir():
        return [path]
    files = sorted(path.glob("*.db3"))
    meta = path / "metadata.yaml"
    if meta.is_file():
        with contextlib.suppress(Exception):
            from ruamel.yaml import YAML

            info = YAML(typ="safe").load(meta.read_text(encoding="utf-8"))["rosbag2_bagfile_information"]
            listed = [path / p for p in info.get("relative_file_paths", [])]
            if listed and all(p.suffix == ".db3" for p in listed):
                files = [p for p in listed if p.is_file()] or files
    return files


def _ros2_msgtypes(md, msgtype: str = "") -> dict[str, Any]:
    """Types from a topic's stored message definition (rosbag2 >= Iron), else {}."""
    from rosbags.interfaces import MessageDefinitionFormat
    from rosbags.typesys import get_types_from_idl, get_types_from_msg

    if md.format == MessageDefinitionFormat.MSG and md.data:
        return dict(get_types_from_msg(md.data, msgtype))
    if md.format == MessageDefinitionFormat.IDL and md.data:
        sep = "=" * 80 + "\n"
        types: dict[str, Any] = {}
        if md.data.startswith(f"{sep}IDL: "):
            for part in md.data.split(sep)[1:]:
                types.update(get_types_from_idl(part.split("\n", 1)[1]))
        else:
            types.update(get_types_from_idl(md.data))
        return types
    return {}


def _read_db3(path: Path, db: Path, coll: _Collector, typestore, builtin, conns: dict[tuple[str, str], _Topic],
              rep: DecodeReport) -> None:
    from rosbags.rosbag2.storage_sqlite3 import Sqlite3Reader

    reader = Sqlite3Reader(db)
    try:
        reader.open()
    except Exception as exc:  # ReaderError: not a bag database, or damaged (it counts every row on open)
        reason = str(exc).replace(str(db), "").strip(" :") or exc.__class__.__name__
        _read_db3_damaged(db, coll, typestore, builtin, conns, rep, reason)
        return
    try:
        mine = {conn.id: _topic(conn.topic, conn.msgtype, getattr(conn.ext, "serialization_format", "cdr"),
                                conn.msgdef, coll, typestore, builtin, conns) for conn in reader.connections}
        n_read = 0
        try:
            for conn, ts, data in reader.messages(reader.connections):
                n_read += 1
                coll.add(mine[conn.id], int(ts), data)
        except Exception as exc:  # apsw.CorruptError and friends: keep the rows read so far
            rep.stopped_early = True
            rep.stopped_at_byte = None
            rep.stop_reason = (f"{db.name}: SQLite reported damage after {n_read} messages "
                               f"({exc.__class__.__name__}: {str(exc)[:120]})")
        rep.records_read += n_read
    finally:
        with contextlib.suppress(Exception):
            reader.close()


def _topic(topic: str, msgtype: str, fmt: str, msgdef, coll: _Collector, typestore, builtin,
           conns: dict[tuple[str, str], _Topic]) -> _Topic:
    """The collector of one ROS 2 topic, its type registered from the bag's definition or
    rosbags' built-in ROS 2 types (or the reason it cannot be decoded)."""
    key = (topic, msgtype)
    c = conns.get(key)
    if c is not None:
        return c
    fmt = fmt or "cdr"
    c = conns[key] = _Topic(topic, msgtype, fmt)
    c.wanted = coll.topics is None or topic in coll.topics
    try:
        types = _ros2_msgtypes(msgdef, msgtype) if msgdef is not None else {}
    except Exception as exc:  # TypesysError on a definition rosbags cannot parse
        types = {}
        c.error = f"cannot parse the stored definition of {msgtype} ({str(exc)[:100]})"
    if not types and msgtype in builtin.fielddefs:  # the built-in type and every type it may nest
        types = {k: v for k, v in builtin.fielddefs.items() if k not in typestore.fielddefs}
    if types:
        with contextlib.suppress(Exception):  # already registered (another topic of the type)
            typestore.register(types)
    if not c.error and msgtype not in typestore.fielddefs:
        c.error = f"message type {msgtype}: no definition in the bag and not a standard ROS 2 type"
    if fmt != "cdr" and not c.error:
        c.error = f"serialization format '{fmt}' (only cdr is decoded)"
    return c


def _read_db3_damaged(db: Path, coll: _Collector, typestore, builtin, conns: dict[tuple[str, str], _Topic],
                      rep: DecodeReport, reason: str) -> None:
    """A .db3 rosbags cannot open (it counts every row first): its tables read row by row with
    SQLite itself, keeping every message before the damage."""
    import sqlite3

    with tempfile.TemporaryDirectory(prefix="mares-db3-") as tmp:
        fixed = _page_count_fixed(db, Path(tmp) / "bag.db3", rep)
        try:
            con = sqlite3.connect(f"file:{fixed}?mode=ro&immutable=1", uri=True)
            topics = con.execute("SELECT id, name, type, serialization_format FROM topics").fetchall()
        except sqlite3.Error as exc:
            raise LogFormatError(f"{db}: cannot open as a ROS 2 bag database ({reason[:120]}; "
                                 f"topics table: {str(exc)[:80]})") from None
        try:
            _read_rows(con, db, coll, typestore, builtin, conns, rep, reason, topics)
        finally:
            con.close()


def _page_count_fixed(db: Path, out: Path, rep: DecodeReport) -> Path:
    """A copy of a cut SQLite file whose header's page count says how many whole pages remain
    (SQLite refuses a file shorter than its header says, even to read its first table)."""
    with db.open("rb") as fh:
        head = fh.read(100)
    if len(head) < 100:
        return db
    (page,) = struct.unpack(">H", head[16:18])
    page = 65536 if page == 1 else page
    (declared,) = struct.unpack(">I", head[28:32])
    size = db.stat().st_size
    whole = size // page if page >= 512 else 0
    if not whole or declared <= whole:
        return db
    with db.open("rb") as src, out.open("wb") as dst:
        dst.write(src.read(whole * page))
    with out.open("r+b") as fh:
        fh.seek(28)
        fh.write(struct.pack(">I", whole))
    rep.notes.append(f"{db.name}: {size} bytes, {declared} pages of {page} declared: the file is cut after "
                     f"page {whole}; read through a copy that declares the pages present")
    return out


def _read_rows(con, db: Path, coll: _Collector, typestore, builtin, conns, rep: DecodeReport, reason: str,
               topics) -> None:
    import sqlite3

    from rosbags.interfaces import MessageDefinition, MessageDefinitionFormat
    defs: dict[str, Any] = {}
    with contextlib.suppress(sqlite3.Error):  # only in bags of rosbag2 >= Iron
        fmts = {"ros2msg": MessageDefinitionFormat.MSG, "ros2idl": MessageDefinitionFormat.IDL}
        for name, enc, text in con.execute(
                "SELECT topic_type, encoding, encoded_message_definition FROM message_definitions"):
            if enc in fmts:
                defs[name] = MessageDefinition(fmts[enc], text)
    mine = {tid: _topic(name, typ, fmt, defs.get(typ), coll, typestore, builtin, conns)
            for tid, name, typ, fmt in topics}
    n_read = 0
    try:
        for tid, ts, data in con.execute("SELECT topic_id, timestamp, data FROM messages"):
            c = mine.get(tid)
            n_read += 1
            if c is None:
                rep.skip("message_unknown_topic")
                continue
            coll.add(c, int(ts), data)
        why = f"rosbags could not open it ({reason[:100]}); read row by row, no damage found in the rows"
        rep.notes.append(f"{db.name}: {why}")
    except sqlite3.Error as exc:
        rep.stopped_early = True
        rep.stop_reason = (f"{db.name}: damaged SQLite database: {str(exc)[:100]} after {n_read} messages "
                           "(rows in file order)")
    rep.records_read += n_read


class Ros2BagDecoder(Decoder):
    name = "rosbag2"
    extensions = (".db3",)
    default_options = DEFAULT_OPTIONS

    def sniff(self, path: Path, head: bytes) -> bool:
        return head.startswith(SQLITE_MAGIC)

    def sniff_dir(self, path: Path) -> bool:
        return any(path.glob("*.db3"))

    def decode(self, path: Path, options: dict[str, Any] | None = None, progress=None) -> RawLog:
        from rosbags.typesys import Stores, get_typestore

        path = Path(path)
        opts = _options(options, path, "ROS 2 bag")  # options first: a wrong option is named whatever the path
        path = check_input_file(path, error=LogFormatError, what="log file", allow_dir=True)
        files = _db3_files(path)
        for db in files:  # a FIFO or device named *.db3 would block SQLite
            check_input_file(db, error=LogFormatError, what="ROS 2 .db3 file")
        if not files:
            mcaps = sorted(path.glob("*.mcap")) if path.is_dir() else []
            hint = f" (it has MCAP storage: give {mcaps[0]} itself)" if mcaps else ""
            raise LogFormatError(f"{path}: no .db3 file in this ROS 2 bag folder{hint}")
        rep = DecodeReport()
        typestore = get_typestore(Stores.EMPTY)
        builtin = get_typestore(Stores.LATEST)
        coll = _Collector(path, opts, rep, typestore.deserialize_cdr)
        conns: dict[tuple[str, str], _Topic] = {}
        for i, db in enumerate(files):
            _read_db3(path, db, coll, typestore, builtin, conns, rep)
            if progress is not None:
                progress((i + 1) / len(files))
            if rep.stopped_early:
                break
        return coll.result("rosbag2", list(conns.values()),
                           {"rosbag": {"storage_files": [str(f) for f in files]}})


DECODERS = [Ros1BagDecoder(), Ros2BagDecoder()]
DECODER = DECODERS[0]

__all__ = ["DECODER", "DECODERS", "Ros1BagDecoder", "Ros2BagDecoder"]
