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
from typing import TYPE_CHECKING, Union

from .. import __version__
from ..frame import Frame
from .settings import ReportSettings

if TYPE_CHECKING:  # typed hand-offs; imported lazily so the CLI starts without the numeric stack
    from ..analysis.diagnose import Diagnosis
    from ..analysis.replay import ReplayResult
    from ..estimation.fdi import FdiResult
    from ..estimation.fdi_n import FdiResultN
    from ..estimation.verdict import Verdict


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
    def for_log(cls, path: str | Path, **kw: str) -> RunProvenance:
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


#: the result of either fault-detection stage (the paper's stern/bow pair, or any thruster layout)
FdiStage = Union["FdiResult", "FdiResultN"]


@dataclass
class ReportInputs:
    """Everything one report shows.

    ``frame``: the ingested standard frame (required).
    ``ingest_report``: the ingest stage's counts (decoder skips, mapping, gaps): the frame's
    ``meta.ingest_report`` plus the ingest's notes, format and preset.
    ``fdi``: the fault-detection stage's result, :class:`~mares_logs.estimation.fdi.FdiResult`
    (stern/bow pair) or :class:`~mares_logs.estimation.fdi_n.FdiResultN` (any thruster layout);
    its :attr:`~mares_logs.estimation.verdict.Verdict` is the report's verdict, rendered, never
    re-derived. ``analysis_skipped``: one line saying why there is none (e.g. missing channels).
    ``comparison``: the replay stage's :class:`~mares_logs.analysis.replay.ReplayResult`;
    ``diagnosis``: the diagnosis stage's :class:`~mares_logs.analysis.diagnose.Diagnosis`;
    rendered when present, ``skipped`` says why not when they were asked for and could not run.
    ``config``: the effective configuration as a plain dict (analysis, vehicle, ...).
    ``settings``: how the report draws and words things (``report.toml``).
    """

    frame: Frame
    ingest_report: dict[str, object] = field(default_factory=dict)
    fdi: FdiStage | None = None
    analysis_skipped: str = ""
    comparison: ReplayResult | None = None
    diagnosis: Diagnosis | None = None
    skipped: dict[str, str] = field(default_factory=dict)  # "comparison"/"diagnosis" -> why not run
    config: dict[str, object] = field(default_factory=dict)
    provenance: RunProvenance = field(default_factory=RunProvenance)
    title: str = ""
    settings: ReportSettings = field(default_factory=ReportSettings)

    @property
    def verdict(self) -> Verdict:
        """The estimation stage's verdict, or "not analysed" with ``analysis_skipped``."""
        from ..estimation.verdict import not_analysed

        if self.fdi is not None:
            return self.fdi.verdict
        return not_analysed(self.analysis_skipped or "no fault-detection result was given to the report")

    @property
    def pair(self) -> FdiResult | None:
        """The paper stage's result (stern/bow γ, its trace and detection), if that stage ran."""
        from ..estimation.fdi import FdiResult

        return self.fdi if isinstance(self.fdi, FdiResult) else None

    @property
    def any_layout(self) -> FdiResultN | None:
        """The N-thruster stage's result, if that stage ran."""
        from ..estimation.fdi_n import FdiResultN

        return self.fdi if isinstance(self.fdi, FdiResultN) else None

    @property
    def warnings(self) -> list[str]:
        return list(self.fdi.trace.warnings) if self.fdi is not None else []

    @property
    def damage(self) -> dict:
        """The input's damage (:func:`~mares_logs.ingest.damage.damage_summary`): what the ingest
        skipped or dropped as corrupt, truncated or impossible; ``damaged`` False for an intact log."""
        from ..ingest.damage import damage_summary

        return damage_summary({**(self.frame.meta.ingest_report or {}), **(self.ingest_report or {})})

    @property
    def name(self) -> str:
        if self.title:
            return self.title
        src = self.provenance.log_path or self.frame.meta.source_path
        return Path(src).name if src else "dive"
