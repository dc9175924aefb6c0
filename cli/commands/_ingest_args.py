"""The input option group and progress bar shared by every command that reads a log."""

from __future__ import annotations

import sys
import tomllib
from contextlib import contextmanager

from mares_logs.errors import ConfigError


def add_input_arguments(p, *, analysis_config: bool = True, time_range: bool = True) -> None:
    """The input options every command that reads a log takes (README "Commands", "Input options").

    ``analysis_config``: add ``--config`` (the analysis TOML) for commands that analyse; ``time_range``:
    add ``--start``/``--end``."""
    g = p.add_argument_group("input options (shared by every command that reads a log)")
    g.add_argument("--mapping", metavar="FILE",
                   help="mapping TOML file (README, 'Mapping files') or a built-in preset name; "
                        "default: detected from the log's tables")
    g.add_argument("--format", choices=FORMATS,
                   help="force the log format (default: detected from the file's content)")
    g.add_argument("--vehicle", metavar="FILE",
                   help="vehicle TOML file or shipped name (mares, bluerov2, bluerov2_heavy): thrust curve, "
                        "fluid density, model (default: MARES; fdi: the vehicle an ArduSub log names)")
    if analysis_config:
        g.add_argument("--config", metavar="FILE",
                       help="analysis TOML: EKF and detector tuning (default: the shipped analysis.toml)")
    if time_range:
        g.add_argument("--start", metavar="T",
                       help="use the log from T on: seconds since the log's start, or an ISO time "
                            "(e.g. 2026-01-01T00:01:30Z) when the log has absolute time")
        g.add_argument("--end", metavar="T", help="use the log up to T (as --start)")
    g.add_argument("-O", "--decoder-option", action="append", default=[], metavar="KEY=VALUE",
                   help="decoder option, e.g. -O system=1 -O component=1 (MAVLink) or "
                        "-O time=publish_time (MCAP); overrides the mapping's [decoder]")
    g.add_argument("-P", "--param", action="append", default=[], metavar="KEY=VALUE",
                   help="override a mapping [params] entry, e.g. -P surface_pressure_pa=101325")
    add_quiet(p)


def add_quiet(p) -> None:
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar")


FORMATS = ("mcap", "tlog", "dataflash", "rosbag1", "rosbag2", "ulog", "csv", "parquet")  # registry decoder names


def _value(text: str):
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text  # a bare word: a string


def parse_pairs(pairs: list[str], what: str) -> dict:
    out = {}
    for item in pairs:
        if "=" not in item:
            raise ConfigError(f"{what} '{item}': expected KEY=VALUE")
        k, v = item.split("=", 1)
        out[k.strip()] = _value(v.strip())
    return out


def log_kwargs(args) -> dict:
    """Keyword arguments of :func:`mares_logs.ingest.describe_log` from the input options."""
    return {"mapping": args.mapping, "format": args.format, "vehicle": args.vehicle,
            "decoder_options": parse_pairs(args.decoder_option, "--decoder-option")}


def ingest_kwargs(args) -> dict:
    """Keyword arguments of :func:`mares_logs.ingest.open_log` (and ``load_input``)."""
    return {**log_kwargs(args), "params": parse_pairs(args.param, "--param") or None}


def time_range(args) -> dict:
    return {"start": getattr(args, "start", None), "end": getattr(args, "end", None)}


def load_log(args, path: str, progress=None):
    """The frame of ``path`` (a log, ingested with the input options, or a saved frame), cut to
    --start/--end, with its source path set."""
    from mares_logs.frame import select_time
    from mares_logs.ingest import is_frame_file, load_input

    frame = load_input(path) if is_frame_file(path) else load_input(path, progress=progress, **ingest_kwargs(args))
    if not frame.meta.source_path:
        frame = frame.with_meta(source_path=str(path))
    return select_time(frame, **time_range(args))


@contextmanager
def progress_bar(enabled: bool, label: str):
    """A ``progress(fraction)`` callable drawing a tqdm bar on stderr (or None)."""
    if not enabled:
        yield None
        return
    from tqdm import tqdm

    bar = tqdm(total=100, desc=label, unit="%", file=sys.stderr, leave=False,
               bar_format="{desc}: {percentage:3.0f}%|{bar}| {elapsed}<{remaining}")
    state = {"n": 0}

    def update(fraction: float) -> None:
        n = int(max(0.0, min(1.0, fraction)) * 100)
        if n > state["n"]:
            bar.update(n - state["n"])
            state["n"] = n

    try:
        yield update
    finally:
        bar.close()
