"""ArduPilot DataFlash logs (.bin) -> :class:`RawLog`, decoded in bulk with numpy.

A DataFlash log is a sequence of records ``0xA3 0x95 <type> <body>``; ``FMT`` records
(type 128) declare each type's name, body length, format characters and column names.
One Python pass finds where every record starts (and reads FMT records as they come,
since formats are declared in the stream); then each type's bodies are decoded in one
numpy structured-dtype view. Format characters, as ArduPilot's ``AP_Logger`` and
pymavlink's ``DFReader`` define them:

=====  ======================  =====  ===============================
b B    int8 / uint8            n N Z  char[4] / [16] / [64] -> str
h H    int16 / uint16          c C    int16 / uint16 × 0.01
i I    int32 / uint32          e E    int32 / uint32 × 0.01
q Q    int64 / uint64          L      int32 × 1e-7 (lat/lon, deg)
f d g  float32/64/16           M      uint8 flight mode (int)
a      int16[32] -> name[i]
=====  ======================  =====  ===============================

Scaled characters are divided exactly as DFReader divides (``v / (1/mult)``), so values
equal DFReader's field for field. ``FMTU``/``UNIT``/``MULT`` are read into
``metadata["units"]``/``["multipliers"]`` (not applied: they describe the stored
value, whose format-character scaling is already applied). Types with an instance
column (FMTU unit ``#``, e.g. ``BARO.I``) get a table per instance, ``NAME[i]``, in
addition to ``NAME``. ``t`` is ``TimeUS`` in seconds since boot (clock ``boot``);
records without ``TimeUS`` take the last ``TimeUS`` before them.

Damage: bytes that do not start a known record are skipped and counted; a record cut
off by the end of the file stops decoding with ``report.stopped_early`` and the
intact part is returned.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError, LogFormatError
from ..paths import open_input_file, read_input_file
from .mavlink_bulk import byte_rows, group_by
from .raw import Decoder, DecodeReport, RawLog, RawTable

HEAD = b"\xa3\x95"
FMT_TYPE = 0x80
FMT_LEN = 89  # 3 header + type, length, name[4], format[16], columns[64]

#: format char -> (numpy dtype, multiplier or None)
FORMAT_CHARS: dict[str, tuple[str, float | None]] = {
    "b": ("i1", None), "B": ("u1", None), "h": ("<i2", None), "H": ("<u2", None),
    "i": ("<i4", None), "I": ("<u4", None), "q": ("<i8", None), "Q": ("<u8", None),
    "f": ("<f4", None), "d": ("<f8", None), "g": ("<f2", None),
    "n": ("S4", None), "N": ("S16", None), "Z": ("S64", None),
    "c": ("<i2", 0.01), "C": ("<u2", 0.01), "e": ("<i4", 0.01), "E": ("<u4", 0.01),
    "L": ("<i4", 1.0e-7), "M": ("i1", None), "a": ("<i2", None),
}

_OPTIONS: set[str] = set()


class _Format:
    __slots__ = ("type", "name", "length", "format", "columns", "dtype", "error")

    def __init__(self, type_: int, name: str, length: int | None, fmt: str, columns: list[str]):
        self.type, self.name, self.length, self.format, self.columns = type_, name, length, fmt, columns
        self.error = ""
        self.dtype = None
        try:
            parts = []
            for ch, col in zip(fmt, columns):
                dt = FORMAT_CHARS[ch][0]
                parts.append((col, dt, (32,)) if ch == "a" else (col, dt))
            if len(fmt) != len(columns):
                raise ValueError(f"{len(fmt)} format chars for {len(columns)} columns")
            if not fmt:
                raise ValueError("no fields")
            if any(not c for c in columns) or len(set(columns)) != len(columns):
                raise ValueError("empty or repeated column names")
            dtype = np.dtype(parts)
            if length is not None and dtype.itemsize != length - 3:
                raise ValueError(f"format size {dtype.itemsize} != declared body {length - 3}")
            self.dtype = dtype
        except (KeyError, ValueError, TypeError) as exc:
            self.error = f"{name}: unusable FMT ({exc})"


def _text(b: bytes) -> str:
    """As DFReader: UTF-8, else ISO-8859-1, cut at the first NUL."""
    try:
        s = b.decode("utf-8")
    except UnicodeDecodeError:
        s = b.decode("ISO-8859-1")
    i = s.find("\0")
    return s if i < 0 else s[:i]


def _parse_fmt(body: bytes) -> _Format:
    type_, length = body[0], body[1]
    name = _text(body[2:6].rstrip(b"\0"))
    fmt = _text(body[6:22].rstrip(b"\0"))
    cols = _text(body[22:86].rstrip(b"\0"))
    columns = cols.split(",") if cols else []
    return _Format(type_, name, length, fmt, columns)


def _walk(buf: bytes, report: DecodeReport):
    """Record offsets and their format version, one pass (FMT read on the way)."""
    n = len(buf)
    lens = [0] * 256
    lens[FMT_TYPE] = FMT_LEN
    formats: list[_Format] = [_Format(FMT_TYPE, "FMT", FMT_LEN, "BBnNZ",
                                      ["Type", "Length", "Name", "Format", "Columns"])]
    current = [-1] * 256  # type -> index into formats
    current[FMT_TYPE] = 0
    offs: list[int] = []
    vers: list[int] = []
    off = 0
    garbage = resyncs = 0
    while off + 3 <= n:
        if buf[off] == 0xA3 and buf[off + 1] == 0x95:
            typ = buf[off + 2]
            L = lens[typ]
            if L:
                if off + L > n:
                    report.stopped_early = True
                    report.stopped_at_byte = off
                    report.stop_reason = (f"record {formats[current[typ]].name} at byte {off} is cut off "
                                          f"by the end of the file ({n - off} of {L} bytes); everything "
                                          "before it was decoded")
                    return offs, vers, formats, garbage, resyncs
                offs.append(off)
                vers.append(current[typ])
                if typ == FMT_TYPE:
                    f = _parse_fmt(buf[off + 3:off + L])
                    if f.length >= 3 and f.type != FMT_TYPE:
                        old = current[f.type]
                        if old < 0 or formats[old].format != f.format or formats[old].length != f.length \
                                or formats[old].columns != f.columns:
                            formats.append(f)
                            current[f.type] = len(formats) - 1
                        lens[f.type] = f.length
                off += L
                continue
        # not a known record: skip to the next header holding a known type
        resyncs += 1
        nxt = off + 1
        while True:
            nxt = buf.find(HEAD, nxt)
            if nxt < 0 or nxt + 3 > n or lens[buf[nxt + 2]]:
                break
            nxt += 1
        if nxt < 0 or nxt + 3 > n:
            # the tail holds no further record: a few bytes at the very end are normal
            garbage += n - off
            break
        garbage += nxt - off
        off = nxt
    if off < n:  # one or two bytes left: a record header cut off, or garbage
        if buf[off] == 0xA3 and (off + 1 == n or buf[off + 1] == 0x95):
            report.stopped_early = True
            report.stopped_at_byte = off
            report.stop_reason = (f"a record header at byte {off} is cut off by the end of the file "
                                  f"({n - off} of 3 bytes); everything before it was decoded")
        else:
            garbage += n - off
            resyncs += 1
    return offs, vers, formats, garbage, resyncs


def _bodies(arr: np.ndarray, offs: np.ndarray, size: int) -> np.ndarray:
    """(N, size) record bodies (after the 3-byte header), one gather."""
    return byte_rows(arr, offs + 3, size)


def _columns(rec: np.ndarray, f: _Format) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    for ch, col in zip(f.format, f.columns):
        v = rec[col]
        dt, mult = FORMAT_CHARS[ch]
        if ch in "nNZ":
            cache: dict[bytes, str] = {}
            o = np.empty(v.size, dtype=object)
            for i, b in enumerate(v.tolist()):
                s = cache.get(b)
                if s is None:
                    s = cache[b] = _text(b)
                o[i] = s
            out[col] = o
        elif ch == "a":
            for i in range(v.shape[1]):
                out[f"{col}[{i}]"] = v[:, i].astype(np.int16)
        elif mult is not None:
            # DFReader divides by 1/mult (more accurate than multiplying by mult)
            out[col] = v.astype(np.float64) / (1 / mult)
        elif v.dtype.kind == "f":
            out[col] = v.astype(np.float64)
        else:
            out[col] = v.astype(v.dtype.newbyteorder("="))
    return out


def decode_dataflash(path: str | Path, progress=None) -> RawLog:
    path = Path(path)
    buf = read_input_file(path, error=LogFormatError, what="log file")  # up to its size when opened; no FIFO or device
    report = DecodeReport()
    offs_l, vers_l, formats, garbage, resyncs = _walk(buf, report)
    if progress:
        progress(0.4)
    if garbage:
        report.skip("garbage_bytes", garbage)
        report.notes.append(f"{resyncs} resynchronisation(s) over {garbage} bytes that were not "
                            "DataFlash records")
    if not offs_l or len(offs_l) == vers_l.count(0):
        raise LogFormatError(f"{path}: no DataFlash data records found (not a .bin log, or damaged "
                             "beyond use)")
    arr = np.frombuffer(buf, dtype=np.uint8)
    offs = np.asarray(offs_l, dtype=np.int64)
    vers = np.asarray(vers_l, dtype=np.int64)

    decoded: dict[int, dict[str, np.ndarray]] = {}
    groups = list(group_by(vers))
    for k, (v, sel) in enumerate(groups):
        f = formats[v]
        if f.dtype is None:
            report.skip("bad_format", int(sel.size))
            report.notes.append(f.error)
            continue
        rec = _bodies(arr, offs[sel], f.dtype.itemsize).view(f.dtype).reshape(sel.size)
        decoded[v] = _columns(rec, f)
        if progress:
            progress(0.4 + 0.5 * (k + 1) / len(formats))
    return _build(path, "dataflash", report, formats, vers, decoded, progress)


def _build(path: Path, fmt_name: str, report: DecodeReport, formats: list[_Format], vers: np.ndarray,
           decoded: dict[int, dict[str, np.ndarray]], progress=None) -> RawLog:
    """Records decoded per format version -> tables (shared by the binary and text forms)."""
    # time of every record: its own TimeUS (or TimeMS in old logs), or the last one before it
    time_us = np.full(vers.size, np.nan)
    where = dict(group_by(vers))  # format version -> record indices (file order)
    for v, cols in decoded.items():
        sel = where[v]
        if "TimeUS" in cols and cols["TimeUS"].dtype.kind in "iuf":
            time_us[sel] = cols["TimeUS"].astype(np.float64)
        elif "TimeMS" in cols and cols["TimeMS"].dtype.kind in "iuf":
            time_us[sel] = cols["TimeMS"].astype(np.float64) * 1e3
    have = ~np.isnan(time_us)
    if have.any():
        idx = np.where(have, np.arange(vers.size), 0)
        np.maximum.accumulate(idx, out=idx)
        first = time_us[np.argmax(have)]
        time_us = np.where(have[idx], time_us[idx], first)
    else:
        time_us[:] = 0.0
        report.notes.append("no TimeUS/TimeMS column in any record: all times are 0")

    # units / multipliers (FMTU + UNIT + MULT) and instance columns
    units_by_id: dict[str, str] = {}
    mults_by_id: dict[str, float] = {}
    fmtu: dict[int, tuple[str, str]] = {}
    for v, cols in decoded.items():
        name = formats[v].name
        try:
            if name == "UNIT" and {"Id", "Label"} <= set(cols):
                units_by_id.update({chr(int(i)): str(lab) for i, lab in zip(cols["Id"], cols["Label"])})
            elif name == "MULT" and {"Id", "Mult"} <= set(cols):
                mults_by_id.update({chr(int(i)): float(m) for i, m in zip(cols["Id"], cols["Mult"])})
            elif name == "FMTU" and {"FmtType", "UnitIds", "MultIds"} <= set(cols):
                for t_, u, m in zip(cols["FmtType"].tolist(), cols["UnitIds"], cols["MultIds"]):
                    if isinstance(u, str) and isinstance(m, str):
                        fmtu[int(t_)] = (u, m)
        except (TypeError, ValueError, OverflowError):
            report.notes.append(f"{name}: unreadable unit records ignored")
    units: dict[str, dict[str, str]] = {}
    mults: dict[str, dict[str, float]] = {}

    tables: dict[str, RawTable] = {}
    per_name: dict[str, list[int]] = {}
    for v in decoded:
        per_name.setdefault(formats[v].name, []).append(v)
    for name, vs in per_name.items():
        if len(vs) > 1 and any(formats[x].columns != formats[vs[0]].columns for x in vs):
            report.notes.append(f"{name}: redefined with other columns; only the last definition kept")
            dropped = sum(int(where[x].size) for x in vs[:-1])
            report.skip("redefined_format", dropped)
            vs = vs[-1:]
        if len(vs) == 1:  # the usual case: one definition, already in file order
            sel = where[vs[0]]
            fields = dict(decoded[vs[0]])
        else:
            sel = np.concatenate([where[x] for x in vs])
            order = np.argsort(sel, kind="stable")
            sel = sel[order]
            fields = {c: np.concatenate([decoded[x][c] for x in vs])[order] for c in decoded[vs[0]]}
        f = formats[vs[-1]]
        tab = RawTable(name=name, t=time_us[sel] * 1e-6, fields=fields, schema_name=name,
                       encoding="dataflash")
        tables[name] = tab
        inst_col = None
        if f.type in fmtu:
            u, m = fmtu[f.type]
            units[name] = {c: units_by_id[ch] for c, ch in zip(f.columns, u) if ch in units_by_id}
            mults[name] = {c: mults_by_id[ch] for c, ch in zip(f.columns, m) if ch in mults_by_id}
            if "#" in u and u.index("#") < len(f.columns):
                inst_col = f.columns[u.index("#")]
        elif "I" in fields and f.format[f.columns.index("I")] in "bBhH":
            inst_col = "I"  # logs older than FMTU: ArduPilot's instance column is named I
        if inst_col and inst_col in fields and fields[inst_col].dtype.kind in "iu":
            vals = fields[inst_col]
            uniq = np.unique(vals).tolist()
            for iv in uniq:
                nm = f"{name}[{iv}]"
                if len(uniq) == 1:  # one instance: share the arrays, no copy
                    tables[nm] = RawTable(name=nm, t=tab.t, fields=dict(fields), schema_name=name,
                                          encoding="dataflash")
                    continue
                msk = vals == iv
                tables[nm] = RawTable(name=nm, t=tab.t[msk], fields={c: a[msk] for c, a in fields.items()},
                                      schema_name=name, encoding="dataflash")
    report.records_read = int(vers.size)
    counts: dict[str, int] = {}
    for v, idx in where.items():
        counts[formats[v].name] = counts.get(formats[v].name, 0) + int(idx.size)
    meta: dict[str, Any] = {"units": units, "multipliers": mults, "record_counts": counts,
                            "formats": {f.name: {"format": f.format, "columns": f.columns}
                                        for f in formats if f.dtype is not None}}
    if progress:
        progress(1.0)
    return RawLog(path=path, format=fmt_name, tables=tables, clock="boot",
                  start_time_unix_s=_gps_start_unix(tables), report=report, metadata=meta)


_TEXT_INT = set("bBhHiIqQM")
_TEXT_STR = set("nNZ")


def _text_column(vals: list[str], ch: str, report: DecodeReport, where: str) -> np.ndarray:
    """One column of a text log: numbers as DFReader_text converts them (int / float), text
    as given; unparsable values become NaN and are counted."""
    if ch in _TEXT_STR or ch == "a":
        return np.array(vals, dtype=object)
    try:
        f = np.array(vals, dtype=np.float64)
    except ValueError:
        f = np.empty(len(vals))
        bad = 0
        for i, v in enumerate(vals):
            try:
                f[i] = float(v)
            except ValueError:
                f[i] = np.nan
                bad += 1
        report.skip("bad_text_value", bad)
        report.notes.append(f"{where}: {bad} unparsable value(s) read as NaN")
    if ch in _TEXT_INT and np.isfinite(f).all() and np.all(f == np.round(f)) \
            and np.all(np.abs(f) < 2**63):
        return f.astype(np.int64)
    return f


def decode_dataflash_text(path: str | Path, progress=None) -> RawLog:
    """The text form of DataFlash logs (``.log``: ``NAME, v1, v2, ...`` lines, FMT lines
    first), as pymavlink's DFReader_text reads it; values are already scaled in text."""
    path = Path(path)
    text = read_input_file(path, error=LogFormatError, what="log file").decode("utf-8", errors="replace")
    report = DecodeReport()
    delim = ", " if "FMT, " in text[:4096] else ","
    formats: list[_Format] = [_Format(FMT_TYPE, "FMT", None, "BBnNZ",
                                      ["Type", "Length", "Name", "Format", "Columns"])]
    by_name: dict[str, int] = {"FMT": 0}
    rows: dict[int, list[list[str]]] = {0: []}
    order: list[int] = []
    for line in text.splitlines():
        el = line.rstrip().split(delim)
        if len(el) < 2:
            if el[0].strip():
                report.skip("bad_line", 1)
            continue
        v = by_name.get(el[0])
        if v is None:
            report.skip("unknown_type", 1)
            continue
        vals = el[1:]
        if v == 0:  # FMT: type, length, name, format, columns (which contain the delimiter)
            if len(vals) < 4:
                report.skip("short_line", 1)
                continue
            cols = ",".join(vals[4:]) if delim == "," else (vals[4] if len(vals) > 4 else "")
            vals = vals[:4] + [cols]
            try:
                f = _Format(int(vals[0]), vals[2], None, vals[3], cols.split(",") if cols else [])
            except ValueError:
                report.skip("bad_fmt_line", 1)
                continue
            if f.name != "FMT":
                by_name[f.name] = len(formats)
                rows[len(formats)] = []
                formats.append(f)
        f = formats[v]
        if len(vals) < len(f.format):
            report.skip("short_line", 1)
            continue
        rows[v].append(vals[:len(f.columns)])
        order.append(v)
    if not order or all(v == 0 for v in order):
        raise LogFormatError(f"{path}: no DataFlash data lines found (not a text .log, or damaged "
                             "beyond use)")
    if progress:
        progress(0.5)
    vers = np.asarray(order, dtype=np.int64)
    decoded: dict[int, dict[str, np.ndarray]] = {}
    for v, rs in rows.items():
        f = formats[v]
        if not rs:
            continue
        if f.dtype is None:
            report.skip("bad_format", len(rs))
            report.notes.append(f.error)
            vers = vers[vers != v]
            continue
        cols = list(zip(*rs))
        decoded[v] = {c: _text_column(list(col), ch, report, f"{f.name}.{c}")
                      for c, ch, col in zip(f.columns, f.format, cols)}
    raw = _build(path, "dataflash", report, formats, vers, decoded, progress)
    raw.metadata["form"] = "text"
    return raw


GPS_EPOCH_UNIX_S = 315_964_800  # 1980-01-06
GPS_LEAP_S = 18  # GPS - UTC since 2017


def _gps_start_unix(tables: dict[str, RawTable]) -> float | None:
    """Unix time at boot (t = 0), from the first GPS record with a fix (week, ms of week)."""
    g = tables.get("GPS[0]") or tables.get("GPS")
    if g is None or not {"GWk", "GMS", "Status"} <= set(g.fields):
        return None
    ok = (g.fields["Status"] >= 3) & (g.fields["GWk"] > 0)
    if not ok.any():
        return None
    i = int(np.argmax(ok))
    unix = (GPS_EPOCH_UNIX_S + float(g.fields["GWk"][i]) * 604800.0 + float(g.fields["GMS"][i]) * 1e-3
            - GPS_LEAP_S)
    return unix - float(g.t[i])


class DataFlashDecoder(Decoder):
    name = "dataflash"
    extensions = (".bin", ".log")

    def sniff(self, path: Path, head: bytes) -> bool:
        """Starts with an FMT record (``A3 95 80``, type 128, length 89), or is the text form
        (first line ``FMT, 128, 89, FMT, ...``)."""
        if len(head) >= 5 and head[:3] == b"\xa3\x95\x80" and head[4] == FMT_LEN:
            return True
        return head.lstrip(b"\xef\xbb\xbf \r\n").startswith((b"FMT, ", b"FMT,"))

    def decode(self, path: Path, options: dict[str, Any] | None = None, progress=None) -> RawLog:
        unknown = set(options or {}) - _OPTIONS
        if unknown:
            raise ConfigError(f"{path}: unknown dataflash option(s) {', '.join(sorted(unknown))} "
                              "(this decoder takes none)")
        fh, _ = open_input_file(path, error=LogFormatError, what="log file")
        with fh:
            head = fh.read(4096)
        if not head.startswith(HEAD) and self.sniff(path, head):
            return decode_dataflash_text(path, progress=progress)
        return decode_dataflash(path, progress=progress)


DECODER = DataFlashDecoder()
