"""Helpers shared by subcommands: JSON output, progress bars."""

from __future__ import annotations

import json
import math
import sys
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


def print_json(obj: Any) -> None:
    """Strict JSON on stdout (NaN/inf become null)."""
    text = json.dumps(_clean(json.loads(json.dumps(obj, default=_default))), indent=2, ensure_ascii=False)
    sys.stdout.write(text + "\n")


def want_progress(args) -> bool:
    return not getattr(args, "json", False) and not getattr(args, "quiet", False) and sys.stderr.isatty()
