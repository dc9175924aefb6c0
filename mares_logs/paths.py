"""Checking an input path before opening it: one-line errors that say what is wrong.

``open()`` on a FIFO blocks until a writer appears (forever, for a log someone named by
mistake), and ``Path.exists()`` is False for a symlink loop, so "no such file" would be
reported for a file that is there. :func:`check_input_file` stats the path first;
:func:`open_input_file` also opens it without blocking and checks the open descriptor (a path
swapped for a FIFO or a device in between is refused too), and gives the size at opening, so
that a reader stops there: ``--format tlog /dev/zero`` or a log still being written can never
be read forever."""

from __future__ import annotations

import errno
import os
import stat
from pathlib import Path
from typing import BinaryIO

from .errors import InputError

_KINDS = ((stat.S_ISFIFO, "a FIFO (named pipe)"), (stat.S_ISSOCK, "a socket"),
          (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"))


def check_input_file(path: str | os.PathLike, *, error: type[InputError] = InputError,
                     what: str = "file", allow_dir: bool = False) -> Path:
    """``path`` as a :class:`Path` if it is a readable regular file (or a folder, with
    ``allow_dir``); otherwise ``error`` naming the path and the reason."""
    p = Path(path)
    try:
        st = os.stat(p)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise error(f"{p}: symlink loop (too many levels of symbolic links)") from None
        if exc.errno == errno.ENOENT and os.path.islink(p):
            raise error(f"{p}: broken symlink (points to {os.readlink(p)}, which does not exist)") from None
        if exc.errno in (errno.ENOENT, errno.ENOTDIR):
            raise error(f"{p}: no such file" + (" or directory" if allow_dir else "")) from None
        raise error(f"{p}: cannot read ({exc.strerror or exc})") from None
    except ValueError as exc:  # e.g. an embedded NUL byte
        raise error(f"{p!s}: invalid path ({exc})") from None
    if stat.S_ISDIR(st.st_mode):
        if allow_dir:
            return p
        raise error(f"{p}: is a directory, expected a {what}")
    if not stat.S_ISREG(st.st_mode):
        raise error(_not_regular(p, st.st_mode, what))
    if not os.access(p, os.R_OK):
        raise error(f"{p}: permission denied")
    return p


def _not_regular(p: Path, mode: int, what: str) -> str:
    kind = next((k for test, k in _KINDS if test(mode)), "not a regular file")
    return f"{p}: is {kind}, not a regular file; give the {what} itself"


def open_input_file(path: str | os.PathLike, *, error: type[InputError] = InputError,
                    what: str = "file") -> tuple[BinaryIO, int]:
    """``(binary file, its size when opened)`` for a readable regular file, else ``error``
    naming the path and the reason. Read at most that many bytes: what is appended while
    reading (a log still being written) is not part of this read."""
    p = check_input_file(path, error=error, what=what)
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(p, flags)  # O_NONBLOCK: a FIFO put there since the check does not block
    except OSError as exc:
        raise error(f"{p}: cannot read ({exc.strerror or exc})") from None
    st = os.fstat(fd)
    if not stat.S_ISREG(st.st_mode):
        os.close(fd)
        raise error(_not_regular(p, st.st_mode, what))
    os.set_blocking(fd, True)
    return os.fdopen(fd, "rb"), st.st_size


def read_input_file(path: str | os.PathLike, *, error: type[InputError] = InputError,
                    what: str = "file") -> bytes:
    """The bytes of a readable regular file, up to the size it had when opened
    (:func:`open_input_file`)."""
    fh, size = open_input_file(path, error=error, what=what)
    try:
        with fh:
            return fh.read(size)
    except OSError as exc:
        raise error(f"{Path(path)}: cannot read ({exc.strerror or exc})") from None
