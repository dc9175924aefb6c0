"""Analysis configuration of the fault-detection stage (``mares_logs/data/analysis.toml``).

Two tables, both optional key by key (a key left out takes the default below):

``[ekf]`` (:class:`EkfConfig`): process noise spectral densities (the discrete covariance
added over a step dt is Q = diag(q)·dt), measurement sigmas (0 = the vehicle file's sensor
sigma), initial standard deviations, the depth sensor lever arm (default: vehicle file),
whether the bias states are used, thruster lag, longest prediction step.

``[detector]`` (:class:`DetectorConfig`): δ threshold, mode (``threshold`` or
``integrated``), integral threshold and forgetting time, warm-up, idle force, gap length,
onset backtracking, re-arm time, identification rule, and the limits of the model's
validity (a thruster at its force limit, pitch beyond ``max_pitch_rad``, the vehicle at
the surface) inside which no decision is taken.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from .. import config
from ..config import require_non_negative, require_positive

DEFAULT_ANALYSIS_FILE = "analysis.toml"
MODES = ("threshold", "integrated")
MEASURES = ("single_fault", "paper")  # what the decision reads: δ_H (glr.py) or the paper's δ (eq. 12)
IDENTIFICATION = ("hypothesis", "abs")
IDENTIFY_AT = ("last", "peak", "window")  # which estimate of an event the identification reads
SATURATION_RULES = ("both", "any", "off")


@dataclass(frozen=True)
class EkfConfig:
    """Tuning of :class:`~mares_logs.estimation.ekf.AugmentedEKF` (see analysis.toml)."""

    q_z_m2_s: float = 1e-6
    q_theta_rad2_s: float = 1e-7
    q_w_m2_s3: float = 1e-8
    q_q_rad2_s3: float = 1e-8
    q_gamma_1_s: float = 0.005
    use_bias_states: bool = True
    q_bias_heave_n2_s: float = 0.05
    q_bias_pitch_n2m2_s: float = 0.01
    depth_sigma_m: float = 0.0
    pitch_sigma_rad: float = 0.0
    pitch_rate_sigma_rad_s: float = 0.0
    heave_sigma_mps: float = 0.02
    use_heave: bool = True
    p0_z_m: float = 0.1
    p0_theta_rad: float = 0.05
    p0_w_mps: float = 0.1
    p0_q_rad_s: float = 0.05
    p0_gamma: float = 0.5
    p0_bias_heave_n: float = 3.0
    p0_bias_pitch_nm: float = 1.0
    depth_lever_arm_m: float | None = None
    thruster_lag: bool = True
    max_step_s: float = 0.05
    # N-thruster filter (ekf_n): measured roll/pitch/yaw of DOFs the vehicle file does not model
    # enter the model as held inputs (a BlueROV2 does not model pitch but its depth rate and
    # restoring forces depend on it); false = those angles are 0, the paper's vertical plane
    measured_angle_inputs: bool = field(default=True, metadata={config.OMIT_DEFAULT: True})
    # N-thruster filter: also update on the logged roll and yaw rates (frame roll_rate_rad_s,
    # yaw_rate_rad_s). Off by default, measured: ArduSub's outputs are logged at 10 Hz from a much
    # faster rate loop, so the logged forces are noisy samples of the ones that acted; a precise
    # rate then pulls the γ of motors with chattering commands towards "weaker" (a healthy simulated
    # BlueROV2's γ_m3 median 0.37 -> 1.01 with the yaw rate); the angles carry the slow information
    roll_yaw_rates: bool = field(default=False, metadata={config.OMIT_DEFAULT: True})

    def __post_init__(self):
        require_non_negative(self, ["q_z_m2_s", "q_theta_rad2_s", "q_w_m2_s3", "q_q_rad2_s3", "q_gamma_1_s",
                             "q_bias_heave_n2_s", "q_bias_pitch_n2m2_s", "depth_sigma_m",
                             "pitch_sigma_rad", "pitch_rate_sigma_rad_s"])
        require_positive(self, ["heave_sigma_mps", "p0_z_m", "p0_theta_rad", "p0_w_mps", "p0_q_rad_s",
                         "p0_gamma", "p0_bias_heave_n", "p0_bias_pitch_nm", "max_step_s"])
        # below 1 ms a long log is billions of prediction steps (hours of run time), not precision
        if not 1e-3 <= self.max_step_s <= 10.0:
            raise ValueError(f"max_step_s must be in [0.001, 10] s, is {self.max_step_s}")
        if self.depth_lever_arm_m is not None and not abs(self.depth_lever_arm_m) <= 100.0:
            raise ValueError(f"depth_lever_arm_m must be within 100 m, is {self.depth_lever_arm_m}")


@dataclass(frozen=True)
class DetectorConfig:
    """Tuning of :func:`~mares_logs.estimation.detector.detect` (see analysis.toml)."""

    mode: str = "integrated"
    # the measure the decision reads (issue 14): "single_fault" = δ_H of estimation/glr.py, the
    # single-fault likelihood ratio with a common-mode prior σ_c; "paper" = δ of eq. 12
    measure: str = "single_fault"
    common_mode_sigma: float = 0.3  # σ_c of δ_H (glr.py); ∞ would be the paper's difference
    delta_threshold: float = 3.0
    integral_threshold_s: float = 0.3
    forgetting_time_s: float = 5.0
    warmup_s: float = 2.0
    idle_force_n: float = 0.3
    idle_min_s: float = 2.0
    gap_s: float = 1.0
    onset_fraction: float = 0.5
    rearm_s: float = 5.0
    identification: str = "hypothesis"
    identify_at: str = "last"  # "last" | "peak" | "window" (see analysis.toml)
    identify_window_s: float = 2.0  # identify_at = "window" (and the closed-loop supervisor)
    saturation: str = "both"  # "both" | "any" | "off": which saturated thrusters make a stretch undecidable
    saturation_fraction: float = 0.98
    max_pitch_rad: float = 0.7
    surface_depth_m: float = 0.15
    surface_settle_s: float = 5.0  # undecidable this long after leaving the surface (filter re-settles)
    # wave-affected rule (see detector.wave_affected_mask): z above wave_depth_m and the depth
    # innovation carries wave-band energy -> undecidable; wave_depth_m = 0 turns it off
    wave_depth_m: float = 1.0
    wave_band_low_hz: float = 0.08
    wave_band_high_hz: float = 0.33
    wave_window_s: float = 8.0
    wave_innovation_rms: float = 0.6
    wave_hold_s: float = 4.0
    max_nis_ratio: float = 3.0  # mean NIS/dof before the first event above this: model mismatch
    min_fault_gamma: float = -0.3  # an event whose faulty-thruster γ has its whole 95 % interval below
    # this says the thruster pushes harder than the vehicle file allows: model mismatch, not a fault
    # N-thruster stage (fdi_n): median |γ| of the thrusters not named by an event, over its evidence,
    # above this says no single fault explains the data: model mismatch (measured: README's table)
    max_healthy_gamma: float = field(default=0.5, metadata={config.OMIT_DEFAULT: True})
    # N-thruster stage (fdi_n): a δ excursion becomes a FAULT only once the identified thruster's γ is
    # above this with 95 % confidence (a loss of at least this fraction); before that it is unconfirmed
    min_confirmed_gamma: float = field(default=0.25, metadata={config.OMIT_DEFAULT: True})
    # the verdict (estimation.verdict): below this share of the log judged, no fault is claimed
    # (UNDECIDABLE); was report.toml's, so that fdi and the report give the same verdict
    min_decidable_fraction: float = field(default=0.5, metadata={config.OMIT_DEFAULT: True})
    # filter consistency: batch length [s] of the batch-means autocorrelation time of the NIS
    # (estimation.measures.autocorrelation_time); the χ² bounds use Σ dof / τ degrees of freedom
    nis_batch_s: float = field(default=20.0, metadata={config.OMIT_DEFAULT: True})

    def __post_init__(self):
        if self.mode not in MODES:
            raise ValueError(f"mode must be one of {list(MODES)}, is {self.mode!r}")
        if self.measure not in MEASURES:
            raise ValueError(f"measure must be one of {list(MEASURES)}, is {self.measure!r}")
        if not self.common_mode_sigma > 0:
            raise ValueError(f"common_mode_sigma must be > 0, is {self.common_mode_sigma}")
        if self.identification not in IDENTIFICATION:
            raise ValueError(f"identification must be one of {list(IDENTIFICATION)}, "
                             f"is {self.identification!r}")
        if self.identify_at not in IDENTIFY_AT:
            raise ValueError(f"identify_at must be one of {list(IDENTIFY_AT)}, is {self.identify_at!r}")
        require_positive(self, ["delta_threshold", "integral_threshold_s", "forgetting_time_s", "gap_s"])
        require_non_negative(self, ["warmup_s", "idle_force_n", "idle_min_s", "onset_fraction", "rearm_s",
                             "identify_window_s"])
        if self.saturation not in SATURATION_RULES:
            raise ValueError(f"saturation must be one of {list(SATURATION_RULES)}, is {self.saturation!r}")
        require_positive(self, ["saturation_fraction", "max_pitch_rad", "max_nis_ratio", "wave_band_low_hz",
                         "wave_window_s", "wave_innovation_rms"])
        require_non_negative(self, ["wave_depth_m", "surface_settle_s", "wave_hold_s", "nis_batch_s"])
        if not 0 <= self.min_decidable_fraction <= 1:
            raise ValueError(f"min_decidable_fraction must be in [0, 1], is {self.min_decidable_fraction}")
        if not self.wave_band_high_hz > self.wave_band_low_hz:
            raise ValueError(f"wave_band_high_hz must be > wave_band_low_hz, is {self.wave_band_high_hz}")


@dataclass(frozen=True)
class AnalysisConfig:
    """The whole ``analysis.toml``."""

    ekf: EkfConfig = field(default_factory=EkfConfig)
    detector: DetectorConfig = field(default_factory=DetectorConfig)
    source: str = ""  # file it was loaded from (recorded with every run)


def load_analysis_config(path: str | Path | None = None) -> AnalysisConfig:
    """Load an analysis file (default: the shipped ``mares_logs/data/analysis.toml``).

    Unknown keys and wrong types are :class:`~mares_logs.errors.ConfigError` naming the file."""
    return config.load(AnalysisConfig, path, default_file=DEFAULT_ANALYSIS_FILE, record_source=True)
