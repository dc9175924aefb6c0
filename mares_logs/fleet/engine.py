"""The fleet engine: one Dask task per log, gathered as they finish (docs/fleet.md).

``report DIR -o OUT`` runs here. Each log is one task (:func:`analyse_one`): it reads the log
(a local path or any fsspec URL the workers can open), hashes its bytes, and when the hash and
the run's option hash match the cache in ``OUT/cache`` it returns at once ("unchanged");
otherwise it runs :func:`mares_logs.pipeline.run_pipeline`, renders the report (returned as
bytes, so workers need no access to ``OUT``), the results rows (:mod:`.results`) and the
decision statistic the threshold calibration reads (δ and the decidable mask, :mod:`.thresholds`).
Any error of a log, or of the worker that ran it, becomes that log's one-line error; the others
go on. The client writes the reports, the cache, ``OUT/results`` and the index.

Where it runs: ``scheduler`` (an address) → that cluster; else ``jobs`` > 1 and more than one log
→ a :class:`distributed.LocalCluster` of ``jobs`` single-threaded worker processes (default: all
cores); else in this process, one log after the other.
"""

from __future__ import annotations

import hashlib
import io
import json
import logging
import os
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .. import __version__
from ..errors import InputError, MaresError

CACHE_DIR = "cache"
MANIFEST = "manifest.json"
STATS_DIR = "stats"
OPTION_FILES = ("vehicle", "analysis", "mapping", "report_settings")


def is_url(s: str | Path) -> bool:
    return "://" in str(s)


def list_logs(source: str | Path) -> list[str]:
    """The logs under ``source`` (a folder or an fsspec URL of one), recursively, sorted; hidden skipped."""
    from ..report.fleet import LOG_SUFFIXES, find_logs

    if not is_url(source):
        return [str(p) for p in find_logs(source)]
    import fsspec

    try:
        fs, root = fsspec.core.url_to_fs(str(source))
        found = fs.find(root)
    except Exception as exc:  # noqa: BLE001 - any backend's error, as one line
        raise InputError(f"{source}: cannot list ({exc.__class__.__name__}: {exc})") from None
    out = []
    for p in found:
        rel = p[len(root):].lstrip("/") if p.startswith(root) else p
        if Path(p).suffix.lower() in LOG_SUFFIXES and not any(x.startswith(".") for x in rel.split("/")):
            out.append(p if "://" in p else fs.unstrip_protocol(p))
    return sorted(out)


def run_hash(opts: dict[str, Any]) -> str:
    """Hash of what the analysis of a log depends on besides its bytes: the option values, the
    content of the files they name (analysis, vehicle, mapping, report settings) and the version."""
    h = hashlib.sha256(__version__.encode())
    for k in sorted(opts):
        v = opts[k]
        h.update(f"{k}={json.dumps(v, sort_keys=True, default=str)};".encode())
        if k in OPTION_FILES and v is not None and Path(str(v)).is_file():
            h.update(Path(str(v)).read_bytes())
    return h.hexdigest()[:16]


def log_key(log: str) -> str:
    return hashlib.sha256(log.encode()).hexdigest()[:20]


def _fetch(log: str, tmp: str) -> tuple[Path, str]:
    """(local path, sha256) of the log: read once, hashed while read."""
    h = hashlib.sha256()
    if not is_url(log):
        from ..paths import open_input_file

        p = Path(log)
        fh, left = open_input_file(p, what="log file")  # a FIFO in the folder is refused, not waited on
        with fh:
            while left > 0 and (block := fh.read(min(1 << 20, left))):
                h.update(block)
                left -= len(block)
        return p, h.hexdigest()
    import fsspec

    local = Path(tmp) / Path(log.split("://", 1)[1]).name
    with fsspec.open(log, "rb") as src, local.open("wb") as dst:
        while block := src.read(1 << 20):
            h.update(block)
            dst.write(block)
    return local, h.hexdigest()


def _summary(res, inputs) -> dict[str, Any]:
    """What the index shows of a log, without writing its report."""
    v = res.verdict
    t = res.frame.t
    start = res.frame.meta.start_time_unix_s
    import datetime as _dt

    return {"path": "", "name": Path(str(res.path)).name,
            "start_utc": _dt.datetime.fromtimestamp(start, _dt.UTC).strftime("%Y-%m-%d %H:%M:%S") if start else "",
            "duration_s": float(t[-1] - t[0]) if len(t) > 1 else 0.0, "status": v.kind, "headline": v.text,
            "faulty_thrusters": v.faulty_thrusters, "peak_delta": v.peak_delta, "threshold": v.delta_threshold,
            "detail": "", "model_fit": v.model_fit.to_dict() if res.fdi is not None else None,
            "config_hash": res.fdi.config_hash if res.fdi is not None else "", "verdict": v.to_dict(),
            **inputs.damage}


def analyse_one(log: str, opts: dict[str, Any], rhash: str, cached_hash: str = "", report: bool = True
                ) -> dict[str, Any]:
    """The task of one log (runs on a worker). Returns a plain dict: ``status`` "unchanged",
    "done" (with summary, rows, report HTML bytes, statistic) or "error" (with ``error``)."""
    from ..fleet.results import dive_rows, error_row

    t0 = time.perf_counter()
    out: dict[str, Any] = {"log": log, "log_hash": "", "status": "error", "error": ""}
    try:
        with tempfile.TemporaryDirectory(prefix="mares-fleet-") as tmp:
            try:
                local, digest = _fetch(log, tmp)
            except OSError as exc:
                raise InputError(f"{log}: cannot read ({exc.strerror or exc})") from None
            out["log_hash"] = digest
            if cached_hash and cached_hash == digest:
                out["status"] = "unchanged"
                return out
            from ..pipeline import run_pipeline
            from ..report.pipeline import report_inputs
            from ..report.settings import load_report_settings

            popts = {k: v for k, v in opts.items() if k != "report_settings"}
            res = run_pipeline(local, **popts)
            inputs = report_inputs(res, load_report_settings(opts.get("report_settings")))
            if report:
                from ..report import templates
                from ..report.html import write_report

                html_path = Path(tmp) / "report.html"
                out["summary"] = write_report(inputs, html_path, plotly_src=templates.PLOTLY_FILE).to_dict()
                out["html"] = html_path.read_bytes()
            else:
                out["summary"] = _summary(res, inputs)
            out["summary"]["path"] = log
            out["rows"] = dive_rows(res, log=log, log_hash=digest, run_hash=rhash, version=__version__)
            if res.fdi is not None:
                import numpy as np

                det = res.fdi.detection
                buf = io.BytesIO()
                np.savez_compressed(buf, t=np.asarray(det.t if hasattr(det, "t") else res.fdi.trace.t, float),
                                    delta=np.asarray(det.delta, np.float32),
                                    decidable=np.asarray(det.decidable, bool),
                                    stage=np.array(res.verdict.stage), verdict=np.array(res.verdict.kind))
                out["stats"] = buf.getvalue()
            out["status"] = "done"
    except MaresError as exc:
        out["error"] = str(exc)
    except Exception as exc:  # noqa: BLE001 - a bug in a stage must not stop the other logs
        out["error"] = f"internal error: {exc.__class__.__name__}: {exc}"
    if out["status"] == "error":
        out["rows"] = [error_row(log=log, log_hash=out["log_hash"], run_hash=rhash, version=__version__,
                                 error=out["error"])]
    out["seconds"] = time.perf_counter() - t0
    return out


@dataclass
class Engine:
    """Where the tasks ran: "serial", "local" (a LocalCluster this run started) or "scheduler"."""

    kind: str
    workers: int
    address: str = ""
    client: Any = field(default=None, repr=False)
    cluster: Any = field(default=None, repr=False)

    def close(self) -> None:
        if self.client is not None and self.kind == "local":
            self.client.close()
            self.cluster.close()

    def to_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "workers": self.workers, "address": self.address}


def start_engine(jobs: int | None, n_tasks: int, scheduler: str | None = None, client: Any = None,
                 force_cluster: bool = False) -> Engine:
    """The engine for ``n_tasks`` logs (see the module docstring; ``force_cluster``: a local
    cluster even for one worker or one log, as the benchmark measures it)."""
    if client is not None:
        return Engine("scheduler", len(client.scheduler_info().get("workers", {})), str(client.scheduler.address),
                      client)
    if scheduler:
        from distributed import Client

        try:
            c = Client(scheduler, timeout="10s")
        except Exception as exc:  # noqa: BLE001 - OSError, TimeoutError, ValueError for a bad address
            raise InputError(f"--scheduler {scheduler}: cannot connect ({exc.__class__.__name__}: {exc})") from None
        return Engine("scheduler", len(c.scheduler_info().get("workers", {})), scheduler, c)
    jobs = max(1, jobs or os.cpu_count() or 1)
    if (jobs == 1 or n_tasks <= 1) and not force_cluster:
        return Engine("serial", 1)
    from distributed import Client, LocalCluster

    n = max(1, min(jobs, n_tasks))
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None, host="127.0.0.1",
                           silence_logs=logging.ERROR)
    return Engine("local", n, cluster.scheduler_address, Client(cluster), cluster)


def run_tasks(engine: Engine, tasks: list[tuple[str, str]], opts: dict[str, Any], rhash: str, report: bool,
              on_result: Callable[[dict[str, Any]], None]) -> None:
    """Run ``tasks`` [(log, cached log hash)] on ``engine``, ``on_result`` as each finishes."""
    if engine.kind == "serial":
        for log, cached in tasks:
            on_result(analyse_one(log, opts, rhash, cached, report))
        return
    from distributed import as_completed

    futures = {engine.client.submit(analyse_one, log, opts, rhash, cached, report, pure=False, key=f"log-{i}-"
                                    + log_key(log)): log for i, (log, cached) in enumerate(tasks)}
    for fut in as_completed(futures):
        log = futures[fut]
        try:
            res = fut.result()
        except Exception as exc:  # noqa: BLE001 - the worker died (memory, crash): this log's error
            from ..fleet.results import error_row

            err = f"{log}: worker failed: {exc.__class__.__name__}: {exc}"
            res = {"log": log, "log_hash": "", "status": "error", "error": err, "seconds": 0.0,
                   "rows": [error_row(log=log, log_hash="", run_hash=rhash, version=__version__, error=err)]}
        fut.release()
        on_result(res)


def load_manifest(out_dir: Path) -> dict[str, Any]:
    p = out_dir / CACHE_DIR / MANIFEST
    if not p.is_file():
        return {}
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise InputError(f"{p}: unreadable cache ({exc}); delete it to re-run every log") from None
    return data.get("logs", {}) if isinstance(data, dict) else {}


def save_manifest(out_dir: Path, logs: dict[str, Any], meta: dict[str, Any]) -> None:
    from ..outputs import write_text

    p = out_dir / CACHE_DIR / MANIFEST
    p.parent.mkdir(parents=True, exist_ok=True)
    write_text(p, json.dumps({"version": __version__, **meta, "logs": logs}, default=_json_default) + "\n",
               what="fleet cache")


def _json_default(o):
    import numpy as np

    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)
