"""PX4 ULog (``.ulg``) -> :class:`RawLog`, parsed with ``pyulog``.

* Each logged topic instance is a table: ``vehicle_attitude``; a topic logged with several
  instances (``multi_id``) gives one table per instance, ``NAME[i]`` (``actuator_outputs[0]``,
  ``actuator_outputs[1]``), kept apart. ``schema_name`` is the topic name, so a mapping's
  ``source_schema = "actuator_outputs"`` takes the largest instance.
* ``t`` is the message's ``timestamp`` (µs since boot, in seconds: clock ``boot``). Fields are
  pyulog's names (``q[0]``, ``xyz[1]``, ``output[3]``); ``timestamp`` itself is ``t``.
* Logged text messages (``L`` / tagged ``C`` records) become the table ``logged_messages``
  (fields ``message``, ``level`` as text ``ERROR``/``WARNING``/``INFO``..., ``log_level``
  number, ``tag``) for a mapping's ``[[event]]``; the parameters (initial values and every
  change with its time) and the info records (``sys_name``, ``ver_sw``...) go into the
  log's metadata (``parameters``, ``ulog_info``).
* Damage: pyulog keeps what it can parse; a file cut inside a message is detected here (the
  read that came back short) and reported with its byte offset; corruption pyulog skipped
  over and logger dropouts are counted.

Options: ``topics`` (list: read only these topics; pyulog's message filter).
"""

from __future__ import annotations

import contextlib
import io
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError, LogFormatError
from ..paths import open_input_file
from .raw import ChannelInfo, Decoder, DecodeReport, RawLog, RawTable

MAGIC = b"ULog\x01\x12\x35"
LEVELS = {0: "EMERGENCY", 1: "ALERT", 2: "CRITICAL", 3: "ERROR", 4: "WARNING", 5: "NOTICE", 6: "INFO", 7: "DEBUG"}
DEFAULT_OPTIONS: dict[str, Any] = {"topics": None}
EVENTS_TABLE = "logged_messages"


class _Tracked(io.RawIOBase):
    """The file, remembering where a read first came back shorter than asked (a cut file)."""

    def __init__(self, fh, size: int):
        self.fh, self.size = fh, size
        self.short_at: int | None = None

    def read(self, n: int = -1) -> bytes:
        pos = self.fh.tell()
        left = max(0, self.size - pos)  # never past the size at opening (a file still growing)
        b = self.fh.read(left if n is None or n < 0 else min(n, left))
        if n is not None and n > 0 and 0 < len(b) < n and self.short_at is None:
            self.short_at = pos
        return b

    def readable(self) -> bool:
        return True

    def seekable(self) -> bool:
        return True

    def seek(self, off: int, whence: int = 0) -> int:
        return self.fh.seek(off, whence)

    def tell(self) -> int:
        return self.fh.tell()

    def close(self) -> None:  # pyulog closes its handle; the caller's `with` closes the file
        pass


def _jsonable(v: Any) -> Any:
    if isinstance(v, bytes):
        return v.decode("utf-8", errors="replace")
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, list | tuple):
        return [_jsonable(x) for x in v]
    return v


def _options(options: dict[str, Any] | None, path: Path) -> dict[str, Any]:
    opts = dict(DEFAULT_OPTIONS)
    for k, v in (options or {}).items():
        if k not in DEFAULT_OPTIONS:
            raise ConfigError(f"{path}: unknown ULog decoder option '{k}' (known: {', '.join(DEFAULT_OPTIONS)})")
        opts[k] = v
    if opts["topics"] is not None and (not isinstance(opts["topics"], list | tuple) or not all(
            isinstance(t, str) for t in opts["topics"])):
        raise ConfigError(f"{path}: ULog decoder option topics must be a list of topic names")
    return opts


def _parameters(ulog) -> dict[str, Any]:
    """Initial parameter values and every change during the log, in the shape the ArduSub step
    gives (README, ``info --params``): ``t`` on the log's clock (seconds since boot)."""
    values = {str(k): float(v) for k, v in ulog.initial_parameters.items()}
    current = dict(values)
    changes = []
    for ts, name, value in ulog.changed_parameters:
        name, new = str(name), float(value)
        old = current.get(name)
        if old is not None and old == new:
            continue  # PX4 logs the whole set again at arming: only real changes are changes
        changes.append({"t": float(ts) * 1e-6, "name": name, "old": old if old is not None else float("nan"),
                        "new": new})
        current[name] = new
    return {"source": "ULog parameters", "count": len(values), "values": values, "changes": changes}


def _events_table(ulog) -> RawTable | None:
    rows = [(m.timestamp, m.log_level, m.message, "") for m in ulog.logged_messages]
    for tag, msgs in (ulog.logged_messages_tagged or {}).items():
        rows += [(m.timestamp, m.log_level, m.message, str(tag)) for m in msgs]
    if not rows:
        return None
    rows.sort(key=lambda r: r[0])
    t = np.array([r[0] for r in rows], dtype=np.float64) * 1e-6
    level = np.array([float(r[1] & 0x7) for r in rows])
    return RawTable(EVENTS_TABLE, t, {
        "message": np.array([str(r[2]) for r in rows], dtype=object),
        "level": np.array([LEVELS.get(int(v), "OTHER") for v in level], dtype=object),
        "log_level": level,
        "tag": np.array([r[3] for r in rows], dtype=object),
    }, schema_name=EVENTS_TABLE, encoding="ulog")


class UlogDecoder(Decoder):
    name = "ulog"
    extensions = (".ulg", ".ulog")
    default_options = DEFAULT_OPTIONS

    def sniff(self, path: Path, head: bytes) -> bool:
        return head.startswith(MAGIC)

    def decode(self, path: Path, options: dict[str, Any] | None = None, progress=None) -> RawLog:
        from pyulog import ULog
        from pyulog.core import ULogException

        path = Path(path)
        opts = _options(options, path)
        fh, size = open_input_file(path, error=LogFormatError, what="log file")  # no FIFO or device
        rep = DecodeReport()
        printed = io.StringIO()
        try:
            with fh, contextlib.redirect_stdout(printed):
                tracked = _Tracked(fh, size)
                ulog = ULog(tracked, message_name_filter_list=list(opts["topics"]) if opts["topics"] else None)
        except ULogException as exc:
            raise LogFormatError(f"{path}: not a readable ULog file ({exc})") from None
        except OSError as exc:
            raise LogFormatError(f"{path}: cannot read ({exc.strerror or exc})") from None
        if progress is not None:
            progress(1.0)
        if tracked.short_at is not None:
            rep.stopped_early = True
            rep.stopped_at_byte = tracked.short_at
            rep.stop_reason = f"file ends inside a message at byte {tracked.short_at} of {size} (truncated)"
        if ulog.file_corruption:
            rep.skip("corrupt_data_skipped")
            rep.notes.append("pyulog found corrupted data and skipped to the next sync marker (bytes lost)")
        for line in printed.getvalue().splitlines():
            if line.strip():
                rep.notes.append(f"pyulog: {line.strip()[:160]}")
        if ulog.dropouts:
            rep.skip("logger_dropout", len(ulog.dropouts))
            rep.notes.append(f"{len(ulog.dropouts)} logger dropout(s), {sum(d.duration for d in ulog.dropouts)} ms "
                             "of data not written by PX4's logger")
        instances: dict[str, int] = {}
        for d in ulog.data_list:
            instances[d.name] = instances.get(d.name, 0) + 1
        tables: dict[str, RawTable] = {}
        channels = []
        for d in sorted(ulog.data_list, key=lambda d: (d.name, d.multi_id)):
            name = d.name if instances[d.name] == 1 and d.multi_id == 0 else f"{d.name}[{d.multi_id}]"
            t = d.data["timestamp"].astype(np.float64) * 1e-6
            fields = {k: v.astype(np.float64) for k, v in d.data.items() if k != "timestamp"}
            rep.records_read += int(t.size)
            tables[name] = RawTable(name, t, fields, schema_name=d.name, encoding="ulog")
            channels.append(ChannelInfo.from_times(name, t, schema_name=d.name, encoding="ulog", decoded=int(t.size)))
        ev = _events_table(ulog)
        if ev is not None:
            tables[EVENTS_TABLE] = ev
            rep.records_read += len(ev)
            channels.append(ChannelInfo.from_times(EVENTS_TABLE, ev.t, schema_name=EVENTS_TABLE, encoding="ulog",
                                                   decoded=len(ev)))
        subscribed = {s.message_name for s in getattr(ulog, "_subscriptions", {}).values()}
        for name in sorted(subscribed - set(instances)):  # subscribed, never written
            channels.append(ChannelInfo(name, schema_name=name, encoding="ulog"))
        info = {str(k): _jsonable(v) for k, v in ulog.msg_info_dict.items()}
        metadata = {"ulog_info": info, "parameters": _parameters(ulog),
                    "ulog_start_timestamp_us": int(ulog.start_timestamp)}
        return RawLog(path=path, format="ulog", tables=tables, clock="boot", report=rep, metadata=metadata,
                      channels=channels)


DECODER = UlogDecoder()
DECODERS = [DECODER]

__all__ = ["DECODER", "DECODERS", "UlogDecoder"]
