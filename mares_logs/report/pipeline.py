"""Run the stages in order for one log and collect what the report shows.

This is what ``mares-analyze report`` and ``view`` call (a notebook can too): ingest
(:func:`mares_logs.ingest.open_log`, or a saved frame), then, when the frame has the
channels fault detection needs, the whole fault-detection stage
(:func:`mares_logs.pipeline.run_pipeline`: EKF replay, detector and the model-fit check whose
verdict the report renders). Nothing is computed here beyond calling those stages: a log that
cannot be analysed still gets a report that says why.
"""

from __future__ import annotations

import datetime as _dt
from pathlib import Path
from typing import Any

from .. import config as _config
from ..pipeline import PipelineResult, run_pipeline
from .inputs import ReportInputs, RunProvenance
from .settings import ReportSettings, load_report_settings


def report_inputs(res: PipelineResult, settings: ReportSettings, command: str = "") -> ReportInputs:
    """The report's inputs from the pipeline's typed results (nothing recomputed)."""
    cfg, vp, fdi = res.analysis, res.vehicle, res.fdi
    effective: dict[str, Any] = {"analysis_file": cfg.source, "detector": _config.to_dict(cfg.detector)}
    if fdi is not None:
        effective.update(fdi.trace.config)
        effective["fdi_config_hash"] = fdi.config_hash
    else:
        effective.update({"ekf": _config.to_dict(cfg.ekf), "vehicle": _config.to_dict(vp)})
    effective["report"] = _config.to_dict(settings)
    # the configuration hash is the FDI stage's own (what fdi and fdi --json print), never the
    # hash of this page's settings; without an FDI result, that of the analysis + vehicle
    h = fdi.config_hash if fdi is not None else _config.config_hash(
        {"analysis": _config.to_dict(cfg), "vehicle": _config.to_dict(vp)})
    prov = RunProvenance.for_log(
        res.path, config_hash=h, vehicle_hash=_config.config_hash(vp),
        created_utc=_dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M:%S"), command=command)
    return ReportInputs(frame=res.frame, ingest_report=res.ingest_report, fdi=fdi,
                        analysis_skipped=res.analysis_skipped, comparison=res.replay, diagnosis=res.diagnosis,
                        skipped=dict(res.skipped), config=effective, provenance=prov, settings=settings)


def analyze_log(path: str | Path, *, vehicle: str | Path | None = None, analysis: str | Path | None = None,
                mapping: str | Path | None = None, report_settings: str | Path | None = None,
                compare: bool = False, diagnose: bool = False, progress=None,
                command: str = "", format: str | None = None, decoder_options: dict | None = None,
                params: dict | None = None, start: str | float | None = None,
                end: str | float | None = None) -> ReportInputs:
    """:func:`mares_logs.pipeline.run_pipeline` on ``path``, as the report's inputs.

    ``compare``: also replay the dive on the vehicle model (as recorded, and the what-if
    reconfiguration at the supervisor's time) and compare it with the recording; ``diagnose``:
    also run the model-error diagnosis. ``format``, ``decoder_options`` and ``params`` go to
    :func:`~mares_logs.ingest.open_log`; ``start``/``end`` cut the frame
    (:func:`~mares_logs.frame.select_time`).

    Input errors (missing file, unreadable or corrupted log, bad configuration) are
    raised as :class:`~mares_logs.errors.InputError`. A log without the channels fault
    detection needs, or on which the analysis fails, gives inputs whose
    ``analysis_skipped`` says why (the report shows it in the verdict box); the same holds
    for the comparison and the diagnosis (``skipped``).
    """
    settings = load_report_settings(report_settings)
    res = run_pipeline(path, vehicle=vehicle, analysis=analysis, mapping=mapping, compare=compare,
                       diagnose=diagnose, progress=progress, format=format, decoder_options=decoder_options,
                       params=params, start=start, end=end)
    return report_inputs(res, settings, command)
