"""Inputs for report tests: a synthetic frame built with ``assemble``, a trace built from
made-up arrays in the estimation stage's own :class:`Trace` type, and the real detector and
verdict run on it; the replay stage's real result on a shipped sample; a diagnosis result of
its real type. The synthetic numbers exercise the drawing and the wording, they are not physics."""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pandas as pd

from mares_logs.estimation import DetectorConfig, EkfConfig, Trace, detect, state_names
from mares_logs.frame import FrameMeta, Provenance, Signal, assemble

MEAS = ("depth_m", "pitch_rad", "pitch_rate_rad_s", "heave_mps")
STATES = state_names(EkfConfig(use_bias_states=True))  # the estimation stage's own state names


def make_frame(duration_s: float = 120.0, rate_hz: float = 20.0, fault_at_s: float | None = 60.0,
               gap: tuple[float, float] | None = (30.0, 33.0), name: str = "synthetic.mcap",
               idle_bow: tuple[float, float] | None = None):
    t = np.arange(0.0, duration_s, 1.0 / rate_hz)
    zd = np.where(t < 10, 0.2 * t, 2.0) + 0.5 * np.sin(2 * np.pi * t / 40.0)
    z = zd + 0.05 * np.sin(2 * np.pi * t / 7.0)
    th = 0.05 * np.sin(2 * np.pi * t / 15.0)
    fs = 3.0 + 2.0 * np.sin(2 * np.pi * t / 11.0)
    fb = 2.5 + 2.0 * np.cos(2 * np.pi * t / 9.0)
    if idle_bow is not None:
        fb = np.where((t >= idle_bow[0]) & (t < idle_bow[1]), 0.0, fb)
    keep = np.ones(t.size, dtype=bool)
    if gap is not None:
        keep = ~((t > gap[0]) & (t < gap[1]))
    tm = t[::10]
    mode = np.where(tm < (fault_at_s or 1e9) + 2.0, "normal", "bow_only").astype(object)
    sigs = [
        Signal("depth_m", t[keep], z[keep], Provenance("/nav/depth", "data")),
        Signal("depth_ref_m", t, zd),
        Signal("pitch_rad", t, th),
        Signal("pitch_rate_rad_s", t, np.gradient(th, t)),
        Signal("thrust_stern_n", t, fs),
        Signal("thrust_bow_n", t, fb),
        Signal("mode", tm, mode),
    ]
    events = pd.DataFrame({"t_s": [0.0, (fault_at_s or 50.0) + 2.0], "kind": ["message", "mode_change"],
                           "text": ["mission start", "bow_only"], "source": ["/log", "/mode"]})
    frame, _ = assemble(sigs, t0=0.0, events=events,
                        meta=FrameMeta(source_path=name, source_format="mcap", mapping="test",
                                       vehicle="MARES (test)", start_time_unix_s=1.7e9))
    return frame


def make_trace(frame, fault_at_s: float | None = 60.0, seed: int = 0) -> Trace:
    rng = np.random.default_rng(seed)
    t = frame.t
    n = t.size
    x = np.zeros((n, len(STATES)))
    x[:, 0] = frame.data["depth_m"].interpolate().bfill().to_numpy()
    gb = np.where(t > (fault_at_s if fault_at_s is not None else 1e9), 0.95, 0.0)
    x[:, 4] = 0.03 * np.sin(t / 9.0)
    x[:, 5] = gb + 0.03 * np.cos(t / 7.0)
    var = 0.25 * np.exp(-t / 5.0) + 0.004
    pg = np.zeros((n, 2, 2))
    pg[:, 0, 0] = var
    pg[:, 1, 1] = var
    inn = rng.normal(size=(n, 4)) * np.array([0.02, 0.01, 0.02, np.nan])
    inn[frame.data["depth_m"].isna().to_numpy(), 0] = np.nan  # depth absent: no depth innovation
    sv = np.tile([0.02 ** 2, 0.01 ** 2, 0.02 ** 2, np.nan], (n, 1))
    sv[np.isnan(inn)] = np.nan
    nis = np.nansum(inn ** 2 / sv, axis=1)
    dof = np.isfinite(inn).sum(axis=1)
    dof[0] = 0
    fs = frame.data["thrust_stern_n"].ffill().to_numpy()
    fb = frame.data["thrust_bow_n"].ffill().to_numpy()
    return Trace(t=t, state_names=STATES, x=x, p_diag=np.tile(var[:, None], (1, len(STATES))), p_gamma=pg,
                 meas_names=MEAS, innovation=inn, innovation_var=sv, nis=nis, nis_dof=dof,
                 f_stern_cmd_n=fs, f_bow_cmd_n=fb, surge_mps=np.zeros(n),
                 config={"ekf": {"q_gamma_1_s": 0.02}}, config_hash="abc123",
                 warnings=["no surge speed in the log: assumed 0 m/s (hovering)"])


def make_detection(trace: Trace, mode: str = "threshold"):
    return detect(trace, DetectorConfig(mode=mode))


def make_fdi(trace: Trace, det=None):
    """The estimation stage's whole result (verdict included) for a trace and its detection."""
    from mares_logs.estimation import AnalysisConfig
    from mares_logs.estimation.fdi import judge

    det = det if det is not None else make_detection(trace)
    return judge(trace, det, AnalysisConfig(detector=det.config))


def make_inputs(duration_s: float = 120.0, rate_hz: float = 20.0, fault_at_s: float | None = 60.0, **kw):
    from mares_logs.report import ReportInputs, RunProvenance

    frame = make_frame(duration_s, rate_hz, fault_at_s, **kw)
    trace = make_trace(frame, fault_at_s)
    return ReportInputs(frame=frame, fdi=make_fdi(trace),
                        config={"detector": {"delta_threshold": 3.0}},
                        provenance=RunProvenance(log_path="synthetic.mcap", log_sha256="ab" * 32,
                                                 config_hash="abc123"))


# -- the later stages' real result types (replay/compare, diagnosis), on real or small inputs ------

SAMPLE_FAULT_LOG = Path(__file__).resolve().parents[1] / "sample_logs" / "stern_dead_transit.mcap"


@functools.lru_cache(maxsize=1)
def make_replay():
    """The replay stage's real result on a shipped sample (stern dies at 40 s): as recorded and
    the what-if reconfiguration (120 s)."""
    from mares_logs.analysis.replay import replay
    from mares_logs.ingest import load_input
    from mares_logs.vehicle import load_vehicle

    return replay(load_input(SAMPLE_FAULT_LOG), load_vehicle(), "as_recorded", what_if=True)


def make_diagnosis():
    """A diagnosis stage result (its real type) with one significant correction."""
    from mares_logs.analysis.diagnose import Diagnosis
    from mares_logs.analysis.identify import ParameterEstimate

    est = ParameterEstimate("buoyancy_margin_n", "buoyancy margin", "N", 3.0, 7.9, 0.4, (7.1, 8.7), "estimated")
    return Diagnosis(source="dive", status="ok", reason="", parameters={"buoyancy_margin_n": est},
                     depth_offset_m=None, depth_offset_se_m=None, depth_offset_note="", attribution=None,
                     improvement=None, improvement_note="", warnings=["short fit window"], fit_range_s=(0.0, 60.0),
                     holdout_range_s=None, detector_events=[], residual_rms={}, residual_sigma_ratio={},
                     excitation={}, counts={"fit_windows": 7, "fitted_s": 56.0}, vehicle_source="")
