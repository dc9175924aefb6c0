"""Writing output files safely: never onto an input, never half-written.

Every file this tool writes (reports, fleet index, Parquet frames and traces, .rrd
recordings, corrected vehicle files, sample logs) goes through :func:`atomic_path` (or its
shorthands :func:`atomic_open`, :func:`write_text`, :func:`write_bytes`):

* the content is written to a hidden temporary file in the target's own folder and moved
  onto the target with :func:`os.replace` only when complete, so a killed process, a full
  disk or two concurrent writers never leave a truncated or interleaved file at the final
  path (the temporary file is removed on failure);
* a target that resolves (same inode, or same real path) to one of the ``protect`` paths
  (the command's inputs) is refused with :class:`~mares_logs.errors.OutputError` before
  anything is written;
* an ``OSError`` while writing (no space, read-only folder, permission) is an
  ``OutputError`` naming the target, not an internal error.

:func:`output_format` checks an output path's extension, and :func:`check_command_outputs` the
CLI's output options against its inputs, before a command reads its log.

Replacing a symlink target replaces the link, never the file it points to.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO

from .errors import OutputError

PathLike = str | os.PathLike


def same_file(a: PathLike, b: PathLike) -> bool:
    """True when ``a`` and ``b`` are the same existing file (hard link, symlink, other spelling)."""
    try:
        if os.path.samefile(a, b):
            return True
    except OSError:
        pass
    try:
        return os.path.exists(b) and os.path.realpath(a) == os.path.realpath(b)
    except (OSError, ValueError):
        return False


def refuse_inputs(out: PathLike, inputs: Iterable[PathLike | None], what: str = "output") -> None:
    """Raise :class:`OutputError` when ``out`` is one of ``inputs`` (existing files only;
    folders are skipped: writing into an input folder is fine)."""
    for inp in inputs:
        if inp is None or inp == "" or not isinstance(inp, str | os.PathLike):
            continue
        try:
            if not os.path.exists(inp) or os.path.isdir(inp):
                continue
        except (OSError, ValueError):
            continue
        if same_file(out, inp):
            raise OutputError(f"{out}: refusing to write the {what} onto the input file {inp}")


def output_format(path: PathLike, allowed: Iterable[str], what: str = "") -> str:
    """The output format of ``path`` by its extension (``allowed``: ".parquet", ".toml", ...,
    lower case), without the dot; any other extension is an :class:`OutputError` naming the
    path, ``what`` it is (e.g. "rerun recording") and the extensions expected. The CLI calls it
    before reading the log, so a wrong ``-o`` costs nothing (never a file of one format under
    another's name)."""
    allowed = tuple(allowed)
    suffix = Path(path).suffix.lower()
    if suffix not in allowed:
        kind = f" for the {what}" if what else ""
        raise OutputError(f"{path}: unknown output extension '{suffix or '(none)'}'{kind}; "
                          f"use {' or '.join(allowed)}")
    return suffix[1:]


def _umask_mode() -> int:
    um = os.umask(0)
    os.umask(um)
    return 0o666 & ~um


@contextmanager
def atomic_path(path: PathLike, *, protect: Iterable[PathLike | None] = (), what: str = "output",
                fsync: bool = True) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; on success it replaces ``path`` atomically.

    The caller writes the whole file to the yielded path (any writer taking a file name:
    Parquet, rerun, ...). ``protect``: input files ``path`` must not be."""
    path = Path(path)
    protect = list(protect)
    refuse_inputs(path, protect, what)
    if path.is_dir():
        raise OutputError(f"{path}: is a folder, cannot write the {what} there")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
        os.close(fd)
    except OSError as exc:
        raise OutputError(f"{path}: cannot write the {what} ({exc.strerror or exc})") from None
    tmp = Path(tmp_name)
    try:
        try:
            yield tmp
            mode = (path.stat().st_mode & 0o7777) if path.exists() and not path.is_symlink() \
                else _umask_mode()
            os.chmod(tmp, mode)
            if fsync:
                with open(tmp, "rb") as fh:
                    os.fsync(fh.fileno())
            refuse_inputs(path, protect, what)  # still true after a long write
            os.replace(tmp, path)
        except OSError as exc:
            raise OutputError(f"{path}: cannot write the {what} ({exc.strerror or exc})") from None
    finally:
        if tmp.exists():
            try:
                tmp.unlink()
            except OSError:
                pass


@contextmanager
def atomic_open(path: PathLike, mode: str = "wb", *, protect: Iterable[PathLike | None] = (),
                what: str = "output", encoding: str | None = None) -> Iterator[IO]:
    """``open(path, mode)`` on a temporary file that replaces ``path`` when closed cleanly."""
    if not mode.startswith("w"):
        raise ValueError("atomic_open writes whole files: mode must start with 'w'")
    with atomic_path(path, protect=protect, what=what) as tmp:
        try:
            with open(tmp, mode, encoding=encoding if "b" not in mode else None) as fh:
                yield fh
        except OSError as exc:
            raise OutputError(f"{path}: cannot write the {what} ({exc.strerror or exc})") from None


def write_text(path: PathLike, text: str, *, protect: Iterable[PathLike | None] = (),
               what: str = "output", encoding: str = "utf-8") -> Path:
    with atomic_open(path, "w", protect=protect, what=what, encoding=encoding) as fh:
        fh.write(text)
    return Path(path)


def write_bytes(path: PathLike, data: bytes, *, protect: Iterable[PathLike | None] = (),
                what: str = "output") -> Path:
    with atomic_open(path, "wb", protect=protect, what=what) as fh:
        fh.write(data)
    return Path(path)


#: argparse destinations that name files a command writes, and files it reads
OUTPUT_OPTIONS = ("output", "trace")
INPUT_OPTIONS = ("log", "config", "vehicle", "mapping", "settings", "report_config", "replay_config",
                 "analysis", "mission")
_FLAGS = {"output": "-o", "trace": "--trace"}


def check_command_outputs(args) -> None:
    """For the CLI: refuse (``OutputError``, exit 2) a command whose output option names one
    of its input files (``report LOG -o LOG``, ``fdi LOG --trace LOG``, ``-o`` = ``--vehicle``...)."""
    inputs = [getattr(args, k, None) for k in INPUT_OPTIONS]
    inputs = [x for x in inputs if isinstance(x, str)]
    for key in OUTPUT_OPTIONS:
        out = getattr(args, key, None)
        if isinstance(out, str) and out:
            refuse_inputs(out, inputs, what=f"{_FLAGS[key]} output")
