"""Entry point of ``mares-analyze``.

Exit codes (also in README.md):
  0  success
  1  analysis failure (the input was read, the analysis could not complete)
  2  usage or input error (bad arguments, missing or unreadable file, invalid config)
  3  fdi/report --fail-on fault: a thruster fault was found
  4  fdi/report --fail-on mismatch: the vehicle model does not fit the log (model mismatch)
  5  fdi/report --fail-on undecidable: the log could not be judged

Errors are printed as one line on stderr; ``--verbose`` adds the traceback.
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import re
import sys
import traceback

from mares_logs import __version__
from mares_logs.errors import MaresError
from mares_logs.outputs import check_command_outputs

from . import commands

EXIT_OK, EXIT_ANALYSIS, EXIT_INPUT = 0, 1, 2

DESCRIPTION = """\
Offline analysis of AUV dive logs: ingest MCAP / MAVLink (.tlog) / DataFlash (.bin) logs
into a standard frame, estimate thruster loss of effectiveness with an EKF, detect and
identify vertical-thruster faults, replay controllers, and write post-dive reports.
"""

EPILOG = """\
exit codes: 0 ok, 1 analysis failure, 2 usage or input error;
  with fdi/report --fail-on: 3 fault found, 4 model mismatch, 5 undecidable.
Run 'mares-analyze COMMAND --help' for the options of one command.
"""


def _command_modules():
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda i: i.name):
        if info.name.startswith("_"):
            continue
        mod = importlib.import_module(f"{commands.__name__}.{info.name}")
        if hasattr(mod, "register"):
            yield mod


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="mares-analyze", description=DESCRIPTION, epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"mares-analyze {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    mods = list(_command_modules())
    mods.sort(key=lambda m: getattr(m, "ORDER", 50))
    for mod in mods:
        p = mod.register(sub)
        p.add_argument("-v", "--verbose", action="store_true", default=argparse.SUPPRESS,
                       help="show tracebacks on errors")
    return parser


def _silence_stdout() -> None:
    """Point stdout at /dev/null so the interpreter's final flush does not raise again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass


def one_line(message: str) -> str:
    """An error message as one printable line: a message quoting damaged input (a library's
    error text, a schema with NUL bytes and newlines in it) must not break the one-line contract."""
    return re.sub(r"\s*[\x00-\x1f\x7f]+\s*", " ", message).strip()


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse: 0 for --help/--version, 2 for usage errors
        return int(exc.code or 0)
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_INPUT
    try:
        check_command_outputs(args)  # -o / --trace never onto an input (exit 2)
        rc = int(args.func(args) or 0)
        sys.stdout.flush()  # a closed pipe shows here, not in the interpreter's exit
        return rc
    except MaresError as exc:
        if getattr(args, "verbose", False):
            traceback.print_exc()
        print(f"mares-analyze: error: {one_line(str(exc))}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("mares-analyze: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # 'mares-analyze info LOG | head -1': the reader left, stop quietly
        _silence_stdout()
        return 141  # 128 + SIGPIPE, as for other tools cut off by a pipe
    except Exception as exc:  # a bug: still one line unless --verbose
        if getattr(args, "verbose", False):
            traceback.print_exc()
        print(f"mares-analyze: internal error: {exc.__class__.__name__}: {one_line(str(exc))} "
              "(re-run with --verbose for the traceback)", file=sys.stderr)
        return EXIT_ANALYSIS


if __name__ == "__main__":
    raise SystemExit(main())
