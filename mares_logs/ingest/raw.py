"""Decoded-but-unmapped logs: what a *decoder* hands to a *mapping*.

A decoder knows bytes (MCAP records, MAVLink packets, DataFlash records) and nothing
about vehicles; it turns a file into named tables of columnar fields on the log's
clock. A mapping (:mod:`mares_logs.ingest.mapping`) knows vehicle meaning: that
``SCALED_PRESSURE2.press_abs`` is depth, that ``servo3_raw`` is the bow thruster.
This split (as pyulog separates the ULog parser from PX4 semantics) lets one mapping
engine serve every format.

Table names are topics (MCAP) or message types (MAVLink, DataFlash); a message type
with several instances gets one table per instance, named ``NAME[instance]``
(e.g. ``BARO[1]``). Field names are flattened paths: ``orientation.x``,
``position[2]``, ``header.stamp.sec``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

Clock = Literal["unix", "boot", "relative"]


@dataclass
class RawTable:
    """All records of one topic / message type (/ instance), as columns.

    ``t`` is seconds on the log's clock (float64, in file order: it may be
    non-monotonic; the frame assembler sorts and counts). Each field array has the
    same length as ``t``; numeric fields are float64 or int arrays, text fields are
    object arrays of ``str``.
    """

    name: str
    t: np.ndarray
    fields: dict[str, np.ndarray]
    schema_name: str = ""  # message type / schema (e.g. "sensor_msgs/msg/Imu", "ATTITUDE")
    encoding: str = ""  # "json", "cdr", "protobuf", "mavlink", "dataflash", ...

    def __len__(self) -> int:
        return int(self.t.size)

    def rate_hz(self) -> float | None:
        if self.t.size < 2:
            return None
        dt = float(np.median(np.diff(np.sort(self.t))))
        return 1.0 / dt if dt > 0 else None


@dataclass
class DecodeReport:
    """What the decoder could not read, counted (never silent)."""

    records_read: int = 0
    skipped: dict[str, int] = field(default_factory=dict)  # reason -> count (e.g. "bad_crc")
    stopped_early: bool = False  # the file ends in damage; everything before it was decoded
    stopped_at_byte: int | None = None
    stop_reason: str = ""
    notes: list[str] = field(default_factory=list)

    def skip(self, reason: str, n: int = 1) -> None:
        self.skipped[reason] = self.skipped.get(reason, 0) + n

    def to_dict(self) -> dict[str, Any]:
        return {"records_read": self.records_read, "skipped": dict(self.skipped),
                "stopped_early": self.stopped_early, "stopped_at_byte": self.stopped_at_byte,
                "stop_reason": self.stop_reason, "notes": list(self.notes)}


@dataclass
class ChannelInfo:
    """One channel of the file as the file declares it (an MCAP channel, a bag connection, a
    ULog subscription, a CSV file), decoded or not: what ``info`` lists for every channel.

    Times are on the log's clock (seconds, like :attr:`RawTable.t`); ``error`` says why
    messages were not decoded (unknown encoding, no message definition, decode failures)."""

    name: str
    schema_name: str = ""
    encoding: str = ""
    count: int = 0  # messages of this channel in the file (decoded or not)
    decoded: int = 0  # of which decoded into the channel's table
    t_first: float | None = None
    t_last: float | None = None
    rate_hz: float | None = None
    error: str = ""

    @classmethod
    def from_times(cls, name: str, t: np.ndarray, **kw: Any) -> ChannelInfo:
        """Count, first/last time and median rate from the channel's message times."""
        t = np.asarray(t, dtype=np.float64)
        fin = t[np.isfinite(t)]
        rate = None
        if fin.size >= 2:
            dt = float(np.median(np.diff(np.sort(fin))))
            rate = 1.0 / dt if dt > 0 else None
        kw.setdefault("count", int(t.size))
        return cls(name, t_first=float(fin.min()) if fin.size else None,
                   t_last=float(fin.max()) if fin.size else None, rate_hz=rate, **kw)

    @property
    def decodable(self) -> bool:
        return self.decoded > 0 or (self.count == 0 and not self.error)


@dataclass
class RawLog:
    """A decoded log: tables on one clock, plus what the decoder had to skip."""

    path: Path
    format: str  # "mcap", "tlog", "dataflash", ...
    tables: dict[str, RawTable]
    clock: Clock = "relative"
    start_time_unix_s: float | None = None  # when the clock is not unix but the log knows wall time
    report: DecodeReport = field(default_factory=DecodeReport)
    metadata: dict[str, Any] = field(default_factory=dict)  # e.g. MCAP metadata records, attachments
    #: every channel the file declares, decoded or not (empty: one channel per table)
    channels: list[ChannelInfo] = field(default_factory=list)

    def channel_list(self) -> list[ChannelInfo]:
        """:attr:`channels`, or one fully decoded channel per table when the decoder gave none."""
        if self.channels:
            return list(self.channels)
        return [ChannelInfo.from_times(t.name, t.t, schema_name=t.schema_name, encoding=t.encoding or self.format,
                                       decoded=len(t)) for t in self.tables.values()]

    def table(self, name: str) -> RawTable | None:
        return self.tables.get(name)

    def time_origin(self) -> float | None:
        """The clock value of the log's first record (``t_s = 0``); kept in ``metadata`` when
        the tables were cut to a time range, so cut and whole logs share one time axis."""
        if "time_origin" in self.metadata:
            return float(self.metadata["time_origin"])
        firsts = [float(np.nanmin(t.t)) for t in self.tables.values() if np.isfinite(t.t).any()]
        return min(firsts) if firsts else None


class Decoder:
    """A log-format decoder (bytes -> :class:`RawLog`). One instance per format, in
    :data:`mares_logs.ingest.registry.DECODER_MODULES` (each module exports ``DECODER``).

    ``options`` are format-specific (e.g. MAVLink ``system``/``component``/``dialect``);
    unknown options must raise :class:`~mares_logs.errors.ConfigError`. ``progress``
    is called with the fraction of the file read so far (0..1), for progress bars.
    """

    name: str = ""
    extensions: tuple[str, ...] = ()
    #: the options ``decode`` uses when none are given (lets ingest skip a second pass
    #: when a preset's ``[decoder]`` options are just the defaults)
    default_options: dict[str, Any] = {}

    def sniff(self, path: Path, head: bytes) -> bool:  # pragma: no cover - interface
        """True if the first bytes (``head``, up to 4096) look like this format."""
        raise NotImplementedError

    def sniff_dir(self, path: Path) -> bool:
        """True if the folder ``path`` is a log of this format (a ROS 2 bag folder, a folder of
        CSV files); formats that are single files say False."""
        return False

    def decode(self, path: Path, options: dict[str, Any] | None = None, progress=None) -> RawLog:
        raise NotImplementedError  # pragma: no cover - interface
