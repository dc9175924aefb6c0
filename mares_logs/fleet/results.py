"""The results dataset: one Parquet dataset in ``OUT/results`` (hive-partitioned by vehicle,
``vehicle=NAME/part-0.parquet``), one row per dive and per monitored thruster.

:data:`COLUMNS` is the one declaration: the Arrow schema (:func:`arrow_schema`), the JSON
description in ``schemas/fleet-results.schema.json`` (:func:`json_schema`, written with
``python -m mares_logs.fleet.results --write``; tests/test_fleet_results.py fails when it
drifts) and the rows the engine writes (:func:`dive_rows`) all come from it. A log that could not
be read or analysed has one row with ``thruster`` empty, ``verdict = "error"`` and ``error``
set, so the dataset counts every dive it was given.

Plain Parquet: pandas (``pd.read_parquet(OUT / "results")``), DuckDB
(``read_parquet('OUT/results/**/*.parquet', hive_partitioning=true)``) and Dask
(``dd.read_parquet``) read it without this project installed.
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

SCHEMA_NAME = "fleet-results"
SCHEMA_VERSION = 1
RESULTS_DIR = "results"
SCHEMA_FILE = Path(__file__).resolve().parents[2] / "schemas" / f"{SCHEMA_NAME}.schema.json"
Z95 = 1.959963984540054


@dataclass(frozen=True)
class Column:
    name: str
    type: str  # "string", "float64", "int64", "bool", "timestamp"
    nullable: bool
    doc: str


COLUMNS: tuple[Column, ...] = (
    Column("vehicle", "string", False, "vehicle name (the vehicle file's); the partition key; 'unknown' for a log "
                                       "that could not be read"),
    Column("log", "string", False, "the log's path or URL as given"),
    Column("log_hash", "string", False, "sha256 of the log's bytes (empty when it could not be read)"),
    Column("start_utc", "timestamp", True, "absolute start of the log (UTC), null when the log has none"),
    Column("duration_s", "float64", True, "duration of the analysed frame [s]"),
    Column("verdict", "string", False, "the dive's verdict kind: fault, model_mismatch, no_fault, undecidable, "
                                       "not_analysed, or error (the log could not be read)"),
    Column("verdict_text", "string", False, "the verdict's one line, as fdi and the report show it"),
    Column("stage", "string", False, "fault-detection stage: pair (stern/bow), any_layout, or empty"),
    Column("events", "int64", False, "fault events on the dive (all thrusters)"),
    Column("thruster", "string", False, "monitored thruster of this row (empty on an error row)"),
    Column("thruster_events", "int64", False, "fault events that name this thruster"),
    Column("gamma_mean", "float64", True, "γ of this thruster, mean over the decidable time (all steps when none "
                                          "is decidable); null when not analysed"),
    Column("gamma_ci95_low", "float64", True, "lower end of the 95 % interval of γ: gamma_mean − 1.96 σ, σ the "
                                              "filter's posterior standard deviation of γ (median over the "
                                              "decidable time)"),
    Column("gamma_ci95_high", "float64", True, "upper end of that interval: gamma_mean + 1.96 σ"),
    Column("gamma_sd", "float64", True, "σ above: the filter's posterior standard deviation of γ, median over the "
                                        "decidable time"),
    Column("gamma_trend_per_h", "float64", True, "trend of γ within the dive: least-squares slope of γ against "
                                                 "time over the decidable time [1/h]"),
    Column("nis_ratio", "float64", True, "mean NIS/dof of the filter (the verdict's model-fit figure; 1 = "
                                         "consistent)"),
    Column("decidable_fraction", "float64", True, "share of the dive that could be judged"),
    Column("undecidable_fraction", "float64", True, "share of the dive that could not be judged (1 − "
                                                    "decidable_fraction)"),
    Column("peak_delta", "float64", True, "largest fault measure δ over the decidable time"),
    Column("delta_threshold", "float64", True, "the detector's δ threshold used"),
    Column("config_hash", "string", False, "the FDI stage's configuration hash (analysis + vehicle), as fdi prints"),
    Column("run_hash", "string", False, "hash of the run's options (analysis, vehicle, mapping files' content, "
                                        "flags, project version): with log_hash the cache key"),
    Column("project_version", "string", False, "mares-logs version that wrote the row"),
    Column("error", "string", False, "why the log could not be read or analysed (empty otherwise)"),
    Column("input_damaged", "bool", True, "the ingest skipped or dropped something (corrupt records, bad "
                                          "timestamps, impossible samples, a truncated file): never a clean dive"),
    Column("input_damage_count", "int64", True, "records skipped as corrupt + the largest per-signal count of bad "
                                                "timestamps + impossible samples dropped (ingest.damage)"),
    Column("input_truncated", "bool", True, "reading stopped before the end of the file"),
)
NAMES = tuple(c.name for c in COLUMNS)


def arrow_schema():
    import pyarrow as pa

    types = {"string": pa.string(), "float64": pa.float64(), "int64": pa.int64(), "bool": pa.bool_(),
             "timestamp": pa.timestamp("us", tz="UTC")}
    return pa.schema([pa.field(c.name, types[c.type], nullable=c.nullable) for c in COLUMNS])


def json_schema() -> dict[str, Any]:
    """The dataset's documented schema (one row), generated from :data:`COLUMNS`."""
    js = {"string": {"type": "string"}, "float64": {"type": "number"}, "int64": {"type": "integer"},
          "bool": {"type": "boolean"}, "timestamp": {"type": "string", "format": "date-time"}}
    props = {}
    for c in COLUMNS:
        p = dict(js[c.type])
        if c.nullable:
            p["type"] = [p["type"], "null"]
        props[c.name] = {**p, "description": c.doc, "x-parquet-type": c.type}
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", "$id": f"mares-logs/{SCHEMA_NAME}",
            "title": "mares-logs fleet results dataset: one row per dive and per thruster",
            "description": ("Parquet dataset OUT/results/vehicle=NAME/*.parquet written by "
                            "`mares-analyze report DIR -o OUT`; generated from mares_logs/fleet/results.py COLUMNS"),
            "x-schema-version": SCHEMA_VERSION, "x-partitioning": ["vehicle"],
            "type": "object", "additionalProperties": False, "required": list(NAMES), "properties": props}


def _f(x) -> float | None:
    return float(x) if x is not None and math.isfinite(float(x)) else None


def _gamma_block(fdi) -> tuple[tuple[str, ...], np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(thruster names, t, γ (T, M), posterior σ of γ (T, M), decidable mask) of either stage."""
    tr = fdi.trace
    names = tuple(getattr(tr, "thrusters", ("stern", "bow")))
    sd = np.sqrt(np.clip(np.diagonal(tr.p_gamma, axis1=1, axis2=2), 0.0, None))
    return names, np.asarray(tr.t, float), np.asarray(tr.gamma, float), sd, np.asarray(fdi.detection.decidable, bool)


def dive_rows(res, *, log: str, log_hash: str, run_hash: str, version: str) -> list[dict[str, Any]]:
    """The rows of one analysed dive (a :class:`~mares_logs.pipeline.PipelineResult`)."""
    v = res.verdict
    meta = res.frame.meta
    start = meta.start_time_unix_s
    t = res.frame.t if hasattr(res.frame, "t") else None
    duration = float(t[-1] - t[0]) if t is not None and len(t) > 1 else None
    base = {"vehicle": v.vehicle or getattr(res.vehicle, "name", "") or "unknown", "log": log, "log_hash": log_hash,
            "start_utc": start, "duration_s": duration, "verdict": v.kind, "verdict_text": v.text,
            "stage": v.stage, "events": len(v.events), "nis_ratio": _f(v.model_fit.nis_ratio),
            "decidable_fraction": _f(v.decidable_fraction),
            "undecidable_fraction": _f(1.0 - v.decidable_fraction) if _f(v.decidable_fraction) is not None else None,
            "peak_delta": _f(v.peak_delta), "delta_threshold": _f(v.delta_threshold),
            "config_hash": res.fdi.config_hash if res.fdi is not None else "", "run_hash": run_hash,
            "project_version": version, "error": ""}
    from ..ingest.damage import damage_summary

    dmg = damage_summary(meta.ingest_report or {})
    base.update({"input_damaged": dmg["damaged"], "input_damage_count": int(dmg["damage_count"]),
                 "input_truncated": dmg["truncated"]})
    if res.fdi is None:
        return [{**base, "thruster": "", "thruster_events": 0, "gamma_mean": None, "gamma_ci95_low": None,
                 "gamma_ci95_high": None, "gamma_sd": None, "gamma_trend_per_h": None,
                 "error": "" if v.kind == "not_analysed" else "no fault-detection result"}]
    names, tt, g, sd, dec = _gamma_block(res.fdi)
    use = dec if dec.any() else np.isfinite(g).all(axis=1)
    rows = []
    for i, name in enumerate(names):
        gi, si = g[use, i], sd[use, i]
        mean = _f(np.nanmean(gi)) if gi.size else None
        s = _f(np.nanmedian(si)) if si.size else None
        slope = None
        if gi.size >= 3 and np.ptp(tt[use]) > 0:
            slope = _f(np.polyfit(tt[use] / 3600.0, gi, 1)[0])
        rows.append({**base, "thruster": name, "thruster_events": sum(e.thruster == name for e in v.events),
                     "gamma_mean": mean, "gamma_sd": s,
                     "gamma_ci95_low": None if mean is None or s is None else mean - Z95 * s,
                     "gamma_ci95_high": None if mean is None or s is None else mean + Z95 * s,
                     "gamma_trend_per_h": slope})
    return rows


def error_row(*, log: str, log_hash: str, run_hash: str, version: str, error: str) -> dict[str, Any]:
    """The one row of a log that could not be read or analysed."""
    row = dict.fromkeys(NAMES)
    row.update({"vehicle": "unknown", "log": log, "log_hash": log_hash, "verdict": "error", "verdict_text": error,
                "stage": "", "events": 0, "thruster": "", "thruster_events": 0, "config_hash": "",
                "run_hash": run_hash, "project_version": version, "error": error})
    return row


def write_results(rows: list[dict[str, Any]], out_dir: str | Path) -> Path:
    """Write ``rows`` as the dataset ``out_dir/results`` (replacing the previous one)."""
    import datetime as _dt

    import pyarrow as pa
    import pyarrow.dataset as ds

    target = Path(out_dir) / RESULTS_DIR
    if target.exists():
        shutil.rmtree(target)
    cols: dict[str, list] = {n: [] for n in NAMES}
    for r in rows:
        for n in NAMES:
            val = r.get(n)
            if n == "start_utc" and val is not None:
                val = _dt.datetime.fromtimestamp(float(val), _dt.UTC)
            cols[n].append(val)
    table = pa.Table.from_pydict(cols, schema=arrow_schema())
    part = ds.partitioning(pa.schema([pa.field("vehicle", pa.string())]), flavor="hive")
    ds.write_dataset(table, target, format="parquet", partitioning=part,
                     basename_template="part-{i}.parquet", existing_data_behavior="overwrite_or_ignore")
    return target


def read_results(out_dir: str | Path):
    """The dataset as a pandas DataFrame (columns in :data:`NAMES` order)."""
    import pandas as pd

    from ..errors import InputError

    target = Path(out_dir) / RESULTS_DIR
    if not target.is_dir():
        raise InputError(f"{out_dir}: no results dataset ({RESULTS_DIR}/); run `mares-analyze report DIR -o "
                         f"{out_dir}` first")
    df = pd.read_parquet(target)
    df["vehicle"] = df["vehicle"].astype(str)
    return df[list(NAMES)]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="write or check schemas/fleet-results.schema.json")
    ap.add_argument("--write", action="store_true")
    a = ap.parse_args(argv)
    text = json.dumps(json_schema(), indent=2, ensure_ascii=False) + "\n"
    if a.write:
        SCHEMA_FILE.write_text(text, encoding="utf-8")
        print(f"wrote {SCHEMA_FILE}")
        return 0
    same = SCHEMA_FILE.exists() and SCHEMA_FILE.read_text(encoding="utf-8") == text
    print("up to date" if same else f"{SCHEMA_FILE} is out of date: run with --write")
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
