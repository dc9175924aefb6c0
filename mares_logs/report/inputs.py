"""What a report is made from: typed results of the earlier stages, read, never recomputed.

:class:`ReportInputs` is the report's only entry point. Every analysis field is
optional, so the same renderer serves a log that could only be ingested (no thrust
channels: no fault analysis), a full FDI run, and later a simulated-versus-recorded
comparison or a model-error diagnosis. A section renders when its result is present
and says why it is absent otherwise.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .. import __version__
from ..frame import Frame
from .settings import ReportSettings


def file_sha256(path: str | Path, chunk_bytes: int = 1 << 20) -> str:
    """Hex SHA-256 of a file's bytes (the log's identity in the provenance block)."""
    h = hashlib.sha256()
    with Path(path).open("rb") as fh:
        while block := fh.read(chunk_bytes):
            h.update(block)
    return h.hexdigest()


@dataclass(frozen=True)
class RunProvenance:
    """Where a report's numbers came from: enough to reproduce them."""

    tool_version: str = __version__
    log_path: str = ""
    log_sha256: str = ""
    config_hash: str = ""  # hash of the effective analysis configuration
    vehicle_hash: str = ""  # hash of the effective vehicle parameters
    created_utc: str = ""  # ISO 8601 time the report was written
    command: str = ""  # the command line or call that made it
    extra: dict[str, str] = field(default_factory=dict)

    @classmethod
    def for_log(cls, path: str | Path, **kw: Any) -> RunProvenance:
        path = Path(path)
        digest = file_sha256(path) if path.is_file() else ""
        return cls(log_path=str(path), log_sha256=digest, **kw)

    def rows(self) -> list[tuple[str, str]]:
        rows = [("tool version", f"mares-logs {self.tool_version}"),
                ("log file", self.log_path or "—"),
                ("log sha256", self.log_sha256 or "—"),
                ("configuration hash", self.config_hash or "—"),
                ("vehicle hash", self.vehicle_hash or "—"),
                ("written (UTC)", self.created_utc or "—")]
        if self.command:
            rows.append(("command", self.command))
        rows += sorted(self.extra.items())
        return rows


@dataclass
class ReportInputs:
    """Everything one report shows.

    ``frame``: the ingested standard frame (required).
    ``ingest_report``: the ingest stage's counts (decoder skips, mapping, gaps), as the
    ingest stage hands them over (``IngestResult`` fields or ``describe_log`` dict).
    ``trace`` / ``detection``: the estimation stage's EKF trace and detection result.
    ``fdi``: the whole fault-detection stage's result (``FdiResult`` of
    :func:`mares_logs.estimation.fdi.run_fdi`), which also says whether the filter fits this
    log at all (model mismatch); when given, ``trace``/``detection`` default to its own.
    ``analysis_skipped``: one line saying why there is no trace (e.g. missing channels).
    ``comparison`` / ``diagnosis``: later stages' results; rendered when present.
    ``config``: the effective configuration as a plain dict (analysis, vehicle, ...).
    ``settings``: how the report draws and words things (``report.toml``).
    """

    frame: Frame
    ingest_report: dict[str, Any] = field(default_factory=dict)
    trace: Any = None
    detection: Any = None
    fdi: Any = None
    #: the N-thruster stage's result (``FdiResultN`` of :func:`mares_logs.estimation.fdi_n.run_fdi_n`)
    #: for vehicles without the paper's stern/bow pair; its verdict is the report's
    fdi_n: Any = None
    analysis_skipped: str = ""
    comparison: Any = None
    diagnosis: Any = None
    skipped: dict[str, str] = field(default_factory=dict)  # "comparison"/"diagnosis" -> why not run
    config: dict[str, Any] = field(default_factory=dict)
    provenance: RunProvenance = field(default_factory=RunProvenance)
    title: str = ""
    settings: ReportSettings = field(default_factory=ReportSettings)

    def __post_init__(self) -> None:
        if self.fdi is not None:
            self.trace = self.fdi.trace if self.trace is None else self.trace
            self.detection = self.fdi.detection if self.detection is None else self.detection

    @property
    def model_fit(self):
        """The stage's model-fit check (:class:`~mares_logs.report.adapt.ModelFitView`), or None
        when no FDI result was given."""
        from .adapt import model_fit_view

        return model_fit_view(self.fdi) if self.fdi is not None else None

    @property
    def name(self) -> str:
        if self.title:
            return self.title
        src = self.provenance.log_path or self.frame.meta.source_path
        return Path(src).name if src else "dive"
