"""Helpers shared by subcommands: JSON output, progress bars, --fail-on exit codes, the fleet OUT folder."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Any


def _default(o: Any):
    import numpy as np  # only here: the CLI must start without numpy (tests/test_cli_startup.py)

    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.floating):
        return None if not math.isfinite(float(o)) else float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    if hasattr(o, "to_dict"):
        return o.to_dict()
    return str(o)


def _clean(o: Any):
    if isinstance(o, float) and not math.isfinite(o):
        return None
    if isinstance(o, dict):
        return {k: _clean(v) for k, v in o.items()}
    if isinstance(o, list | tuple):
        return [_clean(v) for v in o]
    return o


# Every --json output is an object that starts with "schema" (mares-analyze.COMMAND[.VARIANT]) and
# "schema_version"; bump JSON_SCHEMA_VERSION when a key is renamed or removed or changes meaning
# (adding keys does not); schemas/cli/*.schema.json describe the envelopes (README "JSON output").
JSON_SCHEMA_VERSION = 1


def print_json(obj: Any, schema: str) -> None:
    """Strict JSON on stdout (NaN/inf become null), as an object with ``schema`` and
    ``schema_version`` first; a list is given under ``items``."""
    body = obj if isinstance(obj, dict) else {"items": obj}
    head = {"schema": f"mares-analyze.{schema}", "schema_version": JSON_SCHEMA_VERSION}
    clash = head.keys() & body.keys()
    if clash:
        raise RuntimeError(f"--json output of {schema} has its own {sorted(clash)}")
    obj = {**head, **body}
    text = json.dumps(_clean(json.loads(json.dumps(obj, default=_default))), indent=2, ensure_ascii=False)
    sys.stdout.write(text + "\n")


def want_progress(args) -> bool:
    return not getattr(args, "json", False) and not getattr(args, "quiet", False) and sys.stderr.isatty()


# --fail-on: exit codes for automation (README "Exit codes"; main.EPILOG)
EXIT_FAULT, EXIT_MISMATCH, EXIT_UNDECIDABLE = 3, 4, 5
FAIL_ON_CODES = {"fault": EXIT_FAULT, "mismatch": EXIT_MISMATCH, "undecidable": EXIT_UNDECIDABLE}
# verdict status (FdiResult.status, report Verdict.status) -> --fail-on word
_STATUS_WORD = {"fault": "fault", "model_mismatch": "mismatch", "undecidable": "undecidable",
                "not_analysed": "undecidable"}


def _fail_words(text: str) -> list[str]:
    import argparse

    words = [w.strip() for w in text.split(",") if w.strip()]
    bad = [w for w in words if w not in FAIL_ON_CODES]
    if bad or not words:
        raise argparse.ArgumentTypeError(f"{text!r}: expected one or more of {', '.join(FAIL_ON_CODES)} "
                                         "(comma-separated)")
    return words


def add_fail_on(p) -> None:
    p.add_argument("--fail-on", action="append", type=_fail_words, default=[], metavar="WHAT",
                   help="exit non-zero when the verdict is WHAT: fault (exit 3), mismatch (model mismatch, "
                        "exit 4), undecidable (exit 5); comma-separated or repeated, e.g. "
                        "--fail-on fault,mismatch")


def fail_on_code(args, statuses) -> int:
    """The --fail-on exit code for these verdict statuses (0 when none is asked for). With several
    logs, the most serious verdict found wins: fault, then mismatch, then undecidable."""
    asked = {w for ws in getattr(args, "fail_on", []) or [] for w in ws}
    found = {_STATUS_WORD.get(s) for s in statuses} & asked
    for word, code in FAIL_ON_CODES.items():  # in order of seriousness
        if word in found:
            return code
    return 0


_FLEET_OUT = "the output folder of `mares-analyze report DIR -o OUT`"


def add_fleet_output_folder(p) -> None:
    """The OUT argument of the commands that read a fleet run's results (trends, thresholds)."""
    p.add_argument("out", metavar="OUT", help=_FLEET_OUT)


def fleet_output_folder(args) -> Path:
    """``args.out`` as a folder, or a one-line InputError (exit 2) saying what was expected."""
    from mares_logs.errors import InputError

    out = Path(args.out)
    if not out.is_dir():
        raise InputError(f"{out}: not a folder (give {_FLEET_OUT})")
    return out
