"""Tuning of the model-error diagnosis (``mares_logs/data/diagnose.toml``).

Tables ``[fit]``, ``[parameters]``, ``[scale]``, ``[identifiability]``, ``[covariance]``,
``[attribution]``, ``[surface]``; every key optional (defaults below, documented in the
shipped file). Loaded strictly: unknown keys are :class:`~mares_logs.errors.ConfigError`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from .. import config
from ..config import require_positive

DEFAULT_DIAGNOSE_FILE = "diagnose.toml"

#: every correction the estimator knows (mares_logs/analysis/corrections.py)
ALL_PARAMETERS = (
    "buoyancy_n",
    "pitch_trim_nm",
    "depth_x_m",
    "heave_damping_scale",
    "pitch_damping_scale",
    "gain_stern",
    "gain_bow",
    "heave_lift_scale",
    "pitch_lift_scale",
    "added_mass_scale",
    "pitch_offset_rad",
)


@dataclass(frozen=True)
class FitConfig:
    step_s: float = 0.02
    window_s: float = 8.0
    min_window_s: float = 3.0
    min_depth_m: float = 0.5
    holdout_fraction: float = 0.3
    min_fit_s: float = 20.0
    max_iterations: int = 40
    reweight_passes: int = 1
    gap_s: float = 1.0
    exclude_after_detection: bool = True
    max_noise_ratio: float = 25.0
    surge_smooth_s: float = 1.0

    def __post_init__(self):
        require_positive(
            self,
            ["step_s", "window_s", "min_window_s", "min_fit_s", "max_iterations", "gap_s", "max_noise_ratio"],
        )
        if not 0 <= self.holdout_fraction < 0.9:
            raise ValueError(f"holdout_fraction must be in [0, 0.9), is {self.holdout_fraction}")
        if self.min_window_s > self.window_s:
            raise ValueError("min_window_s must be <= window_s")
        if self.reweight_passes < 0:
            raise ValueError("reweight_passes must be >= 0")


@dataclass(frozen=True)
class ParameterSelection:
    estimate: tuple[str, ...] = ALL_PARAMETERS

    def __post_init__(self):
        bad = [p for p in self.estimate if p not in ALL_PARAMETERS]
        if bad:
            raise ValueError(f"unknown parameter(s) {bad}; known: {list(ALL_PARAMETERS)}")


@dataclass(frozen=True)
class ScaleConfig:
    buoyancy_n: float = 5.0
    pitch_trim_nm: float = 1.0
    depth_x_m: float = 0.5
    heave_damping_scale: float = 0.5
    pitch_damping_scale: float = 0.5
    gain_stern: float = 0.3
    gain_bow: float = 0.3
    heave_lift_scale: float = 0.5
    pitch_lift_scale: float = 0.5
    added_mass_scale: float = 0.3
    pitch_offset_rad: float = 0.02

    def __post_init__(self):
        require_positive(self, list(ALL_PARAMETERS))

    def of(self, name: str) -> float:
        return float(getattr(self, name))


@dataclass(frozen=True)
class IdentifiabilityConfig:
    max_relative_se: float = 0.4
    correlation_warning: float = 0.9
    min_surge_mps: float = 0.3
    min_pitch_span_rad: float = 0.05
    min_command_std_n: float = 0.5
    adequacy_ratio: float = 1.3
    attribution_max_ratio: float = 5.0

    def __post_init__(self):
        require_positive(self, ["max_relative_se", "correlation_warning", "min_surge_mps"])


@dataclass(frozen=True)
class CovarianceConfig:
    bin_s: float = 0.5
    bandwidth_s: float = 4.0
    systematic_fraction: float = 0.02

    def __post_init__(self):
        require_positive(self, ["bin_s", "bandwidth_s"])
        if not self.systematic_fraction >= 0:
            raise ValueError("systematic_fraction must be >= 0")


@dataclass(frozen=True)
class AttributionConfig:
    onset_step_s: float = 2.0
    min_side_s: float = 5.0
    strong_evidence: float = 10.0
    min_gamma: float = 0.1
    ramps_s: tuple[float, ...] = (0.0, 20.0, 60.0)
    refit_candidates: int = 4

    def __post_init__(self):
        require_positive(self, ["onset_step_s", "min_side_s", "strong_evidence"])


@dataclass(frozen=True)
class SurfaceConfig:
    max_reading_m: float = 0.35
    max_speed_mps: float = 0.05
    max_command_n: float = 1.0
    min_duration_s: float = 2.0
    float_depth_sigma_m: float = 0.03

    def __post_init__(self):
        require_positive(self, ["max_speed_mps", "max_command_n", "min_duration_s", "float_depth_sigma_m"])


@dataclass(frozen=True)
class DiagnoseConfig:
    fit: FitConfig = field(default_factory=FitConfig)
    parameters: ParameterSelection = field(default_factory=ParameterSelection)
    scale: ScaleConfig = field(default_factory=ScaleConfig)
    identifiability: IdentifiabilityConfig = field(default_factory=IdentifiabilityConfig)
    covariance: CovarianceConfig = field(default_factory=CovarianceConfig)
    attribution: AttributionConfig = field(default_factory=AttributionConfig)
    surface: SurfaceConfig = field(default_factory=SurfaceConfig)
    source: str = ""


def load_diagnose_config(path: str | Path | None = None) -> DiagnoseConfig:
    """Load a diagnosis tuning file (default: the shipped ``mares_logs/data/diagnose.toml``)."""
    return config.load(DiagnoseConfig, path, default_file=DEFAULT_DIAGNOSE_FILE, record_source=True)
