"""The whole analysis of one log, stage by stage: ingest → FDI → (optional) replay / diagnosis.

:func:`run_pipeline` is the one top-level function; every stage hands the next a typed result
and the renderers (``fdi`` text and ``--json``, the HTML report, the fleet index, the rerun
recording) only read :class:`PipelineResult`. :func:`fdi_stage` is the routing between the two
fault-detection stages (the paper's stern/bow pair, or one γ per thruster), used by the
pipeline and by ``mares-analyze fdi``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Union

from .errors import AnalysisError, MissingChannelError

if TYPE_CHECKING:
    from .analysis.diagnose import Diagnosis
    from .analysis.replay import ReplayResult
    from .estimation.config import AnalysisConfig
    from .estimation.fdi import FdiResult
    from .estimation.fdi_n import FdiResultN
    from .estimation.verdict import Verdict
    from .frame import Frame
    from .vehicle import VehicleParams

FdiStage = Union["FdiResult", "FdiResultN"]


def uses_pair_stage(frame: Frame, vehicle: VehicleParams) -> bool:
    """The paper's stern/bow stage applies (a vehicle with that pair and both thrust columns);
    otherwise the N-thruster stage does."""
    return bool(vehicle.has_vertical_pair and frame.has("thrust_stern_n") and frame.has("thrust_bow_n"))


def fdi_stage(frame: Frame, vehicle: VehicleParams, acfg: AnalysisConfig, *, mode: str | None = None,
              progress=None) -> FdiStage:
    """Run the fault-detection stage that fits the vehicle; its result carries the one verdict."""
    if uses_pair_stage(frame, vehicle):
        from .estimation.fdi import run_fdi
        from .estimation.replay import check_channels

        check_channels(frame)
        return run_fdi(frame, vehicle, acfg, mode=mode, progress=progress)
    from .estimation.fdi_n import run_fdi_n

    return run_fdi_n(frame, vehicle, acfg, mode=mode)


def suggested_vehicle(frame: Frame) -> str | None:
    """The shipped vehicle the log itself names (ArduSub FRAME_CONFIG), else None (MARES)."""
    v = ((frame.meta.extra or {}).get("ardusub") or {}).get("vehicle") or {}
    return v.get("name") or None


def _without_path(exc: Exception, path: Path) -> str:
    """The one-line message without its leading 'FILE: ' (outputs already name the log)."""
    msg = str(exc)
    for prefix in (f"{path}: ", f"{path.name}: "):
        if msg.startswith(prefix):
            return msg[len(prefix):]
    return msg


@dataclass
class PipelineResult:
    """Every stage's typed result for one log."""

    path: Path
    frame: Frame
    ingest_report: dict[str, object]
    vehicle: VehicleParams
    analysis: AnalysisConfig
    fdi: FdiStage | None = None
    analysis_skipped: str = ""  # why there is no FDI result
    replay: ReplayResult | None = None
    diagnosis: Diagnosis | None = None
    skipped: dict[str, str] = field(default_factory=dict)  # "comparison"/"diagnosis" -> why not run

    @property
    def verdict(self) -> Verdict:
        from .estimation.verdict import not_analysed

        return self.fdi.verdict if self.fdi is not None else not_analysed(self.analysis_skipped)


def ingest(path: Path, mapping, vehicle, progress=None, options: dict | None = None, start=None, end=None
           ) -> tuple[Frame, dict[str, object]]:
    """Stage 1: a log (or a saved frame) → frame and the ingest report."""
    from .frame import load_frame, select_time
    from .ingest import is_frame_file, open_log

    if is_frame_file(path):
        frame = load_frame(path)
        return select_time(frame, start, end), dict(frame.meta.ingest_report)
    res = open_log(path, mapping=mapping, vehicle=vehicle, progress=progress, **(options or {}))
    rep = dict(res.frame.meta.ingest_report)
    rep.setdefault("notes", list(res.notes))
    rep["format"], rep["preset"] = res.format, res.preset_name
    return select_time(res.frame, start, end), rep


def run_pipeline(path: str | Path, *, vehicle: str | Path | None = None, analysis: str | Path | None = None,
                 mapping: str | Path | None = None, compare: bool = False, diagnose: bool = False,
                 progress=None, format: str | None = None, decoder_options: dict | None = None,
                 params: dict | None = None, start: str | float | None = None,
                 end: str | float | None = None) -> PipelineResult:
    """Ingest ``path``, run the fault-detection stage on it, and (``compare``) replay the dive
    with the what-if reconfiguration, (``diagnose``) the model-error diagnosis.

    Input errors (missing file, unreadable log, bad configuration) raise
    :class:`~mares_logs.errors.InputError`. A log without the channels fault detection needs, or
    on which a stage fails, gives a result whose ``analysis_skipped`` / ``skipped`` say why."""
    from .estimation import load_analysis_config
    from .vehicle import load_vehicle

    path = Path(path)
    vp = load_vehicle(vehicle)
    cfg = load_analysis_config(analysis)
    options = {"format": format, "decoder_options": decoder_options, "params": params}
    # no --vehicle: the ingest says which vehicle the log names (ArduSub FRAME_CONFIG)
    frame, rep = ingest(path, mapping, vp if vehicle is not None else None, progress, options, start, end)
    if vehicle is None and (name := suggested_vehicle(frame)):
        vp = load_vehicle(name)
    out = PipelineResult(path, frame, rep, vp, cfg)
    try:
        out.fdi = fdi_stage(frame, vp, cfg)
    except MissingChannelError as exc:
        out.analysis_skipped = f"not enough channels for fault detection: {_without_path(exc, path)}"
    except AnalysisError as exc:
        out.analysis_skipped = f"the analysis failed: {_without_path(exc, path)}"
    if compare:
        from .analysis.replay import replay

        try:
            out.replay = replay(frame, vp, "as_recorded", what_if=True, analysis=cfg, fdi=out.fdi)
        except (MissingChannelError, AnalysisError) as exc:
            out.skipped["comparison"] = _without_path(exc, path)
    if diagnose:
        from .analysis.diagnose import diagnose as run_diagnosis

        try:
            out.diagnosis = run_diagnosis(frame, vp, cfg)
        except (MissingChannelError, AnalysisError) as exc:
            out.skipped["diagnosis"] = _without_path(exc, path)
    return out
