"""Ingest entry points a notebook or a command calls: log file -> standard frame.

* :func:`open_log`: decode + map + assemble, with the reports of every step.
* :func:`load_input`: a log *or* a saved frame (``.parquet``) -> :class:`Frame`; every
  later command (fdi, simulate, report...) reads its input through it.
* :func:`describe_log`: what ``mares-analyze info`` prints: tables, rates, gaps, what maps
  to which column, what stayed unmapped, what was dropped.
"""

from __future__ import annotations

import contextlib
import gc
import io
import re
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError, LogFormatError, MaresError, MissingChannelError
from ..frame import REQUIRED, Frame, FrameMeta, FrameTable, assemble_table, load_frame, validate
from ..frame.assemble import drop_time_outliers, time_outliers
from . import registry
from .mapping import Mapping, MappingReport, apply_mapping, load_mapping, presets, select_preset
from .raw import DecodeReport, RawLog

FRAME_SUFFIXES = (".parquet", ".pq")


@dataclass
class IngestResult:
    """What :func:`open_log` made of a log: the validated frame's columns (``table``; the
    pandas :class:`Frame` is ``frame``, built on first use), and how it was decoded and mapped."""

    table: FrameTable
    raw_report: DecodeReport
    mapping_report: MappingReport
    preset_name: str
    format: str
    notes: list[str] = field(default_factory=list)  # how the format and mapping were chosen
    _frame: Frame | None = field(default=None, repr=False)

    @property
    def frame(self) -> Frame:
        if self._frame is None:
            self._frame = self.table.to_frame()
        return self._frame


def _as_mapping(mapping: str | Path | Mapping | None) -> Mapping | None:
    if mapping is None or isinstance(mapping, Mapping):
        return mapping
    text = str(mapping)
    if not Path(text).exists() and not text.endswith(".toml"):
        from .mapping import preset_by_name

        return preset_by_name(text)  # a built-in preset by name
    return load_mapping(mapping)


def _vehicle(vehicle):
    if vehicle is None or not isinstance(vehicle, str | Path):
        return vehicle
    from ..vehicle import load_vehicle

    return load_vehicle(vehicle)


def _params_since(params: dict[str, Any], t0: float) -> dict[str, Any]:
    """Parameter changes timed like the frame (t_s: seconds since the log's start)."""
    out = dict(params)
    out["changes"] = [{"t_s": c["t"] - t0, **{k: v for k, v in c.items() if k != "t"}}
                      for c in params.get("changes", [])]
    return out


def _label(vehicle) -> str:
    """How the user named the vehicle (a name or a file), for the record."""
    if vehicle is None:
        return ""
    if isinstance(vehicle, str | Path):
        return str(vehicle)
    return str(getattr(vehicle, "name", "") or "given")


@contextlib.contextmanager
def _gc_paused():
    """Cyclic garbage collection off while a decoder runs. A decoder allocates millions of
    objects (one dict per JSON message) and creates no reference cycles, so the collector
    only re-scans what is alive: on the 1-h MCAP benchmark log it ran 1,400 times and took
    0.4 s of a 1.8 s decode. Everything is still freed by reference counting."""
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


def _decode(decoder, path: Path, options: dict[str, Any], progress) -> RawLog:
    printed = io.StringIO()
    try:
        with _library_prints(printed), _gc_paused():
            raw = decoder.decode(path, options or None, progress=progress)
        for line in printed.getvalue().splitlines():
            if line.strip():
                raw.report.notes.append(f"{decoder.name} decoding printed: "
                                        + re.sub(r"[\x00-\x1f\x7f]+", " ", line).strip()[:200])
        return raw
    except MaresError:
        raise
    except RecursionError:  # deeply nested garbage
        raise LogFormatError(f"{path}: message nesting too deep to decode (corrupted?)") from None
    except Exception as exc:  # last safety net: a damaged file must not end in a traceback
        # (the chained exception keeps the traceback for --verbose and bug reports)
        raise LogFormatError(f"{path}: the {decoder.name} decoder failed on this file "
                             f"({exc.__class__.__name__}: {str(exc)[:160]}); damaged file?") from exc


@contextlib.contextmanager
def _library_prints(buf: io.StringIO):
    """Catch what third-party readers print to stderr while decoding (mcap_ros2's schema parser
    prints the damaged line before raising): it becomes decode notes, not lines around the
    CLI's one-line error. Only in the main thread: swapping ``sys.stderr`` is process-wide,
    and fleet workers may decode in threads."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    with contextlib.redirect_stderr(buf):
        yield


def decode_and_select(path: str | Path, *, mapping=None, format: str | None = None,
                      decoder_options: dict[str, Any] | None = None,
                      progress=None) -> tuple[RawLog, Mapping | None, list[str]]:
    """Decode ``path`` and choose its mapping (given, or the best built-in preset).

    A preset's ``[decoder]`` options (e.g. MAVLink system/component filters) are only
    known once the preset is chosen; when they differ from the options used for the
    first pass, the file is decoded again with them (said in the notes).
    """
    from ..paths import check_input_file

    # also when the format is given: a FIFO, a device (/dev/zero) or a socket is never read
    path = check_input_file(path, what="log file", allow_dir=True)
    decoder = registry.decoder_by_name(format) if format else registry.detect(path)
    notes = [f"format: {decoder.name}" + (" (given)" if format else " (detected from content)")]
    user_opts = dict(decoder_options or {})
    m = _as_mapping(mapping)
    if m is not None:
        raw = _decode(decoder, path, {**m.decoder, **user_opts}, progress)
        notes.append(f"mapping: '{m.name}' (given{', ' + m.path if m.path else ''})")
        return raw, m, notes
    # first pass: when every preset for this format asks for the same decoder options
    # (the usual case), use them now so the file is read once
    cands = [p for p in presets() if not p.info.formats or decoder.name in p.info.formats]
    option_sets = {tuple(sorted(p.decoder.items(), key=lambda kv: kv[0])) for p in cands}
    first = {**(dict(next(iter(option_sets))) if len(option_sets) == 1 else {}), **user_opts}
    raw = _decode(decoder, path, first, progress)
    chosen, why = select_preset(raw, cands)
    notes.append(f"mapping: {why}" if chosen is not None else f"mapping: none ({why})")
    if chosen is not None:
        defaults = dict(getattr(decoder, "default_options", {}) or {})
        wanted = {**chosen.decoder, **user_opts}
        if {**defaults, **wanted} != {**defaults, **first}:
            raw = None  # the first pass is not needed any more: never hold two decodes at once
            raw = _decode(decoder, path, wanted, None)
            notes.append(f"decoded again with the preset's decoder options {chosen.decoder}")
    return raw, chosen, notes


def _found_summary(raw: RawLog, limit: int = 3) -> str:
    enc: dict[str, int] = {}
    for t in raw.tables.values():
        enc[t.encoding or raw.format] = enc.get(t.encoding or raw.format, 0) + 1
    kinds = ", ".join(f"{n} {e} {'tables' if n != 1 else 'table'}" for e, n in enc.items()) or "no tables"
    biggest = sorted(raw.tables.values(), key=len, reverse=True)[:limit]
    eg = ", ".join(f"{t.name}" + (f" ({t.schema_name})" if t.schema_name and t.schema_name != t.name else "")
                   for t in biggest)
    return kinds + (f", e.g. {eg}" if eg else "")


def _damage_sentence(rep: DecodeReport) -> str:
    if not rep.stopped_early:
        return ""
    at = f" at byte {rep.stopped_at_byte}" if rep.stopped_at_byte is not None else ""
    return f"stopped{at}: {rep.stop_reason}"


def _partial_clause(raw: RawLog) -> str:
    """For errors about a damaged file's content: say that only its intact part was read."""
    if not raw.report.stopped_early:
        return ""
    return f" in the intact part of a damaged file ({_damage_sentence(raw.report)})"


def _require_data(path: Path, raw: RawLog) -> None:
    if raw.tables:
        return
    rep = raw.report
    why = _damage_sentence(rep)
    skipped = ", ".join(f"{k} {v}" for k, v in rep.skipped.items())
    hint = next((n.split(":")[0] for n in rep.notes if "CRLF" in n), "")
    if hint:
        why = "damaged by a CRLF->LF text conversion, " + why
    if why:
        raise LogFormatError(f"{path}: no intact messages before the damage ({why}"
                             + (f"; skipped: {skipped}" if skipped else "") + ")")
    undecoded = [c for c in raw.channels if c.count and not c.decoded]
    if undecoded:
        eg = "; ".join(f"{c.name} ({c.count} messages: {c.error or 'not decoded'})" for c in undecoded[:3])
        raise LogFormatError(f"{path}: no message could be decoded ({len(undecoded)} channel(s), e.g. {eg})")
    raise LogFormatError(f"{path}: the log holds no messages" + (f" (skipped: {skipped})" if skipped else ""))


def open_log(path: str | Path, *, mapping: str | Path | Mapping | None = None, vehicle=None,
             format: str | None = None, decoder_options: dict[str, Any] | None = None,
             progress=None, params: dict[str, Any] | None = None) -> IngestResult:
    """Ingest a log file into a validated :class:`Frame`.

    ``mapping``: a mapping file, a preset name or a :class:`Mapping` (default: the best
    built-in preset for the file). ``vehicle``: vehicle file or ``VehicleParams`` (thrust
    curve, fluid density; default the shipped MARES file). ``format``: force a decoder
    ("mcap", "tlog", "dataflash"). ``decoder_options`` override the mapping's ``[decoder]``.
    ``params`` override the mapping's ``[params]``. ``progress(fraction)`` is called while
    the file is read. Raises :class:`~mares_logs.errors.InputError` subclasses with a
    one-line message naming the file.
    """
    path = Path(path)
    raw, m, notes = decode_and_select(path, mapping=mapping, format=format,
                                      decoder_options=decoder_options, progress=progress)
    _require_data(path, raw)
    if m is None:
        raise MissingChannelError(
            f"{path}: no built-in mapping fits and none given; nothing maps to depth_m "
            f"({_found_summary(raw)}){_partial_clause(raw)}; "
            "write a mapping (README, 'Mapping files') and pass --mapping FILE")
    if params:
        m = m.with_params(**params)
    vp = _vehicle(vehicle)
    result = apply_mapping(raw, m, vehicle=vp, vehicle_label=_label(vehicle))
    rep = result.report
    got = {s.column for s in result.signals}
    missing = [c for c in REQUIRED if c != "t_s" and c not in got]
    if missing:
        detail = "; ".join(f"{c}: {rep.missing[c]}" for c in missing if c in rep.missing)
        raise MissingChannelError(
            f"{path}: no table maps to {', '.join(missing)} with mapping '{m.name}'"
            + (f" ({detail})" if detail else "") + f"; found {_found_summary(raw)}{_partial_clause(raw)}; "
            "write a mapping (README, 'Mapping files')")
    # a bad timestamp is dropped (and counted) here, before it can set the time origin
    result.signals = drop_time_outliers(result.signals)
    # t_s = 0 at the first sample, or at an earlier event up to an hour before it (boot
    # messages before the first sensor sample are kept; a stray timestamp is not)
    firsts = [float(np.nanmin(s.t)) for s in result.signals if s.t.size and np.isfinite(s.t).any()]
    t0 = min(firsts)
    events = result.event_tuples
    near = [e for e in events if e[0] >= t0 - 3600.0]
    if near:
        t0 = min(t0, min(e[0] for e in near))
    if len(near) < len(events):
        notes.append(f"{len(events) - len(near)} events timed more than an hour before the first sample "
                     "dropped (bad timestamps)")
    events = near
    start_unix = None
    if raw.clock == "unix":
        start_unix = t0
    elif raw.start_time_unix_s is not None:
        start_unix = raw.start_time_unix_s + t0
    mrep = rep.to_dict()
    mrep.pop("ardusub", None)  # kept once, in extra (below)
    ingest_report = {"decode": raw.report.to_dict(), "mapping": mrep, "notes": notes}
    extra: dict[str, Any] = {"clock": raw.clock}
    if raw.format == "mcap":
        extra["mcap_metadata"] = raw.metadata.get("mcap_metadata", {})
    vehicle_name = getattr(vp, "name", "") if vp is not None else ""
    if raw.metadata.get("parameters"):  # the log's own parameters (ULog), whatever the mapping
        extra["parameters"] = _params_since(raw.metadata["parameters"], t0)
    if raw.metadata.get("ulog_info"):
        extra["ulog_info"] = raw.metadata["ulog_info"]
    ingest_report["channels"] = channel_entries(raw, t0)
    if rep.ardusub:
        # the log's own parameters and what was made of them, for the report and later stages
        ardu = dict(rep.ardusub)
        extra["parameters"] = _params_since(ardu.pop("parameters"), t0)
        extra["ardusub"] = ardu
        vehicle_name = vehicle_name or (ardu.get("vehicle") or {}).get("name") or ""
    meta = FrameMeta(start_time_unix_s=start_unix, source_path=str(path), source_format=raw.format,
                     mapping=m.name, vehicle=vehicle_name, ingest_report=ingest_report, extra=extra)
    raw.tables = {}  # nothing below reads them: free what the signals do not hold before assembling
    table, _ = assemble_table(result.signals, t0=t0, events=events, meta=meta, start_time_is_unix=False)
    validate(table)
    if raw.report.stopped_early:
        notes.append(f"partial: {_damage_sentence(raw.report)}; everything before it was ingested")
    return IngestResult(table=table, raw_report=raw.report, mapping_report=rep, preset_name=m.name,
                        format=raw.format, notes=notes)


def is_frame_file(path: str | Path) -> bool:
    """A saved frame: a Parquet file with mares-logs frame metadata. Any other Parquet file is
    a table log (:mod:`.tables`); one that cannot be read goes to the frame reader, which names
    the problem."""
    path = Path(path)
    if path.suffix.lower() not in FRAME_SUFFIXES:
        return False
    if not path.is_file():
        return True
    try:
        import pyarrow.parquet as pq

        from ..frame.io import META_KEY

        return META_KEY in (pq.read_schema(path).metadata or {})
    except Exception:  # not Parquet at all: let load_frame say so
        return True


def load_input(path: str | Path, **kw: Any) -> Frame:
    """A saved frame (``.parquet``, via :func:`mares_logs.frame.load_frame`) or any log
    :func:`open_log` reads (keyword arguments go to it)."""
    path = Path(path)
    if is_frame_file(path):
        return load_frame(path)
    return open_log(path, **kw).frame


# -- info ----------------------------------------------------------------------------------
def _gaps(t: np.ndarray) -> dict[str, Any]:
    """Gaps: steps longer than 5 median steps (and > 0.5 s), plus order problems."""
    out: dict[str, Any] = {"gaps": 0, "largest_gap_s": None, "backwards_steps": 0, "duplicate_times": 0}
    t = t[np.isfinite(t)]
    if t.size < 2:
        return out
    d = np.diff(t)
    out["backwards_steps"] = int((d < 0).sum())
    ts = np.sort(t)
    ds = np.diff(ts)
    out["duplicate_times"] = int((ds == 0).sum())
    pos = ds[ds > 0]
    if pos.size:
        med = float(np.median(pos))
        big = ds > max(5 * med, 0.5)
        out["gaps"] = int(big.sum())
        if big.any():
            i = int(np.argmax(ds))
            out["largest_gap_s"] = float(ds[i])
            out["largest_gap_at_s"] = float(ts[i])
    return out


def select_raw_time(raw: RawLog, start=None, end=None) -> RawLog:
    """The records of every table with ``start <= t - t0 <= end``, t0 the log's first record
    (seconds, or ISO times when the log has absolute time: :func:`mares_logs.frame.parse_time`)."""
    from dataclasses import replace

    from ..frame import parse_time
    from .raw import RawTable

    if start in (None, "") and end in (None, ""):
        return raw
    t0 = raw.time_origin()
    if t0 is None:
        return raw
    unix0 = t0 if raw.clock == "unix" else raw.start_time_unix_s
    lo, hi = parse_time(start, unix0, "--start"), parse_time(end, unix0, "--end")
    lo = -np.inf if lo is None else lo
    hi = np.inf if hi is None else hi
    if not lo < hi:
        raise InputError(f"--start {start} is not before --end {end}")
    tables = {}
    for name, t in raw.tables.items():
        rel = t.t - t0
        keep = (rel >= lo) & (rel <= hi)
        tables[name] = RawTable(t.name, t.t[keep], {k: v[keep] for k, v in t.fields.items()},
                                t.schema_name, t.encoding)
    return replace(raw, tables=tables, metadata={**raw.metadata, "time_origin": t0})


def channel_entries(raw: RawLog, t0: float | None) -> list[dict[str, Any]]:
    """Every channel the file declares, decoded or not (``info``'s channel list, the report's
    data-quality box): name, schema and encoding, count, decoded, rate, first/last time
    (seconds since the log's start), decodable and why not."""
    def rel(x: float | None) -> float | None:
        return None if x is None or t0 is None else float(x - t0)

    out = []
    for c in sorted(raw.channel_list(), key=lambda c: c.name):
        e = {"name": c.name, "schema": c.schema_name, "encoding": c.encoding, "count": int(c.count),
             "decoded": int(c.decoded), "rate_hz": c.rate_hz, "t_first_s": rel(c.t_first), "t_last_s": rel(c.t_last),
             "decodable": bool(c.decodable), "why_not": c.error}
        out.append(e)
    return out


def describe_log(path: str | Path, *, mapping=None, vehicle=None, format: str | None = None,
                 decoder_options: dict[str, Any] | None = None, progress=None,
                 max_fields: int = 40, start=None, end=None) -> dict[str, Any]:
    """Everything ``mares-analyze info`` reports, as a JSON-ready dict (see README, "Ingest");
    ``start``/``end`` keep the records between them (:func:`select_raw_time`)."""
    path = Path(path)
    raw, m, notes = decode_and_select(path, mapping=mapping, format=format,
                                      decoder_options=decoder_options, progress=progress)
    raw = select_raw_time(raw, start, end)
    # each table's times without the outliers ingest would drop (a flipped time bit)
    outliers = {name: time_outliers(t.t) for name, t in raw.tables.items()}
    good_t = {name: (t.t if outliers[name] is None else t.t[~outliers[name]]) for name, t in raw.tables.items()}
    firsts = [float(np.nanmin(t)) for t in good_t.values() if np.isfinite(t).any()]
    lasts = [float(np.nanmax(t)) for t in good_t.values() if np.isfinite(t).any()]
    t0 = min(firsts) if firsts else None
    out: dict[str, Any] = {
        "file": str(path), "format": raw.format,
        "size_bytes": sum(f.stat().st_size for f in path.iterdir() if f.is_file()) if path.is_dir()
        else path.stat().st_size,
        "clock": raw.clock, "notes": notes,
        "start_time_unix_s": t0 if raw.clock == "unix" else raw.start_time_unix_s,
        "duration_s": (max(lasts) - t0) if firsts else 0.0,
        "records": raw.report.records_read,
        "decode": raw.report.to_dict(),
        "partial": raw.report.stopped_early,
    }
    tables = []
    for t in sorted(raw.tables.values(), key=lambda x: x.name):
        entry = {"name": t.name, "schema": t.schema_name, "encoding": t.encoding, "count": len(t),
                 "rate_hz": t.rate_hz(), "fields": len(t.fields),
                 "field_names": list(t.fields)[:max_fields]}
        tt = good_t[t.name] if t.name in good_t else t.t
        entry["time_outliers"] = int(outliers[t.name].sum()) if outliers.get(t.name) is not None else 0
        fin = tt[np.isfinite(tt)]
        if fin.size:
            entry["t_first_s"] = float(fin.min() - t0) if t0 is not None else None
            entry["t_last_s"] = float(fin.max() - t0) if t0 is not None else None
        gaps = _gaps(tt)
        if "largest_gap_at_s" in gaps and t0 is not None:
            gaps["largest_gap_at_s"] -= t0  # seconds since the log's start, like t_s
        entry.update(gaps)
        tables.append(entry)
    out["tables"] = tables
    out["channels"] = channel_entries(raw, t0)
    if raw.metadata.get("parameters"):
        out["parameters"] = _params_since(raw.metadata["parameters"], t0 or 0.0)
    out["mapping"] = m.name if m is not None else None
    if m is None:
        out["mapped"] = []
        out["unmapped_tables"] = sorted(raw.tables)
        out["unmapped_fields"] = {}
        out["missing_required"] = [c for c in REQUIRED if c != "t_s"]
        out["ingest_would"] = (f"fail: no mapping fits; nothing maps to depth_m ({_found_summary(raw)}); "
                               "write a mapping (README, 'Mapping files')") if raw.tables else \
            "fail: " + (_damage_sentence(raw.report) or "no messages")
        return out
    result = apply_mapping(raw, m, vehicle=_vehicle(vehicle), vehicle_label=_label(vehicle))
    rep = result.report
    out["mapped"] = [c.to_dict() for c in rep.columns]
    if rep.ardusub:
        ardu = dict(rep.ardusub)
        out["parameters"] = _params_since(ardu.pop("parameters"), t0 or 0.0)
        out["ardusub"] = ardu
    out["not_mapped_columns"] = dict(rep.missing)
    out["unmapped_tables"] = rep.unmapped_tables
    out["unmapped_fields"] = rep.unmapped_fields
    out["events"] = rep.events
    out["mapping_notes"] = rep.notes
    out["dropped"] = {"invalid": sum(c.invalid for c in rep.columns),
                      "out_of_bounds": sum(c.out_of_bounds for c in rep.columns)}
    got = {c.column for c in rep.columns}
    missing = [c for c in REQUIRED if c != "t_s" and c not in got]
    out["missing_required"] = missing
    if not raw.tables:
        out["ingest_would"] = "fail: " + (_damage_sentence(raw.report) or "no messages")
    elif missing:
        out["ingest_would"] = f"fail: no table maps to {', '.join(missing)}"
    else:
        out["ingest_would"] = "succeed" + (" (partial file)" if raw.report.stopped_early else "")
    return out
