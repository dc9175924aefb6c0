"""Every --json output carries schema + schema_version and validates against its generated
JSON Schema in schemas/cli/ (drift-tested like the frame schema)."""

from __future__ import annotations

import contextlib
import io
import json
import re
from pathlib import Path

import jsonschema
import pytest
from mares_analyze import json_schemas
from mares_analyze.commands._common import JSON_SCHEMA_VERSION
from mares_analyze.main import main

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "sample_logs"
MCAP, TLOG = str(SAMPLES / "healthy_dive.mcap"), str(SAMPLES / "healthy_dive.tlog")


def test_schema_files_are_up_to_date():
    # the checkout's folder, wherever the package is installed (CI installs it non-editable)
    assert json_schemas.main(["--dir", str(ROOT / "schemas" / "cli")]) == 0, \
        "run: python -m mares_analyze.json_schemas --write"
    on_disk = {p.name for p in (ROOT / "schemas" / "cli").glob("*.schema.json")}
    assert on_disk == {f"{n}.schema.json" for n in [*json_schemas.OUTPUTS, *json_schemas.NESTED]}


@pytest.mark.parametrize("log", ["bow_fault_hover.mcap", "heavy_dead_m7.bin"])
def test_the_verdict_object_validates_against_its_schema(log, capsys):
    """fdi --json verdict_detail (both stages) against schemas/cli/verdict.schema.json."""
    verdict = json.loads((ROOT / "schemas" / "cli" / "verdict.schema.json").read_text())
    assert main(["fdi", str(SAMPLES / log), "--json", "-q"]) == 0
    out = json.loads(capsys.readouterr().out)
    jsonschema.validate(out["verdict_detail"], verdict)
    assert out["verdict_detail"]["events"] and out["verdict_detail"]["kind"] == out["status"] == "fault"
    bad = {**out["verdict_detail"], "kind": "healthy"}
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(bad, verdict)


def test_every_print_json_call_names_a_known_schema():
    names = set()
    for src in (ROOT / "cli" / "commands").glob("*.py"):
        text = src.read_text()
        calls = re.findall(r"print_json\((?:[^()]|\([^()]*\))*?,\s*\"([a-z._]+)\"\)", text, re.S)
        assert text.count("print_json(") - text.count("def print_json(") == len(calls), src.name
        names.update(calls)
    assert names == set(json_schemas.OUTPUTS)


def _json(argv):
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(argv) == 0
    return json.loads(out.getvalue())


@pytest.mark.parametrize("name,argv", [
    ("vehicle", ["vehicle", "--json"]),
    ("sample.list", ["sample", "--list", "--json"]),
    ("fdi", ["fdi", MCAP, "--json"]),
    ("info", ["info", MCAP, "--json"]),
    ("ingest", ["ingest", MCAP, "-o", "{tmp}/f.parquet", "--json"]),
    ("ingest.raw", ["ingest", TLOG, "--raw", "ATTITUDE", "-o", "{tmp}/a.csv", "--json"]),
    ("report", ["report", MCAP, "-o", "{tmp}/r.html", "--json"]),
    ("simulate.replay", ["simulate", MCAP, "--end", "30", "--json"]),
])
def test_output_validates(name, argv, tmp_path):
    d = _json([a.format(tmp=tmp_path) for a in argv])
    assert list(d)[:2] == ["schema", "schema_version"]
    assert (d["schema"], d["schema_version"]) == (f"mares-analyze.{name}", JSON_SCHEMA_VERSION)
    jsonschema.validate(d, json_schemas.schema(name))


def test_any_layout_fdi_output_validates():
    d = _json(["fdi", str(SAMPLES / "heavy_dead_m7.tlog"), "--json"])
    jsonschema.validate(d, json_schemas.schema("fdi.any_layout"))
