"""Machine-readable schema of the standard frame, generated from :data:`COLUMNS`.

``schemas/frame.schema.json`` is a Frictionless Table Schema (https://specs.frictionlessdata.io/table-schema/)
with the unit and sign convention of each field as extra properties. Regenerate with::

    python -m mares_logs.frame.schema --write

``tests/test_frame_schema.py`` fails when the committed file or the README table drifts.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from .columns import COLUMNS, EVENT_COLUMNS, FAMILIES

SCHEMA_PATH = Path(__file__).resolve().parents[2] / "schemas" / "frame.schema.json"


def _field(c) -> dict:
    f: dict = {
        "name": c.name,
        "type": "number" if c.dtype == "float64" else "string",
        "description": c.meaning,
        "unit": c.unit,
        "signConvention": c.sign,
        "symbol": c.symbol,
        "group": c.group,
        "constraints": {"required": c.required},
    }
    if c.bounds is not None:
        f["constraints"]["minimum"], f["constraints"]["maximum"] = c.bounds
    if c.allowed is not None:
        f["constraints"]["enum"] = list(c.allowed)
    return f


def table_schema() -> dict:
    fields = [_field(c) for c in COLUMNS]
    # Table Schema has no field patterns: families go in an extra property, each with the
    # regular expression a column name must match to be a member
    patterns = []
    for fam in FAMILIES:
        f = _field(fam.template)
        f["description"] = fam.template.meaning.replace("'{member}'", "<thruster>")
        f["namePattern"] = fam.pattern
        patterns.append(f)
    return {
        "$comment": "GENERATED from mares_logs/frame/columns.py by `python -m mares_logs.frame.schema "
                    "--write`; do not edit by hand.",
        "title": "mares-logs standard frame",
        "description": "One row per distinct sample time; each signal is empty (NaN) where it was not "
                       "sampled (multi-rate, never forward-filled). Columns prefixed x_ are extensions; "
                       "fieldPatterns declare column families (one column per thruster).",
        "fields": fields,
        "fieldPatterns": patterns,
        "primaryKey": ["t_s"],
        "missingValues": ["", "NaN"],
        "events": {
            "description": "Sparse event table stored beside the data (Parquet metadata)",
            "fields": [{"name": n, "type": "number" if t == "float64" else "string", "description": d}
                       for n, t, d in EVENT_COLUMNS],
        },
    }


def render_json() -> str:
    return json.dumps(table_schema(), indent=2, ensure_ascii=False) + "\n"


def markdown_table() -> str:
    lines = ["| column | symbol | unit | sign | meaning | required |", "|---|---|---|---|---|---|"]
    for c in COLUMNS:
        lines.append(f"| `{c.name}` | {c.symbol} | {c.unit} | {c.sign} | {c.meaning} | "
                     f"{'yes' if c.required else ''} |")
    for fam in FAMILIES:
        c = fam.template
        meaning = c.meaning.replace("'{member}'", "<thruster>")
        lines.append(f"| `{c.name}` (any thruster name `{fam.member_pattern}`) | {c.symbol} | {c.unit} | "
                     f"{c.sign} | {meaning} |  |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--write", action="store_true", help=f"write {SCHEMA_PATH}")
    ap.add_argument("--markdown", action="store_true", help="print the README column table")
    args = ap.parse_args(argv)
    if args.write:
        SCHEMA_PATH.parent.mkdir(parents=True, exist_ok=True)
        SCHEMA_PATH.write_text(render_json(), encoding="utf-8")
        print(f"wrote {SCHEMA_PATH}")
    elif args.markdown:
        print(markdown_table(), end="")
    else:
        print(render_json(), end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
