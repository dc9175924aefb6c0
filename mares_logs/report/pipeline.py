"""Run the stages in order for one log and collect what the report shows.

This is what ``mares-analyze report`` and ``view`` call (a notebook can too): ingest
(:func:`mares_logs.ingest.open_log`, or a saved frame), then, when the frame has the
channels fault detection needs, the whole fault-detection stage
(:func:`mares_logs.estimation.fdi.run_fdi`: EKF replay, detector and the model-fit check
whose "model mismatch" overrides any fault verdict). Nothing is computed here beyond calling those stages:
a log that cannot be analysed still gets a report that says why.
"""

from __future__ import annotations

import datetime as _dt
from pathlib import Path
from typing import Any

from .. import config as _config
from ..errors import AnalysisError, MissingChannelError
from .inputs import ReportInputs, RunProvenance
from .settings import load_report_settings


def _ingest(path: Path, mapping, vehicle, progress, ingest=None, start=None, end=None):
    from ..frame import load_frame, select_time
    from ..ingest import is_frame_file, open_log

    if is_frame_file(path):
        frame = load_frame(path)
        return select_time(frame, start, end), dict(frame.meta.ingest_report)
    res = open_log(path, mapping=mapping, vehicle=vehicle, progress=progress, **(ingest or {}))
    rep = dict(res.frame.meta.ingest_report)
    rep.setdefault("notes", list(res.notes))
    rep["format"], rep["preset"] = res.format, res.preset_name
    return select_time(res.frame, start, end), rep


def _without_path(exc: Exception, path: Path) -> str:
    """The one-line message without its leading 'FILE: ' (the report already names the log)."""
    msg = str(exc)
    for prefix in (f"{path}: ", f"{path.name}: "):
        if msg.startswith(prefix):
            return msg[len(prefix):]
    return msg


def analyze_log(path: str | Path, *, vehicle: str | Path | None = None, analysis: str | Path | None = None,
                mapping: str | Path | None = None, report_settings: str | Path | None = None,
                compare: bool = False, diagnose: bool = False, progress=None,
                command: str = "", format: str | None = None, decoder_options: dict | None = None,
                params: dict | None = None, start: str | float | None = None,
                end: str | float | None = None) -> ReportInputs:
    """Ingest ``path`` and run fault detection on it; return the report's inputs.

    ``compare``: also replay the dive on the vehicle model (as recorded, and the what-if
    reconfiguration at the detected fault) and compare it with the recording
    (``mares_logs.analysis.replay``); ``diagnose``: also run the model-error diagnosis
    (``mares_logs.analysis.diagnose``). ``format``, ``decoder_options`` and ``params`` go to
    :func:`~mares_logs.ingest.open_log`; ``start``/``end`` cut the frame
    (:func:`~mares_logs.frame.select_time`).

    Input errors (missing file, unreadable or corrupted log, bad configuration) are
    raised as :class:`~mares_logs.errors.InputError`. A log without the channels fault
    detection needs, or on which the analysis fails, gives inputs whose
    ``analysis_skipped`` says why (the report shows it in the verdict box); the same holds
    for the comparison and the diagnosis (``skipped``).
    """
    from ..estimation import load_analysis_config
    from ..estimation.fdi import run_fdi
    from ..estimation.replay import check_channels
    from ..vehicle import load_vehicle

    path = Path(path)
    replay = run_diagnosis = None
    if compare:
        from ..analysis.replay import replay
    if diagnose:
        from ..analysis.diagnose import diagnose as run_diagnosis
    vp = load_vehicle(vehicle)
    cfg = load_analysis_config(analysis)
    settings = load_report_settings(report_settings)
    # no --vehicle: the ingest says which vehicle the log names (ArduSub FRAME_CONFIG)
    ingest = {"format": format, "decoder_options": decoder_options, "params": params}
    frame, ingest_report = _ingest(path, mapping, vp if vehicle is not None else None, progress, ingest, start, end)
    suggested = ((frame.meta.extra or {}).get("ardusub") or {}).get("vehicle", {}).get("name")
    if vehicle is None and suggested:
        vp = load_vehicle(suggested)
    fdi = fdi_n = None
    skipped = ""
    try:
        if not (vp.has_vertical_pair and frame.has("thrust_stern_n") and frame.has("thrust_bow_n")):
            from ..estimation.fdi_n import run_fdi_n

            fdi_n = run_fdi_n(frame, vp, cfg)
        else:
            check_channels(frame)
            fdi = run_fdi(frame, vp, cfg)
    except MissingChannelError as exc:
        skipped = f"not enough channels for fault detection: {_without_path(exc, path)}"
    except AnalysisError as exc:
        skipped = f"the analysis failed: {_without_path(exc, path)}"
    trace = fdi.trace if fdi is not None else None
    comparison = diagnosis = None
    later: dict[str, str] = {}
    if compare:
        try:
            comparison = replay(frame, vp, "as_recorded", what_if=True, analysis=cfg)
        except (MissingChannelError, AnalysisError) as exc:
            later["comparison"] = _without_path(exc, path)
    if diagnose:
        try:
            diagnosis = run_diagnosis(frame, vp, cfg)
        except (MissingChannelError, AnalysisError) as exc:
            later["diagnosis"] = _without_path(exc, path)
    effective: dict[str, Any] = {"analysis_file": cfg.source, "detector": _config.to_dict(cfg.detector)}
    if fdi is not None:
        effective.update(trace.config)
        effective["fdi_config_hash"] = fdi.config_hash
    else:
        effective.update({"ekf": _config.to_dict(cfg.ekf), "vehicle": _config.to_dict(vp)})
    effective["report"] = _config.to_dict(settings)
    prov = RunProvenance.for_log(
        path, config_hash=_config.config_hash(effective), vehicle_hash=_config.config_hash(vp),
        created_utc=_dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M:%S"), command=command)
    return ReportInputs(frame=frame, ingest_report=ingest_report, fdi=fdi, fdi_n=fdi_n,
                        analysis_skipped=skipped, comparison=comparison, diagnosis=diagnosis, skipped=later,
                        config=effective, provenance=prov, settings=settings)
