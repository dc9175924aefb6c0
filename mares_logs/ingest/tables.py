"""CSV and Parquet tables -> :class:`RawLog` (read with pandas / pyarrow).

One file is one table, named after the file (``depth.csv`` -> table ``depth``); a folder
of ``.csv`` / ``.tsv`` / ``.parquet`` files is a log with one table per file. Every column
but the time column is a field (numbers as float64, text as text). Units are not read from
the file: a mapping declares them per column (``unit = "kPa"``), as for any format.

Options (``[decoder]`` in a mapping, ``-O`` on the command line):

* ``time_column``: the column holding the time (default: the first of ``t_s``, ``time_s``,
  ``t``, ``time``, ``timestamp``, ``stamp``, ``time_unix_s``, ``datetime``, ``date_time``,
  matched without regard to case; otherwise name it).
* ``time_unit``: ``"s"``, ``"ms"``, ``"us"``, ``"ns"`` (numbers), ``"iso"`` (ISO 8601 date
  and time text; without a zone, UTC), ``"clock"`` (clock-of-day text ``HH:MM:SS[.fff]``;
  a step back of more than 12 h is taken as midnight passing) or ``"auto"`` (default:
  numbers are seconds, text is ISO when it parses as such, else clock-of-day).
* ``date``: ``"YYYY-MM-DD"``: the day of clock-of-day times (gives the log absolute time;
  without it the clock is relative).
* ``delimiter``: CSV field separator (default: ``,``, or ``;`` / tab when the header line
  has more of those).

Numbers past 2001 (1e9 s) are taken as Unix time. Rows whose time cannot be read are
dropped and counted (``bad_time``); text in a numeric column is counted
(``non_numeric_value``).
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import ConfigError, LogFormatError
from ..paths import check_input_file
from .raw import ChannelInfo, Decoder, DecodeReport, RawLog, RawTable

if TYPE_CHECKING:  # imported where a table is read: sniffing a log must not load pandas
    import pandas as pd

TIME_CANDIDATES = ("t_s", "time_s", "t", "time", "timestamp", "stamp", "time_unix_s", "datetime", "date_time")
TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}
CSV_SUFFIXES = (".csv", ".tsv")
PARQUET_SUFFIXES = (".parquet", ".pq")
DEFAULT_OPTIONS: dict[str, Any] = {"time_column": None, "time_unit": "auto", "date": None, "delimiter": None}
_CLOCK = re.compile(r"^\s*(\d{1,2}):(\d{2})(?::(\d{2}(?:[.,]\d*)?))?\s*$")
_DAY = 86400.0


def _options(options: dict[str, Any] | None, path: Path) -> dict[str, Any]:
    import pandas as pd

    opts = dict(DEFAULT_OPTIONS)
    for k, v in (options or {}).items():
        if k not in DEFAULT_OPTIONS:
            raise ConfigError(f"{path}: unknown table decoder option '{k}' (known: {', '.join(DEFAULT_OPTIONS)})")
        opts[k] = v
    if opts["time_unit"] not in ("auto", "iso", "clock", *TIME_UNITS):
        raise ConfigError(f"{path}: table decoder option time_unit must be one of auto, s, ms, us, ns, iso, clock; "
                          f"got {opts['time_unit']!r}")
    for k in ("time_column", "date", "delimiter"):
        if opts[k] is not None and not isinstance(opts[k], str):
            raise ConfigError(f"{path}: table decoder option {k} must be text")
    if opts["date"] is not None:
        try:
            opts["date_unix_s"] = pd.Timestamp(opts["date"], tz="UTC").timestamp()
        except (ValueError, TypeError):
            raise ConfigError(f"{path}: table decoder option date must be YYYY-MM-DD, got {opts['date']!r}") from None
    return opts


def table_files(path: Path) -> list[Path]:
    """The tables of a log: the file given, or a folder's .csv / .tsv / .parquet files (saved
    frames, Parquet files with mares-logs frame metadata, are not tables)."""
    if not path.is_dir():
        return [path]
    from .api import is_frame_file

    return sorted(p for p in path.iterdir() if p.is_file() and p.suffix.lower() in CSV_SUFFIXES + PARQUET_SUFFIXES
                  and not p.name.startswith(".") and not is_frame_file(p))


def _read(path: Path, opts: dict[str, Any]) -> pd.DataFrame:
    import pandas as pd

    try:
        if path.suffix.lower() in PARQUET_SUFFIXES:
            return pd.read_parquet(path)
        sep = opts["delimiter"]
        if sep is None:
            with path.open("r", encoding="utf-8", errors="replace") as fh:
                first = fh.readline()
            sep = max((",", ";", "\t"), key=first.count) if first else ","
            if path.suffix.lower() == ".tsv" and "\t" in first:
                sep = "\t"
        return pd.read_csv(path, sep=sep, dtype=str, keep_default_na=False, na_values=["", "nan", "NaN", "NA"],
                           skipinitialspace=True, on_bad_lines="error")
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError, ValueError, OSError) as exc:
        msg = str(exc).strip().splitlines()[0][:160] if str(exc).strip() else exc.__class__.__name__
        raise LogFormatError(f"{path}: not a readable table ({msg})") from None
    except Exception as exc:  # pyarrow raises several unrelated types on damaged Parquet
        raise LogFormatError(f"{path}: not a readable table ({exc.__class__.__name__}: {str(exc)[:160]})") from None


def _time_column(df: pd.DataFrame, path: Path, opts: dict[str, Any]) -> str:
    want = opts["time_column"]
    if want is not None:
        if want not in df.columns:
            raise LogFormatError(f"{path}: no time column '{want}' (columns: {', '.join(map(str, df.columns[:12]))})")
        return want
    lower = {str(c).strip().lower(): c for c in df.columns}
    for cand in TIME_CANDIDATES:
        if cand in lower:
            return lower[cand]
    raise LogFormatError(f"{path}: which column is the time? none is named {', '.join(TIME_CANDIDATES[:6])}...; "
                         f"set [decoder] time_column in a mapping or -O time_column=NAME "
                         f"(columns: {', '.join(map(str, df.columns[:12]))})")


def _clock_seconds(values: pd.Series) -> tuple[np.ndarray, int]:
    """Clock-of-day text -> seconds since the first day's midnight, and midnights passed."""
    out = np.full(len(values), np.nan)
    for i, v in enumerate(values):
        m = _CLOCK.match(v) if isinstance(v, str) else None
        if m:
            h, mi, s = int(m.group(1)), int(m.group(2)), float((m.group(3) or "0").replace(",", "."))
            if h < 24 and mi < 60 and s < 61:
                out[i] = h * 3600 + mi * 60 + s
    days, wraps, last = 0.0, 0, None
    for i in range(out.size):
        if not np.isfinite(out[i]):
            continue
        if last is not None and out[i] + days < last - _DAY / 2:
            days += _DAY
            wraps += 1
        out[i] += days
        last = out[i]
    return out, wraps


def _unix_seconds(ts: pd.Series) -> np.ndarray:
    """UTC datetimes (any resolution: pandas picks s, ms, us or ns) -> Unix seconds, NaN for NaT."""
    import pandas as pd

    secs = (ts - pd.Timestamp(0, tz="UTC")) / pd.Timedelta(seconds=1)
    return secs.to_numpy(dtype=np.float64, na_value=np.nan)


def _times(col: pd.Series, path: Path, opts: dict[str, Any], rep: DecodeReport) -> tuple[np.ndarray, str]:
    """The time column in seconds, and how it was read ("unix", "relative", "clock")."""
    import pandas as pd

    unit = opts["time_unit"]
    if pd.api.types.is_datetime64_any_dtype(col):  # Parquet timestamps
        return _unix_seconds(pd.to_datetime(col, utc=True)), "unix"
    text = col.astype("string")
    num = pd.to_numeric(text, errors="coerce").to_numpy(dtype=np.float64)
    n_text = int(text.notna().sum())
    if unit in TIME_UNITS or (unit == "auto" and n_text and np.isfinite(num).sum() >= 0.5 * n_text):
        t = num * TIME_UNITS.get(unit, 1.0)
        fin = t[np.isfinite(t)]
        return t, ("unix" if fin.size and fin.min() > 1e9 else "relative")
    if unit in ("iso", "auto"):
        ts = pd.to_datetime(text, errors="coerce", utc=True, format="ISO8601")
        if unit == "iso" or ts.notna().sum() >= 0.5 * max(n_text, 1):
            return _unix_seconds(ts), "unix"
    t, wraps = _clock_seconds(text.fillna(""))
    if wraps:
        rep.notes.append(f"{path.name}: clock-of-day times pass midnight {wraps} time(s); taken as the next day")
    if opts.get("date_unix_s") is not None:
        return t + opts["date_unix_s"], "unix"
    return t, "clock"


def _field(values: pd.Series, name: str, path: Path, rep: DecodeReport) -> np.ndarray:
    import pandas as pd

    if pd.api.types.is_bool_dtype(values):
        return values.astype(np.float64).to_numpy()
    if pd.api.types.is_numeric_dtype(values):
        return values.to_numpy(dtype=np.float64, na_value=np.nan)
    text = values.astype("string")
    num = pd.to_numeric(text, errors="coerce")
    present = int(text.notna().sum())
    good = int(num.notna().sum())
    if present and good >= 0.5 * present:  # a numeric column with a few bad cells
        bad = present - good
        if bad:
            rep.skip("non_numeric_value", bad)
            rep.notes.append(f"{path.name}: column {name}: {bad} value(s) that are not numbers dropped")
        return num.to_numpy(dtype=np.float64, na_value=np.nan)
    return np.array([None if v is pd.NA else str(v) for v in text], dtype=object)


class TableDecoder(Decoder):
    """``csv`` and ``parquet``: the same reader; a folder may mix both."""

    default_options = DEFAULT_OPTIONS

    def __init__(self, name: str, extensions: tuple[str, ...]):
        self.name, self.extensions = name, extensions

    def sniff(self, path: Path, head: bytes) -> bool:
        if self.name == "parquet":
            return head.startswith(b"PAR1")
        if path.suffix.lower() not in CSV_SUFFIXES or b"\x00" in head:
            return False
        try:
            first = head.decode("utf-8").splitlines()[0]
        except (UnicodeDecodeError, IndexError):
            return False
        return any(sep in first for sep in (",", ";", "\t"))

    def sniff_dir(self, path: Path) -> bool:
        files = table_files(path)
        if not files:
            return False
        n_parquet = sum(f.suffix.lower() in PARQUET_SUFFIXES for f in files)
        return (n_parquet > len(files) / 2) == (self.name == "parquet")

    def decode(self, path: Path, options: dict[str, Any] | None = None, progress=None) -> RawLog:
        path = Path(path)
        opts = _options(options, path)  # options first: a wrong option is named whatever the path
        path = check_input_file(path, error=LogFormatError, what="log file", allow_dir=True)
        files = table_files(path)
        if not files:
            raise LogFormatError(f"{path}: no .csv or .parquet file in this folder")
        rep = DecodeReport()
        tables: dict[str, RawTable] = {}
        channels = []
        clocks = set()
        for i, f in enumerate(files):
            df = _read(f, opts)
            tcol = _time_column(df, f, opts)
            t, clock = _times(df[tcol], f, opts, rep)
            clocks.add(clock)
            bad = ~np.isfinite(t)
            if bad.any():
                rep.skip("bad_time", int(bad.sum()))
                rep.notes.append(f"{f.name}: {int(bad.sum())} row(s) whose {tcol} is not a time dropped")
            keep = ~bad
            fields = {str(c): _field(df[c], str(c), f, rep)[keep] for c in df.columns if c != tcol}
            name = f.stem if f.stem not in tables else f.name
            enc = "parquet" if f.suffix.lower() in PARQUET_SUFFIXES else "csv"
            tables[name] = RawTable(name, t[keep], fields, schema_name="", encoding=enc)
            rep.records_read += int(len(df))
            channels.append(ChannelInfo.from_times(name, t[keep], schema_name="", encoding=enc, count=int(len(df)),
                                                   decoded=int(keep.sum()),
                                                   error=f"{int(bad.sum())} row(s) without a readable time"
                                                   if bad.any() else ""))
            if progress is not None:
                progress((i + 1) / len(files))
        if len(clocks) > 1:
            rep.notes.append(f"tables on different clocks ({', '.join(sorted(clocks))}): their times are not "
                             "comparable; give each file's time_unit / date")
        clock = "unix" if clocks == {"unix"} else "relative"
        return RawLog(path=path, format=self.name, tables=tables, clock=clock, report=rep,
                      metadata={"files": [str(f) for f in files]}, channels=channels)


DECODERS = [TableDecoder("csv", CSV_SUFFIXES), TableDecoder("parquet", PARQUET_SUFFIXES)]
DECODER = DECODERS[0]

__all__ = ["DECODER", "DECODERS", "TableDecoder"]
