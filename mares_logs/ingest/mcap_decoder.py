"""MCAP decoder: JSON (jsonschema), ROS 2 (cdr) and protobuf messages -> :class:`RawLog`.

The file is streamed record by record (one chunk in memory at a time, never the whole
file). Record framing is read here rather than with ``mcap.reader`` for two reasons:

* damage: ``mcap.reader`` raises on the first bad byte and loses everything; here a
  truncated or corrupted file yields every message before the damage, and the report
  says at which byte and why it stopped. A chunk whose CRC or decompression fails but
  whose framing is intact is skipped and counted, and reading goes on after it.
* speed: messages are not turned into ``mcap.records.Message`` objects; a chunk's record
  framing, channel ids and times are read as arrays (:mod:`.mcap_records`: through the
  chunk's MessageIndex records when they describe it exactly, else one Python step per
  record); JSON payloads of one channel in one chunk are parsed with a single ``json.loads``
  of a JSON array.

Payload decoding goes through mcap's decoder factories: ``mcap_ros2.decoder.DecoderFactory``
(cdr + ros2msg), ``mcap_protobuf.decoder.DecoderFactory`` (protobuf) and
:class:`JsonDecoderFactory` (json) for per-message decoding. Decoded messages are
flattened into field paths (``orientation.x``, ``covariance[3]``, ``header.stamp.sec``).

Options (``[decoder]`` in a mapping, ``--decoder-option`` on the command line):

* ``time``: ``"log_time"`` (default), ``"publish_time"``: which MCAP timestamp is ``t``;
  or ``"header"``: the message's own ``header.stamp`` (ROS ``sec``/``nanosec``, also
  ``sec``/``nsec``), for tables that have one (the others keep log_time; noted).
* ``max_array``: arrays longer than this keep only their first ``max_array`` elements
  as columns (default 64; counted in the report's notes).
* ``topics``: list of topics to decode (default all); others are counted, not decoded.
* ``max_fields``: a message flattens into at most this many fields (default 1024); and a
  table keeps at most ``MAX_COLUMNS`` distinct fields. Both are counted when they bite.
* ``max_message_bytes``: a larger message is not decoded (default 8 MiB; counted as
  ``message_too_large``).

The last two bound memory on hostile input (issue 17): a 10 MB MCAP holding one nested-array
message of 6 M numbers took 2.6 GB as columns, and 50 messages of 20 000 distinct keys each
1.25 GB; a JSON text becomes Python objects up to ~20x its size, so parsing is also done in
batches of at most ``JSON_BATCH_BYTES``.
"""

from __future__ import annotations

import json
import struct
import zlib
from operator import itemgetter
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError, LogFormatError
from ..paths import open_input_file
from . import mcap_records
from .raw import ChannelInfo, Decoder, DecodeReport, RawLog, RawTable

MAGIC = b"\x89MCAP0\r\n"
MAGIC_CRLF_STRIPPED = b"\x89MCAP0\n"  # what a CRLF->LF text conversion leaves of the magic

OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06
OP_MESSAGE_INDEX, OP_ATTACHMENT, OP_METADATA, OP_DATA_END = 0x07, 0x09, 0x0C, 0x0F
KNOWN_OPS = frozenset(range(0x01, 0x10)) | frozenset(range(0x80, 0x100))  # spec + private records
_KNOWN_OPS_TABLE = np.array([op in KNOWN_OPS for op in range(256)])

_MSG_HEAD = struct.Struct("<HIQQ")
_REC_HEAD = struct.Struct("<BQ")
_U64 = struct.Struct("<Q")

#: caps on hostile input, shared with the ROS bag decoder (issue 17)
CAP_OPTIONS: dict[str, int] = {"max_fields": 1024, "max_message_bytes": 8 << 20}
DEFAULT_OPTIONS: dict[str, Any] = {"time": "log_time", "max_array": 64, "topics": None, **CAP_OPTIONS}
#: distinct fields one table may collect (messages of one channel that differ in their keys)
MAX_COLUMNS = 4096
#: JSON text parsed by one json.loads call (Python objects take up to ~20x the text)
JSON_BATCH_BYTES = 4 << 20


class JsonDecoderFactory:
    """mcap-style decoder factory for ``json`` messages (``mcap`` ships none)."""

    def decoder_for(self, message_encoding: str, schema) -> Any:
        if message_encoding != "json":
            return None
        return json.loads


def check_cap_options(opts: dict[str, Any], path: Path, what: str) -> None:
    """``max_fields`` and ``max_message_bytes`` must be positive integers."""
    for key in CAP_OPTIONS:
        if isinstance(opts[key], bool) or not isinstance(opts[key], int) or opts[key] < 1:
            raise ConfigError(f"{path}: {what} decoder option {key} must be a positive integer")


def report_caps(report: DecodeReport, flat: _Flattener, too_large: dict[str, int], max_message: int) -> None:
    """What the caps did, into the decode report: notes, and the counts of capped messages."""
    report.notes.extend(flat.notes())  # arrays cut at max_array, messages cut at max_fields
    if flat.capped:
        report.skip("message_fields_capped", flat.capped)
    for topic, n in too_large.items():
        report.notes.append(f"{topic}: {n} message(s) larger than {max_message} bytes not decoded "
                            "(decoder option max_message_bytes)")


def _factories() -> list[Any]:
    from mcap_protobuf.decoder import DecoderFactory as ProtobufFactory
    from mcap_ros2.decoder import DecoderFactory as Ros2Factory

    return [JsonDecoderFactory(), Ros2Factory(), ProtobufFactory()]


# -- flattening decoded messages into field paths ---------------------------------------
_DATACLASS_FIELDS: dict[type, tuple[str, ...]] = {}


class _FieldCap(Exception):
    """A message reached ``max_fields``: stop walking it (its first fields are kept)."""


class _Flattener:
    def __init__(self, max_array: int, max_fields: int = DEFAULT_OPTIONS["max_fields"]):
        self.max_array = max_array
        self.max_fields = max_fields
        self.truncated: set[str] = set()
        self.capped = 0  # messages that had more than max_fields fields

    def flatten(self, obj: Any, out: dict[str, Any], prefix: str = "") -> None:
        """Field paths of ``obj`` into ``out``; at most ``max_fields`` of them (the rest of a
        larger message is not walked, and the message is counted in ``capped``)."""
        try:
            self._walk(obj, out, prefix)
        except _FieldCap:
            self.capped += 1

    def notes(self) -> list[str]:
        """What the limits did, for the decode report."""
        out = []
        if self.truncated:
            out.append(f"arrays longer than {self.max_array} elements kept only their first "
                       f"{self.max_array}: {', '.join(sorted(self.truncated)[:10])}")
        if self.capped:
            out.append(f"{self.capped} message(s) with more than {self.max_fields} fields kept only their "
                       f"first {self.max_fields} (decoder option max_fields)")
        return out

    def _walk(self, obj: Any, out: dict[str, Any], prefix: str = "") -> None:
        if obj is None:
            return
        if isinstance(obj, bool | int | float | str):
            self._leaf(out, prefix or "value", obj)
        elif isinstance(obj, dict):
            for k, v in obj.items():
                self._walk(v, out, f"{prefix}.{k}" if prefix else str(k))
        elif isinstance(obj, np.ndarray) and obj.dtype == np.uint8 and obj.ndim == 1:
            self._leaf(out, f"{prefix}.len" if prefix else "len", int(obj.size))  # rosbags' uint8[]: a blob, as bytes
        elif isinstance(obj, list | tuple | np.ndarray):
            n = len(obj)
            if n > self.max_array:
                self.truncated.add(prefix)
                n = self.max_array
            for i in range(n):
                self._walk(obj[i], out, f"{prefix}[{i}]")
        elif isinstance(obj, bytes | bytearray | memoryview):
            self._leaf(out, f"{prefix}.len" if prefix else "len", len(obj))  # blobs (images) are not columns
        elif hasattr(obj, "DESCRIPTOR") and hasattr(obj, "ListFields"):  # protobuf message
            self._flatten_proto(obj, out, prefix)
        elif hasattr(obj, "__dataclass_fields__"):  # rosbags message (ROS 1 / ROS 2 bags)
            names = _DATACLASS_FIELDS.get(type(obj))
            if names is None:
                names = _DATACLASS_FIELDS[type(obj)] = tuple(
                    n for n in obj.__dataclass_fields__ if not n.startswith("__"))
            for name in names:
                self._walk(getattr(obj, name), out, f"{prefix}.{name}" if prefix else name)
        elif hasattr(obj, "__slots__"):  # mcap_ros2 dynamic message
            for name in obj.__slots__:
                self._walk(getattr(obj, name), out, f"{prefix}.{name}" if prefix else name)
        elif isinstance(obj, np.generic):
            self._leaf(out, prefix or "value", obj.item())
        else:
            self._leaf(out, prefix or "value", str(obj))

    def _leaf(self, out: dict[str, Any], key: str, value: Any) -> None:
        if len(out) >= self.max_fields:
            raise _FieldCap
        out[key] = value

    def _flatten_proto(self, msg: Any, out: dict[str, Any], prefix: str) -> None:
        for fd, value in msg.ListFields():
            path = f"{prefix}.{fd.name}" if prefix else fd.name
            is_repeated = getattr(fd, "is_repeated", None)
            repeated = is_repeated if is_repeated is not None else fd.label == fd.LABEL_REPEATED
            if fd.message_type is not None and fd.message_type.GetOptions().map_entry:
                for k, v in value.items():
                    self._walk(v, out, f"{path}.{k}")
            elif repeated:
                self._walk(list(value), out, path)
            else:
                self._walk(value, out, path)


class _TableBuilder:
    """Columns of one channel, grown message by message (None where a field is absent)."""

    def __init__(self, name: str, schema_name: str, encoding: str):
        self.name, self.schema_name, self.encoding = name, schema_name, encoding
        self.times: list[int] = []
        self.cols: dict[str, list[Any]] = {}
        self.n = 0
        self.dropped_columns = 0  # distinct fields beyond MAX_COLUMNS, not kept

    def _room(self) -> bool:
        """May one more column be added (at most MAX_COLUMNS per table)? Counted when not."""
        if len(self.cols) < MAX_COLUMNS:
            return True
        self.dropped_columns += 1
        return False

    def add_rows(self, times: list[int], rows: list[dict[str, Any]]) -> None:
        cols, n0, k = self.cols, self.n, len(rows)
        keys: dict[str, None] = {}  # insertion-ordered: columns keep the message's field order
        for r in rows:
            keys.update(dict.fromkeys(r))
        for key in keys:
            col = cols.get(key)
            if col is None:
                if not self._room():
                    continue
                col = cols[key] = [None] * n0
            col.extend([r.get(key) for r in rows])
        for key, col in cols.items():
            if key not in keys:
                col.extend([None] * k)
        self.times.extend(times)
        self.n = n0 + k

    def add_flat_columns(self, times: list[int], keys: tuple[str, ...], objs: list[dict]) -> None:
        """Fast path: every object is a flat dict with exactly ``keys``."""
        # KeyError before any change; one C-level pass: rows as tuples, transposed by zip
        rows = zip(*map(itemgetter(*keys), objs)) if len(keys) > 1 else [list(map(itemgetter(keys[0]), objs))]
        new = dict(zip(keys, rows))
        cols, n0 = self.cols, self.n
        for key, values in new.items():
            col = cols.get(key)
            if col is None:
                if not self._room():
                    continue
                col = cols[key] = [None] * n0
            col.extend(values)
        k = len(objs)
        for col in cols.values():
            if len(col) != n0 + k:
                col.extend([None] * k)
        self.times.extend(times)
        self.n = n0 + k

    def build(self, time_scale: float, report: DecodeReport | None = None) -> RawTable:
        t = np.asarray(self.times, dtype=np.int64).astype(np.float64) * time_scale
        fields = {}
        for k, v in self.cols.items():
            fields[k], bad = _to_array(v)
            if bad and report is not None:
                report.skip("non_numeric_value", bad)
                report.notes.append(f"{self.name}.{k}: {bad} non-numeric value(s) in a numeric field "
                                    "(text, true/false, too large, nested) dropped")
        if self.dropped_columns and report is not None:
            report.skip("fields_over_limit", self.dropped_columns)
            report.notes.append(f"{self.name}: more than {MAX_COLUMNS} distinct fields; further fields "
                                f"not kept ({self.dropped_columns} time(s))")
        return RawTable(self.name, t, fields, self.schema_name, self.encoding)


_NONE = type(None)


def _to_array(values: list[Any]) -> tuple[np.ndarray, int]:
    """A field's values as an array, and how many were dropped.

    Numbers -> float64 (NaN where absent). A field of only true/false -> 1.0/0.0. A field of
    mostly numbers with a few other values (text, true/false, integers too large for a
    float, lists or objects left by a malformed message) -> float64 with NaN for those, and
    their count: one bad message does not turn the field into text. Otherwise text."""
    types = set(map(type, values))
    if types <= {float, int, _NONE} or types <= {bool, _NONE}:
        try:
            return np.array(values, dtype=np.float64), 0  # None -> nan
        except (OverflowError, TypeError, ValueError):
            pass  # an integer beyond float range: value by value below
    if types <= {str, _NONE}:
        return np.array(values, dtype=object), 0
    n_num = sum(1 for v in values if type(v) in (int, float) or (isinstance(v, int | float)
                                                                 and not isinstance(v, bool)))
    n_other = sum(1 for v in values if v is not None) - n_num
    if n_num and n_num >= n_other:
        out = np.full(len(values), np.nan)
        bad = 0
        for i, v in enumerate(values):
            if v is None:
                continue
            if isinstance(v, int | float) and not isinstance(v, bool):
                try:
                    out[i] = float(v)
                    continue
                except OverflowError:
                    pass
            bad += 1
        return out, bad
    return np.array([None if v is None else str(v) for v in values], dtype=object), 0


def _read_str(buf: bytes, pos: int) -> tuple[str, int]:
    (n,) = struct.unpack_from("<I", buf, pos)
    end = pos + 4 + n
    if end > len(buf):
        raise ValueError("string runs past the record")
    return buf[pos + 4:end].decode("utf-8", errors="replace"), end


def _read_map(buf: bytes, pos: int) -> tuple[dict[str, str], int]:
    (n,) = struct.unpack_from("<I", buf, pos)
    end = pos + 4 + n
    if end > len(buf):
        raise ValueError("map runs past the record")
    out, p = {}, pos + 4
    while p < end:
        k, p = _read_str(buf, p)
        v, p = _read_str(buf, p)
        out[k] = v
    return out, end


#: a compressed chunk may declare at most this ratio of uncompressed to compressed bytes
#: (real MCAP chunks: < 50x; a 34 KB chunk that expands to 1.28 GB is a bomb), or
#: MIN_CHUNK_CAP bytes whatever its ratio; decompression never produces more than declared
MAX_CHUNK_RATIO = 1000
MIN_CHUNK_CAP = 1 << 20
#: and never more than this per chunk (writers use 1-4 MiB chunks; lz4 alone reaches ~250x)
MAX_CHUNK_BYTES = 128 << 20


def _read_at_most(reader, limit: int) -> bytes:
    parts, n = [], 0
    while n < limit:
        b = reader.read(limit - n)
        if not b:
            break
        parts.append(b)
        n += len(b)
    return b"".join(parts)


class _Schema:
    __slots__ = ("id", "name", "encoding", "data")

    def __init__(self, id: int, name: str, encoding: str, data: bytes):
        self.id, self.name, self.encoding, self.data = id, name, encoding, data


class _Channel:
    __slots__ = ("id", "topic", "encoding", "schema", "decode", "is_json", "table", "pending_t",
                 "pending_d", "pending_bytes", "flat_keys", "wanted", "count", "undecoded_t", "built")

    def __init__(self, id: int, topic: str, encoding: str, schema: _Schema | None):
        self.id, self.topic, self.encoding, self.schema = id, topic, encoding, schema
        self.decode = None
        self.is_json = encoding == "json"
        self.table: _TableBuilder | None = None
        self.pending_t: list[int] = []
        self.pending_d: list[bytes] = []
        self.pending_bytes = 0
        self.flat_keys: tuple[str, ...] | None = None
        self.wanted = True
        self.count = 0  # messages seen, decoded or not
        self.undecoded_t: list[int] = []  # times of the messages not decoded (for info's channel list)
        self.built: RawTable | None = None


class _McapStream:
    """One pass over an MCAP file."""

    def __init__(self, path: Path, options: dict[str, Any], progress):
        self.path = path
        self.opts = options
        self.progress = progress
        self.report = DecodeReport()
        self.schemas: dict[int, _Schema] = {}
        self.channels: dict[int, _Channel] = {}
        self.metadata: dict[str, Any] = {}
        self.flat = _Flattener(int(options["max_array"]), int(options["max_fields"]))
        self.max_message = int(options["max_message_bytes"])
        self.use_publish = options["time"] == "publish_time"
        topics = options["topics"]
        self.topics = None if topics is None else set(topics)
        self.factories = None
        self.decode_errors: dict[str, int] = {}
        self.too_large: dict[str, int] = {}
        self.size = 0  # set when the file is opened (run)
        self._zstd = None  # one zstd decompression context for the pass

    # -- record handling ----------------------------------------------------------------
    def _schema(self, body: bytes) -> None:
        (sid,) = struct.unpack_from("<H", body, 0)
        name, p = _read_str(body, 2)
        enc, p = _read_str(body, p)
        (n,) = struct.unpack_from("<I", body, p)
        if p + 4 + n > len(body):
            raise ValueError("schema data runs past the record")
        self.schemas[sid] = _Schema(sid, name, enc, body[p + 4:p + 4 + n])

    def _channel(self, body: bytes) -> None:
        cid, sid = struct.unpack_from("<HH", body, 0)
        topic, p = _read_str(body, 4)
        enc, p = _read_str(body, p)
        _read_map(body, p)
        if cid in self.channels:
            return
        ch = _Channel(cid, topic, enc, self.schemas.get(sid))
        ch.wanted = self.topics is None or topic in self.topics
        self.channels[cid] = ch

    def _metadata(self, body: bytes) -> None:
        name, p = _read_str(body, 0)
        md, _ = _read_map(body, p)
        self.metadata[name] = md

    def _decoder_for(self, ch: _Channel):
        if self.factories is None:
            self.factories = _factories()
        from mcap.records import Schema

        schema = None
        if ch.schema is not None:
            s = ch.schema
            schema = Schema(id=s.id, name=s.name, encoding=s.encoding, data=s.data)
        for f in self.factories:
            dec = f.decoder_for(ch.encoding, schema)
            if dec is not None:
                return dec
        return None

    def _table(self, ch: _Channel) -> _TableBuilder:
        if ch.table is None:
            ch.table = _TableBuilder(ch.topic, ch.schema.name if ch.schema else "", ch.encoding)
        return ch.table

    def _message(self, buf: bytes, start: int, end: int) -> None:
        cid, _seq, log_time, pub_time = _MSG_HEAD.unpack_from(buf, start)
        ch = self.channels.get(cid)
        if ch is None:
            self.report.skip("message_unknown_channel")
            return
        ch.count += 1
        if not ch.wanted:
            self.report.skip("topic_not_requested")
            ch.undecoded_t.append(pub_time if self.use_publish else log_time)
            return
        size = end - start - 22
        if size > self.max_message:
            self.report.skip("message_too_large")
            self.too_large[ch.topic] = self.too_large.get(ch.topic, 0) + 1
            ch.undecoded_t.append(pub_time if self.use_publish else log_time)
            return
        ch.pending_t.append(pub_time if self.use_publish else log_time)
        ch.pending_d.append(buf[start + 22:end])
        ch.pending_bytes += size
        if ch.pending_bytes > JSON_BATCH_BYTES:
            self._flush_channel(ch)

    def _flush(self) -> None:
        """Decode the messages collected since the last flush (one chunk's worth)."""
        for ch in self.channels.values():
            if ch.pending_d:
                self._flush_channel(ch)

    def _flush_channel(self, ch: _Channel) -> None:
        times, datas = ch.pending_t, ch.pending_d
        ch.pending_t, ch.pending_d, ch.pending_bytes = [], [], 0
        if ch.is_json:
            self._flush_json(ch, times, datas)
        else:
            self._flush_generic(ch, times, datas)

    def _flush_json(self, ch: _Channel, times: list[int], datas: list[bytes]) -> None:
        try:
            objs = json.loads(b"[" + b",".join(datas) + b"]")
        except (ValueError, UnicodeDecodeError, RecursionError):
            objs = None
        if objs is None or len(objs) != len(datas):  # a bad payload somewhere: one by one
            good_t, objs = [], []
            for t, d in zip(times, datas):
                try:
                    objs.append(json.loads(d))
                    good_t.append(t)
                except (ValueError, UnicodeDecodeError):
                    self._decode_error(ch, "invalid JSON")
                except RecursionError:
                    self._decode_error(ch, "JSON nested too deep")
            times = good_t
        if objs:
            self._json_objects(ch, times, objs)

    def _json_objects(self, ch: _Channel, times: list[int], objs: list[Any]) -> None:
        """Parsed JSON messages of one channel into its table (flat dicts by the fast path)."""
        table = self._table(ch)
        keys = ch.flat_keys
        if keys is None and isinstance(objs[0], dict) and len(objs[0]) <= self.flat.max_fields and all(
                isinstance(v, int | float | str | bool) for v in objs[0].values()):
            keys = ch.flat_keys = tuple(objs[0])
        if keys is not None:
            nk = len(keys)
            try:
                if set(map(type, objs)) == {dict} and set(map(len, objs)) == {nk}:  # C loops
                    table.add_flat_columns(times, keys, objs)
                    return
            except KeyError:
                pass
        rows, good = [], []
        flatten = self.flat.flatten
        for t, o in zip(times, objs):
            r: dict[str, Any] = {}
            try:
                flatten(o, r)
            except RecursionError:  # one absurdly nested message, not a reason to reject the log
                self._decode_error(ch, "JSON nested too deep")
                continue
            rows.append(r)
            good.append(t)
        if rows:
            table.add_rows(good, rows)

    def _flush_generic(self, ch: _Channel, times: list[int], datas: list[bytes]) -> None:
        if ch.decode is None:
            try:
                ch.decode = self._decoder_for(ch) or False
            except Exception as exc:  # schema text the factory cannot parse
                ch.decode = False
                self.report.notes.append(f"{ch.topic}: cannot build a decoder for schema "
                                         f"'{ch.schema.name if ch.schema else ''}' "
                                         f"({exc.__class__.__name__}: {str(exc)[:120]})")
            if ch.decode is False and ch.schema is not None and not any(
                    n.startswith(f"{ch.topic}:") for n in self.report.notes):
                self.report.notes.append(f"{ch.topic}: no decoder for message encoding "
                                         f"'{ch.encoding}' / schema encoding '{ch.schema.encoding}'")
        if ch.decode is False:
            self.report.skip(f"undecodable_encoding:{ch.encoding or 'none'}", len(datas))
            ch.undecoded_t.extend(times)
            return
        rows, good_t = [], []
        flatten, decode = self.flat.flatten, ch.decode
        for t, d in zip(times, datas):
            try:
                msg = decode(d)
                r: dict[str, Any] = {}
                flatten(msg, r)
            except Exception:  # a decoder may raise anything on bad bytes (struct, IndexError...)
                self._decode_error(ch, f"{ch.encoding} decode failed")
                continue
            rows.append(r)
            good_t.append(t)
        if rows:
            self._table(ch).add_rows(good_t, rows)

    def _decode_error(self, ch: _Channel, what: str) -> None:
        self.report.skip("message_decode_error")
        self.decode_errors[ch.topic] = self.decode_errors.get(ch.topic, 0) + 1

    def _records_in(self, buf: bytes, index: np.ndarray | None = None) -> None:
        """Records packed in ``buf`` (a decompressed chunk). Framing, channel ids and times of
        all its messages are read as arrays (:mod:`.mcap_records`; through the chunk's
        MessageIndex offsets when they describe it exactly); messages are then handed to their
        channels a channel at a time, in file order within each channel."""
        recs = None if index is None else mcap_records.walk_indexed(buf, _KNOWN_OPS_TABLE, index)
        if recs is None:
            recs = mcap_records.walk(buf, _KNOWN_OPS_TABLE)
        if not recs.intact:
            self.report.skip("chunk_malformed_tail")
        is_msg = recs.op == OP_MESSAGE
        n_msg = int(np.count_nonzero(is_msg))
        self.report.records_read += n_msg
        defined_at: dict[int, int] = {}  # channels first declared in this chunk: where
        for i in np.flatnonzero(~is_msg).tolist():
            o, ln, op = int(recs.offset[i]), int(recs.length[i]), int(recs.op[i])
            n_channels = len(self.channels)
            try:
                self._other(op, buf[o + 9:o + 9 + ln])
            except (struct.error, ValueError):
                self.report.skip("record_malformed")
            if len(self.channels) > n_channels:  # a Channel record adds at most one, the last key
                defined_at[next(reversed(self.channels))] = o
        if n_msg == 0:
            return
        offs, lens = recs.offset[is_msg], recs.length[is_msg]
        short = lens < mcap_records.MESSAGE_HEAD_BYTES
        if short.any():
            self.report.skip("record_malformed", int(np.count_nonzero(short)))
            offs, lens = offs[~short], lens[~short]
        cids, times = mcap_records.message_fields(buf, offs, self.use_publish)
        for cid in np.flatnonzero(np.bincount(cids)).tolist():  # channel ids present, ascending
            sel = cids == cid
            o, ln, t = offs[sel], lens[sel], times[sel]
            ch = self.channels.get(cid)
            if cid in defined_at:  # messages before their Channel record have no channel yet
                early = o < defined_at[cid]
                if early.any():
                    self.report.skip("message_unknown_channel", int(np.count_nonzero(early)))
                    o, ln, t = o[~early], ln[~early], t[~early]
            if ch is None:
                self.report.skip("message_unknown_channel", int(o.size))
                continue
            if o.size:
                self._messages(ch, buf, o, ln - mcap_records.MESSAGE_HEAD_BYTES, t)

    def _messages(self, ch: _Channel, buf: bytes, offs: np.ndarray, sizes: np.ndarray, t: np.ndarray) -> None:
        """Messages of one channel from one chunk (record offsets, payload sizes [byte], times
        [ns]) into its pending batch, as :meth:`_message` does one by one."""
        ch.count += int(offs.size)
        if not ch.wanted:
            self.report.skip("topic_not_requested", int(offs.size))
            ch.undecoded_t.extend(t.tolist())
            return
        big = sizes > self.max_message
        if big.any():
            k = int(np.count_nonzero(big))
            self.report.skip("message_too_large", k)
            self.too_large[ch.topic] = self.too_large.get(ch.topic, 0) + k
            ch.undecoded_t.extend(t[big].tolist())
            offs, sizes, t = offs[~big], sizes[~big], t[~big]
        starts = (offs + 9 + mcap_records.MESSAGE_HEAD_BYTES).tolist()
        sizes_l = sizes.tolist()
        t_l = t.tolist()
        cum = np.cumsum(sizes)  # bytes up to and including each message
        i, k = 0, len(starts)
        while i < k:  # batches of at most JSON_BATCH_BYTES (a message more if one alone is larger)
            before = int(cum[i - 1]) if i else 0
            j = max(i + 1, int(np.searchsorted(cum, before + JSON_BATCH_BYTES - ch.pending_bytes, side="right")))
            ch.pending_t.extend(t_l[i:j])
            ch.pending_d.extend([buf[s:s + z] for s, z in zip(starts[i:j], sizes_l[i:j])])
            ch.pending_bytes += int(cum[j - 1]) - before
            if j < k:
                self._flush_channel(ch)
            i = j

    def _other(self, op: int, body: bytes) -> None:
        if op == OP_SCHEMA:
            self._schema(body)
        elif op == OP_CHANNEL:
            self._channel(body)
        elif op == OP_METADATA:
            self._metadata(body)

    def _message_index(self, fh, pos: int) -> tuple[np.ndarray | None, int]:
        """The MessageIndex records right after a chunk (``fh`` at ``pos``, their start): the
        message offsets they list (None if there are none or one is malformed) and where they
        end. Anything else is left for the main loop (``fh`` is put back where it ends)."""
        parts, ok = [], True
        while True:
            hdr = fh.read(9)
            if len(hdr) == 9:
                op, ln = _REC_HEAD.unpack(hdr)
                if op == OP_MESSAGE_INDEX and pos + 9 + ln <= self.size:
                    body = fh.read(ln)
                    pos += 9 + ln
                    k = struct.unpack_from("<I", body, 2)[0] if len(body) >= 6 else -1
                    if k < 0 or k % 16 or 6 + k > len(body):
                        ok = False
                    else:
                        parts.append(np.frombuffer(body, dtype="<u8", count=k // 8, offset=6)[1::2])
                    continue
            fh.seek(pos)
            if not ok or not parts:
                return None, pos
            return np.concatenate(parts), pos

    def _chunk(self, body: bytes, offset: int, index: np.ndarray | None = None) -> None:
        try:
            _st, _et, usize, crc = struct.unpack_from("<QQQI", body, 0)
            comp, p = _read_str(body, 28)
            (clen,) = _U64.unpack_from(body, p)
            data = body[p + 8:p + 8 + clen]
            if len(data) != clen:
                raise ValueError("chunk records run past the chunk")
        except (struct.error, ValueError):
            self.report.skip("chunk_malformed")
            return
        if comp and (usize > max(MIN_CHUNK_CAP, MAX_CHUNK_RATIO * clen) or usize > MAX_CHUNK_BYTES):
            self.report.skip("chunk_too_large")  # a decompression bomb, or a corrupted size field
            self.report.notes.append(f"chunk at byte {offset}: declares {usize} bytes from {clen} compressed "
                                     f"(limits: {MAX_CHUNK_RATIO}x, {MAX_CHUNK_BYTES >> 20} MiB): skipped, "
                                     "not decompressed")
            return
        try:
            if comp == "":
                raw = data
            elif comp == "zstd":
                import zstandard

                # never more than the declared size: a frame header may claim gigabytes, and
                # decompress() would allocate them whatever max_output_size says
                if self._zstd is None:
                    self._zstd = zstandard.ZstdDecompressor()
                try:
                    declared = zstandard.frame_content_size(data)
                except zstandard.ZstdError:
                    declared = -1
                if 0 <= declared <= usize:  # the frame's own size is within the chunk's: one call
                    raw = self._zstd.decompress(data, max_output_size=usize)
                else:
                    raw = _read_at_most(self._zstd.stream_reader(data), usize + 1)
            elif comp == "lz4":
                import lz4.frame

                raw = lz4.frame.LZ4FrameDecompressor().decompress(data, max_length=usize + 1)
            else:
                self.report.skip(f"chunk_compression_unsupported:{comp}")
                return
        except Exception:  # zstandard.ZstdError, RuntimeError from lz4: corrupted payload
            self.report.skip("chunk_decompress_failed")
            self.report.notes.append(f"chunk at byte {offset}: {comp} decompression failed")
            return
        if len(raw) != usize or (crc != 0 and zlib.crc32(raw) != crc):
            self.report.skip("chunk_crc_mismatch")
            self.report.notes.append(f"chunk at byte {offset}: CRC mismatch, chunk skipped")
            return
        self._records_in(raw, index)
        self._flush()

    def _preload_summary(self, fh) -> None:
        """Schema and Channel records of the summary section (found through the Footer), so
        that messages in intact chunks keep their channel when the chunk that first declared it
        is damaged. A missing or damaged summary is ignored (the pass reads what is inline)."""
        tail = 1 + 8 + 20 + len(MAGIC)
        if self.size < len(MAGIC) + tail:
            return
        try:
            fh.seek(self.size - tail)
            t = fh.read(tail)
            op, ln, summary_start = struct.unpack_from("<BQQ", t, 0)
            if op != OP_FOOTER or ln != 20 or t[-len(MAGIC):] != MAGIC:
                return
            end = self.size - tail
            if not len(MAGIC) <= summary_start < end or end - summary_start > (256 << 20):
                return
            fh.seek(summary_start)
            buf = fh.read(end - summary_start)
        except (OSError, struct.error):
            return
        pos, found = 0, 0
        while pos + 9 <= len(buf):
            op, ln = _REC_HEAD.unpack_from(buf, pos)
            if pos + 9 + ln > len(buf):
                break
            if op in (OP_SCHEMA, OP_CHANNEL):
                try:
                    self._other(op, buf[pos + 9:pos + 9 + ln])
                    found += 1
                except (struct.error, ValueError):
                    pass
            pos += 9 + ln
        self.summary_records = found

    # -- the pass -------------------------------------------------------------------------
    def run(self) -> RawLog:
        rep = self.report
        # a regular file only (a FIFO would block), read up to its size at opening
        fh, self.size = open_input_file(self.path, error=LogFormatError, what="MCAP file")
        with fh:
            head = fh.read(8)
            if head == MAGIC:
                pos = 8
            elif head.startswith(MAGIC_CRLF_STRIPPED):
                pos = 7
                fh.seek(7)
                rep.notes.append("magic is '\\x89MCAP0\\n' instead of '\\x89MCAP0\\r\\n': the file was "
                                 "damaged by a CRLF->LF text conversion (e.g. a git eol rule); every "
                                 "CR LF pair inside it is damaged too")
            else:
                raise LogFormatError(f"{self.path}: not an MCAP file (bad magic {head!r})")
            self._preload_summary(fh)
            fh.seek(pos)
            last_report = 0
            clean_end = False
            while True:
                hdr = fh.read(9)
                if len(hdr) == 0:
                    self._stop(pos, "file ends without a Footer record (truncated)")
                    break
                if len(hdr) < 9:
                    self._stop(pos, "file ends inside a record header (truncated)")
                    break
                op, ln = _REC_HEAD.unpack(hdr)
                if op not in KNOWN_OPS or op == 0:
                    self._stop(pos, f"invalid record opcode 0x{op:02x} (corrupted)")
                    break
                if pos + 9 + ln > self.size:
                    self._stop(pos, f"record {op:#04x} of {ln} bytes runs past the end of the file "
                                    f"({self.size} bytes): truncated or corrupted")
                    break
                if op in (OP_DATA_END, OP_FOOTER):
                    clean_end = True
                    break
                if op == OP_ATTACHMENT:  # may be large: not needed, skip without reading
                    fh.seek(ln, 1)
                    rep.skip("attachment_not_read")
                else:
                    body = fh.read(ln)
                    if op == OP_CHUNK:
                        index, index_end = self._message_index(fh, pos + 9 + ln)
                        self._chunk(body, pos, index)
                        ln = index_end - pos - 9  # the MessageIndex records were read too
                    elif op == OP_MESSAGE:
                        rep.records_read += 1
                        try:
                            self._message(hdr + body, 9, 9 + ln)
                        except struct.error:
                            rep.skip("record_malformed")
                        if rep.records_read % 4096 == 0:
                            self._flush()
                    else:
                        try:
                            self._other(op, body)
                        except (struct.error, ValueError):  # framing intact: the next record is readable
                            rep.skip("record_malformed")
                            rep.notes.append(f"malformed record {op:#04x} at byte {pos} skipped")
                pos += 9 + ln
                if self.progress is not None and pos - last_report > (1 << 20):
                    last_report = pos
                    self.progress(min(1.0, pos / max(self.size, 1)))
            self._flush()
        if self.progress is not None:
            self.progress(1.0)
        if not clean_end and not rep.stopped_early:  # pragma: no cover - loop always sets one
            self._stop(pos, "file ends early")
        for topic, n in self.decode_errors.items():
            rep.notes.append(f"{topic}: {n} messages could not be decoded")
        report_caps(rep, self.flat, self.too_large, self.max_message)
        return self._result()

    def _header_times(self, tables: dict[str, RawTable]) -> None:
        """Replace log_time by header.stamp where a table has one."""
        without = []
        for name, tb in tables.items():
            sec = tb.fields.get("header.stamp.sec")
            ns = tb.fields.get("header.stamp.nanosec", tb.fields.get("header.stamp.nsec"))
            if sec is None or ns is None or sec.dtype.kind != "f" or ns.dtype.kind != "f":
                without.append(name)
                continue
            tb.t = sec + ns * 1e-9
        if without:
            self.report.notes.append(f"time = header: {len(without)} tables without header.stamp keep "
                                     f"log_time (e.g. {', '.join(without[:3])})")

    def _stop(self, pos: int, why: str) -> None:
        self.report.stopped_early = True
        self.report.stopped_at_byte = pos
        self.report.stop_reason = why

    def _result(self) -> RawLog:
        tables: dict[str, RawTable] = {}
        channel_info = {}
        for ch in self.channels.values():
            channel_info[ch.topic] = {"schema": ch.schema.name if ch.schema else "",
                                      "encoding": ch.encoding,
                                      "schema_encoding": ch.schema.encoding if ch.schema else ""}
            if ch.table is None or ch.table.n == 0:
                continue
            name = ch.topic
            if name in tables:  # the same topic on two channels (different schemas)
                name = f"{ch.topic}[{ch.id}]"
            tables[name] = ch.built = ch.table.build(1e-9, self.report)
        if self.opts["time"] == "header":
            self._header_times(tables)
        firsts = [float(tb.t.min()) for tb in tables.values() if tb.t.size]
        # MCAP timestamps are nanoseconds; Unix time when they are past 2001-09-09 (1e9 s)
        clock = "unix" if firsts and min(firsts) > 1e9 else "relative"
        return RawLog(path=self.path, format="mcap", tables=tables, clock=clock, report=self.report,
                      metadata={"mcap_metadata": self.metadata, "channels": channel_info},
                      channels=self._channel_list())

    def _channel_list(self) -> list[ChannelInfo]:
        """Every channel, decoded or not, with its count and times (issue 20: a channel whose
        encoding has no decoder is listed, not only counted as skipped)."""
        out = []
        for ch in self.channels.values():
            tb = ch.built
            decoded_t = tb.t if tb is not None else np.empty(0)
            t = np.concatenate([decoded_t, np.asarray(ch.undecoded_t, dtype=np.int64).astype(np.float64) * 1e-9])
            why = ""
            if not ch.wanted:
                why = "not requested (decoder option topics)"
            elif ch.decode is False:
                why = next((n.split(": ", 1)[1] for n in self.report.notes if n.startswith(f"{ch.topic}: ")),
                           f"no decoder for message encoding '{ch.encoding}'")
            n_err = self.decode_errors.get(ch.topic, 0)
            if n_err:
                why = (why + "; " if why else "") + f"{n_err} message(s) could not be decoded"
            out.append(ChannelInfo.from_times(
                ch.topic, t, schema_name=ch.schema.name if ch.schema else "", encoding=ch.encoding,
                count=ch.count, decoded=len(tb) if tb is not None else 0, error=why))
        return out


def _options(options: dict[str, Any] | None, path: Path) -> dict[str, Any]:
    opts = dict(DEFAULT_OPTIONS)
    for k, v in (options or {}).items():
        if k not in DEFAULT_OPTIONS:
            raise ConfigError(f"{path}: unknown MCAP decoder option '{k}' (known: "
                              f"{', '.join(DEFAULT_OPTIONS)})")
        opts[k] = v
    if opts["time"] not in ("log_time", "publish_time", "header"):
        raise ConfigError(f"{path}: MCAP decoder option time must be 'log_time', 'publish_time' or "
                          "'header', "
                          f"got {opts['time']!r}")
    if isinstance(opts["max_array"], bool) or not isinstance(opts["max_array"], int) \
            or opts["max_array"] < 0:
        raise ConfigError(f"{path}: MCAP decoder option max_array must be a non-negative integer")
    check_cap_options(opts, path, "MCAP")
    if opts["topics"] is not None and (not isinstance(opts["topics"], list | tuple) or not all(
            isinstance(t, str) for t in opts["topics"])):
        raise ConfigError(f"{path}: MCAP decoder option topics must be a list of topic names")
    return opts


class McapDecoder(Decoder):
    name = "mcap"
    extensions = (".mcap",)
    default_options = DEFAULT_OPTIONS

    def sniff(self, path: Path, head: bytes) -> bool:
        return head.startswith(MAGIC) or head.startswith(MAGIC_CRLF_STRIPPED)

    def decode(self, path: Path, options: dict[str, Any] | None = None, progress=None) -> RawLog:
        path = Path(path)
        opts = _options(options, path)
        try:
            return _McapStream(path, opts, progress).run()
        except OSError as exc:
            raise LogFormatError(f"{path}: cannot read ({exc.strerror or exc})") from None
        except MemoryError:
            raise LogFormatError(f"{path}: a record is too large to read (corrupted length?)") from None


DECODER = McapDecoder()

__all__ = ["DECODER", "JsonDecoderFactory", "McapDecoder"]
