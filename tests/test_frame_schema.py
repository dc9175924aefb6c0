"""The committed schema and README table are generated from the column declaration."""

from __future__ import annotations

import json

from mares_logs.frame.columns import COLUMNS
from mares_logs.frame.schema import SCHEMA_PATH, markdown_table, render_json


def test_committed_schema_matches_code():
    assert SCHEMA_PATH.exists(), "run: python -m mares_logs.frame.schema --write"
    assert SCHEMA_PATH.read_text(encoding="utf-8") == render_json(), \
        "schemas/frame.schema.json drifted from mares_logs/frame/columns.py; regenerate it"


def test_schema_lists_every_column():
    names = [f["name"] for f in json.loads(render_json())["fields"]]
    assert names == [c.name for c in COLUMNS]


def test_readme_table_matches_code(repo):
    readme = (repo / "README.md").read_text(encoding="utf-8")
    assert markdown_table() in readme, \
        "README column table drifted: paste `python -m mares_logs.frame.schema --markdown`"


def test_thruster_family_members_resolve_and_validate():
    import numpy as np
    import pandas as pd

    from mares_logs.frame import COLUMN_BY_NAME, Frame, FrameMeta
    from mares_logs.frame.validate import problems

    assert "thrust_m3_n" in COLUMN_BY_NAME and COLUMN_BY_NAME["thrust_m3_n"].unit == "N"
    assert COLUMN_BY_NAME["thrust_m3_raw"].bounds is None
    assert COLUMN_BY_NAME["thrust_stern_n"].symbol == "f_s"  # MARES members keep their declaration
    assert "thrust_M3_n" not in COLUMN_BY_NAME and "thrust__n" not in COLUMN_BY_NAME
    assert list(COLUMN_BY_NAME) == [c.name for c in COLUMNS]  # iteration: declared columns only
    data = pd.DataFrame({"t_s": [0.0, 1.0], "depth_m": [1.0, 1.1], "thrust_m3_n": [1.0, np.nan],
                         "thrust_m3_raw": [1600.0, np.nan], "thrust_m3_n_x": [0.0, 0.0]})
    found = problems(Frame(data, meta=FrameMeta()))
    assert len(found) == 1 and "unknown column 'thrust_m3_n_x'" in found[0]
    schema = json.loads(render_json())
    assert {p["name"] for p in schema["fieldPatterns"]} == {"thrust_<thruster>_n", "thrust_<thruster>_raw"}
