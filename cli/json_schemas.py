"""JSON Schemas of the ``--json`` outputs (schemas/cli/*.schema.json), generated from OUTPUTS.

Every ``--json`` output is an object starting with ``schema`` ("mares-analyze.NAME") and
``schema_version`` (:data:`mares_analyze.commands._common.JSON_SCHEMA_VERSION`). The schemas
describe each output's top-level keys and their JSON types (a value may be null where the
analysis had nothing to say); nested objects are documented in the README sections of each
command. tests/test_cli_json_schema.py checks the files are up to date and that real outputs
validate.

    python -m mares_analyze.json_schemas --write    # after changing OUTPUTS
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from .commands._common import JSON_SCHEMA_VERSION

#: the repository's schemas/cli when run from a checkout (editable install); with a regular
#: install the package sits in site-packages, so give the folder with --dir (the tests do)
SCHEMA_DIR = Path(__file__).resolve().parent.parent / "schemas" / "cli"

S, I, N, B, A, O = "string", "integer", "number", "boolean", "array", "object"
ANY = ""  # any JSON value (often null)

# name -> (what prints it, {top-level key: JSON type}); keys listed are always present
OUTPUTS: dict[str, tuple[str, dict[str, str]]] = {
    "info": ("mares-analyze info LOG --json", {
        "file": S, "size_bytes": I, "format": S, "clock": S, "notes": A, "start_time_unix_s": N,
        "duration_s": N, "records": I, "decode": O, "partial": B, "tables": A, "channels": A, "mapping": S,
        "mapped": A,
        "not_mapped_columns": O, "unmapped_tables": A, "unmapped_fields": O, "events": I,
        "mapping_notes": A, "dropped": O, "missing_required": A, "ingest_would": S}),
    "ingest": ("mares-analyze ingest LOG -o FRAME --json", {
        "output": S, "format": S, "mapping": S, "notes": A, "rows": I, "duration_s": N, "columns": O,
        "not_mapped": O, "events": I, "decode": O, "time": O}),
    "ingest.raw": ("mares-analyze ingest LOG --raw TABLE -o OUT --json", {
        "output": S, "table": S, "rows": I, "format": S, "notes": A}),
    "fdi": ("mares-analyze fdi LOG --json", {
        "source": S, "status": S, "verdict": S, "events": A, "undecidable": A, "undecidable_fraction": N,
        "delta_max": N, "mode": S, "delta_threshold": N, "decision_threshold": N, "nis": O, "model_fit": O,
        "model_mismatch": B, "verdict_detail": O, "surge_source": S, "warnings": A, "counts": O, "duration_s": N,
        "config_hash": S, "config": O, "trace_path": S}),
    "fdi.any_layout": ("mares-analyze fdi LOG --json, vehicles without a stern/bow pair (one γ per thruster)", {
        "source": S, "status": S, "verdict": S, "vehicle": S, "model_mismatch": B, "mismatch_reasons": A,
        "events": A, "gamma_median_decidable": O, "nis_ratio": N, "nis": O, "verdict_detail": O, "measurements": A,
        "warnings": A, "duration_s": N, "config_hash": S, "trace_path": S}),
    "simulate.replay": ("mares-analyze simulate LOG --json", {
        "source": S, "t0_s": N, "duration_s": N, "start_mode": S, "logged_mode_changes": A,
        "injected_faults": A, "detections": A, "notes": A, "fdi_verdict": S, "model_fit": O, "what_if_refused": S,
        "run": O, "what_if": O, "written": O}),
    "simulate.mission": ("mares-analyze simulate --mission NAME --json", {
        "mission": S, "fault": O, "detection": O, "switch_s": N, "window_s": A, "reading": O, "true_depth": O,
        "logged_reading_peak_to_peak_m": N, "surge_mean_mps": N, "pitch_mean_rad": N,
        "pitch_peak_to_peak_rad": N, "bow_saturated_fraction": N, "written": S}),
    "diagnose.fit_vehicle": ("mares-analyze diagnose LOG --fit-vehicle --json", {
        "source": S, "vehicle": S, "status": S, "reason": S, "span_s": A, "fitted_s": N, "windows": I,
        "dofs": A, "parameters": O, "residual_rms": O, "judgements": A, "warnings": A, "notes": A, "config": S,
        "vehicle_file": ANY}),
    "diagnose": ("mares-analyze diagnose LOG --json", {
        "source": S, "status": S, "reason": S, "findings": A, "parameters": O, "depth_offset_m": N,
        "depth_offset_se_m": N, "depth_offset_note": S, "attribution": O, "improvement": O,
        "improvement_note": S, "warnings": A, "fit_range_s": A, "holdout_range_s": A, "detector_events": A,
        "residual_rms": O, "residual_sigma_ratio": O, "excitation": O, "counts": O, "vehicle_source": S,
        "config": O, "corrected_vehicle_file": S}),
    "report": ("mares-analyze report LOG --json", {
        "path": S, "name": S, "start_utc": S, "duration_s": N, "status": S, "headline": S,
        "faulty_thrusters": A, "peak_delta": N, "threshold": N, "detail": S, "model_fit": O, "config_hash": S,
        "verdict": O, "damaged": B, "damage_count": I, "truncated": B, "damage": A, "model_mismatch": B,
        "analysis_s": N, "write_s": N}),
    "report.fleet": ("mares-analyze report DIR --json", {
        "index": S, "reports": I, "failed": I, "unchanged": I, "results": S, "engine": O, "wall_s": N,
        "trend_warnings": I, "damaged": I, "entries": A}),
    "trends": ("mares-analyze trends OUT --json", {
        "results": S, "page": S, "limit": N, "dives": I, "warnings": A, "trends": A}),
    "thresholds": ("mares-analyze thresholds OUT --false-alarms-per-hour X --json", {
        "config": S, "calibration": O, "delay": O}),
    "view": ("mares-analyze view LOG --json", {
        "recording": S, "entities": O, "spawned": B, "analysis_skipped": S, "status": S, "headline": S,
        "model_mismatch": B, "model_fit": O, "config_hash": S, "verdict": O}),
    "sample": ("mares-analyze sample NAME -o DIR --json", {
        "mission": S, "description": S, "seed": I, "duration_s": N, "control_dt_s": N, "faults": A,
        "events": A, "files": O}),
    "sample.list": ("mares-analyze sample --list --json", {"items": A}),
    "sample.all": ("mares-analyze sample --all -o DIR --json", {"items": A}),
    "vehicle": ("mares-analyze vehicle --json", {
        "name": S, "source": S, "config_hash": S, "dofs": A, "thrusters": A, "mass_matrix": A,
        "thruster_matrix_B": A, "weight_n": N, "buoyancy_n": N, "trim_thrust_n": O,
        "unmonitored_thrusters": A}),
}


#: objects nested in several outputs, with their own schema file: name -> (where, keys, {list key: item keys})
NESTED: dict[str, tuple[str, dict[str, str], dict[str, dict[str, str]]]] = {
    "verdict": ("the FDI stage's verdict (mares_logs/estimation/verdict.py Verdict.to_dict): fdi --json "
                "verdict_detail, report --json and view --json verdict", {
                    "kind": S, "text": S, "stage": S, "events": A, "untrusted_events": A, "undecidable": A,
                    "decidable_fraction": N, "min_decidable_fraction": N, "model_fit": O, "reasons": A,
                    "delta_threshold": N, "peak_delta": N, "peak_delta_t_s": N, "faulty_thrusters": A,
                    "thrusters": A, "vehicle": S, "gamma_median": O},
                {"events": {"thruster": S, "candidates": A, "onset_s": N, "detected_s": N, "identified_s": N,
                            "peak_s": N, "end_s": N, "peak_delta": N, "gamma": N, "gamma_ci95": A,
                            "gamma_others": O, "confidence": N, "note": S},
                 "undecidable": {"start_s": N, "end_s": N, "reason": S}}),
}


def _object(keys: dict[str, str]) -> dict:
    return {"type": "object", "required": list(keys),
            "properties": {k: ({"type": [t, "null"]} if t else {}) for k, t in keys.items()},
            "additionalProperties": True}


def nested_schema(name: str) -> dict:
    where, keys, items = NESTED[name]
    out = {"$schema": "https://json-schema.org/draft/2020-12/schema", "$id": f"mares-analyze.{name}.schema.json",
           "title": where, **_object(keys)}
    out["properties"]["kind"] = {"enum": ["fault", "model_mismatch", "no_fault", "undecidable", "not_analysed"]}
    for k, sub in items.items():
        out["properties"][k] = {"type": "array", "items": _object(sub)}
    out["properties"]["untrusted_events"] = {"type": "array", "items": _object(items["events"])}
    return out


def schema(name: str) -> dict:
    where, keys = OUTPUTS[name]
    props: dict = {"schema": {"const": f"mares-analyze.{name}"},
                   "schema_version": {"const": JSON_SCHEMA_VERSION}}
    for key, typ in keys.items():
        props[key] = {"type": [typ, "null"]} if typ else {}
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "$id": f"mares-analyze.{name}.schema.json",
        "title": f"{where} (schema_version {JSON_SCHEMA_VERSION})",
        "type": "object",
        "required": ["schema", "schema_version", *keys],
        "properties": props,
        "additionalProperties": True,
    }


def render(name: str) -> str:
    obj = nested_schema(name) if name in NESTED else schema(name)
    return json.dumps(obj, indent=2, ensure_ascii=False) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="write or check schemas/cli/*.schema.json")
    ap.add_argument("--write", action="store_true", help="write the files (default: check them)")
    ap.add_argument("--dir", type=Path, default=SCHEMA_DIR, help=f"schema folder (default: {SCHEMA_DIR})")
    args = ap.parse_args(argv)
    stale = []
    for name in [*OUTPUTS, *NESTED]:
        path = args.dir / f"{name}.schema.json"
        if args.write:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(render(name), encoding="utf-8")
        elif not path.exists() or path.read_text(encoding="utf-8") != render(name):
            stale.append(path.name)
    if stale:
        print(f"out of date: {', '.join(stale)} (run python -m mares_analyze.json_schemas --write)")
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
