"""Report settings (``mares_logs/data/report.toml``): display decimation and verdict wording."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from .. import config

DEFAULT_FILE = "report.toml"


@dataclass(frozen=True)
class ReportSettings:
    max_points: int = 4000  # points per drawn trace (min/max per bucket)
    gap_factor: float = 5.0  # gap: no sample for longer than this × the median interval
    min_decidable_fraction: float = 0.5  # below this share judged, "no fault" is not claimed

    def __post_init__(self):
        if self.max_points < 4:
            raise ValueError(f"max_points must be >= 4, is {self.max_points}")
        if not self.gap_factor > 1:
            raise ValueError(f"gap_factor must be > 1, is {self.gap_factor}")
        if not 0 <= self.min_decidable_fraction <= 1:
            raise ValueError(f"min_decidable_fraction must be in [0, 1], is {self.min_decidable_fraction}")


def load_report_settings(path: str | Path | None = None) -> ReportSettings:
    """Load a report settings file (default: the shipped ``report.toml``); strict keys."""
    return config.load(ReportSettings, path, default_file=DEFAULT_FILE)
