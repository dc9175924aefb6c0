"""Tuning of the vehicle calibration (``mares_logs/data/calibrate.toml``, docs/calibration.md).

Tables ``[data]``, ``[parameters]``, ``[identifiability]``, ``[scale]``, ``[gains]``; every key optional,
loaded strictly (unknown keys are a :class:`~mares_logs.errors.ConfigError`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ... import config
from ...config import require_positive

DEFAULT_CALIBRATE_FILE = "calibrate.toml"


@dataclass(frozen=True)
class DataConfig:
    step_s: float = 0.1
    smooth_s: float = 1.1
    window_s: float = 2.0
    gap_s: float = 0.5
    min_depth_m: float = 0.5
    min_windows: int = 20
    heave_max_tilt_rad: float = 0.08

    def __post_init__(self):
        require_positive(self, ["step_s", "smooth_s", "window_s", "gap_s", "min_windows", "heave_max_tilt_rad"])
        if self.window_s < 2 * self.step_s:
            raise ValueError("data.window_s must span at least two grid steps")
        if self.smooth_s < 3 * self.step_s:
            raise ValueError("data.smooth_s must span at least three grid steps")


@dataclass(frozen=True)
class ParameterKinds:
    added_mass: bool = True
    linear_damping: bool = True
    quadratic_damping: bool = True
    buoyancy: bool = True
    trim: bool = True
    thrust_scale: bool = False
    effective_gains: bool = True


@dataclass(frozen=True)
class IdentifiabilityConfig:
    max_relative_se: float = 0.5
    correlation_warning: float = 0.95
    hac_lag_windows: int = 3
    reweight_passes: int = 2

    def __post_init__(self):
        require_positive(self, ["max_relative_se", "correlation_warning"])
        if self.hac_lag_windows < 0 or self.reweight_passes < 0:
            raise ValueError("identifiability: hac_lag_windows and reweight_passes must be >= 0")


@dataclass(frozen=True)
class ScaleConfig:
    added_mass_fraction: float = 1.0
    linear_damping_time_s: float = 1.0
    quadratic_damping_length: float = 1.0
    buoyancy_fraction: float = 0.02
    trim_m: float = 0.01
    thrust_scale: float = 0.2

    def __post_init__(self):
        require_positive(self, ["added_mass_fraction", "linear_damping_time_s", "quadratic_damping_length",
                                "buoyancy_fraction", "trim_m", "thrust_scale"])


@dataclass(frozen=True)
class GainConfig:
    tolerance: float = 0.02
    max_passes: int = 5
    batch_s: float = 10.0
    min_active_s: float = 20.0
    lower: float = 0.3
    upper: float = 2.0

    def __post_init__(self):
        require_positive(self, ["tolerance", "max_passes", "batch_s", "lower", "upper"])
        if self.lower >= self.upper:
            raise ValueError("gains.lower must be below gains.upper")


@dataclass(frozen=True)
class CalibrateConfig:
    data: DataConfig = field(default_factory=DataConfig)
    parameters: ParameterKinds = field(default_factory=ParameterKinds)
    identifiability: IdentifiabilityConfig = field(default_factory=IdentifiabilityConfig)
    scale: ScaleConfig = field(default_factory=ScaleConfig)
    gains: GainConfig = field(default_factory=GainConfig)
    source: str = ""


def load_calibrate_config(path: str | Path | None = None) -> CalibrateConfig:
    """Load a calibration tuning file (default: the shipped ``mares_logs/data/calibrate.toml``)."""
    return config.load(CalibrateConfig, path, default_file=DEFAULT_CALIBRATE_FILE, record_source=True)
