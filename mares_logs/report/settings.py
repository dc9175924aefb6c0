"""Report settings (``mares_logs/data/report.toml``): display decimation. The verdict, including the
least share of the dive judged before "no fault" is claimed, is the estimation stage's
(``analysis.toml`` ``[detector] min_decidable_fraction``)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from .. import config

DEFAULT_FILE = "report.toml"


@dataclass(frozen=True)
class ReportSettings:
    max_points: int = 4000  # points per drawn trace (min/max per bucket)
    gap_factor: float = 5.0  # gap: no sample for longer than this × the series' typical interval

    def __post_init__(self):
        if self.max_points < 4:
            raise ValueError(f"max_points must be >= 4, is {self.max_points}")
        if not self.gap_factor > 1:
            raise ValueError(f"gap_factor must be > 1, is {self.gap_factor}")


def load_report_settings(path: str | Path | None = None) -> ReportSettings:
    """Load a report settings file (default: the shipped ``report.toml``); strict keys."""
    def moved(data: dict) -> dict:
        if "min_decidable_fraction" in data:
            from ..errors import ConfigError

            raise ConfigError(f"{path}: min_decidable_fraction moved to the analysis file ([detector] in "
                              "analysis.toml, --config): fdi and the report give one verdict")
        return data

    return config.load(ReportSettings, path, default_file=DEFAULT_FILE, edit=moved)
