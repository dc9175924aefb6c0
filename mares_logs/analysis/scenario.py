"""Fault-tolerant control scenarios: a mission run with the in-loop EKF + detector +
reconfiguration (:class:`~mares_logs.control.reconfigure.Reconfigurer`), and the figures
the paper reports for it (section V.B: depth close to the reference with an oscillation
under 10 cm after the switch to bow-only control).

Figures after convergence, over t ∈ [t_switch + settle_s, end]:

* depth error of the noise-free sensor reading (what the paper plots: the nose sensor,
  z − x_s sin θ) and of the true depth of the centre of buoyancy: RMS, mean and
  peak-to-peak;
* the same peak-to-peak for the logged (noisy, quantised) reading, which includes the
  sensor noise (σ of the vehicle file) and so is not an oscillation figure by itself.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from ..control.degraded_config import DegradedConfig, load_degraded_config
from ..control.normal import NormalGains, load_gains
from ..control.reconfigure import Reconfigurer
from ..control.registry import build_controllers
from ..estimation.config import AnalysisConfig, load_analysis_config
from ..sim.closed_loop import SimResult, simulate
from ..sim.mission import Mission
from ..vehicle.dynamics import VerticalModel
from ..vehicle.params import VehicleParams, load_vehicle


@dataclass(frozen=True)
class ErrorFigures:
    rms_m: float
    mean_m: float
    peak_to_peak_m: float


def error_figures(err: np.ndarray) -> ErrorFigures:
    err = np.asarray(err, float)
    err = err[np.isfinite(err)]
    if err.size == 0:
        return ErrorFigures(float("nan"), float("nan"), float("nan"))
    return ErrorFigures(float(np.sqrt(np.mean(err * err))), float(np.mean(err)), float(np.ptp(err)))


@dataclass(frozen=True)
class ScenarioResult:
    mission: str
    fault: dict | None  # the first injected fault (ground truth)
    detection: dict | None  # what the in-loop detector decided
    switch_s: float | None  # time the controller switched
    window_s: tuple[float, float]  # where the figures are computed
    reading: ErrorFigures  # noise-free nose-sensor reading − z_d
    true_depth: ErrorFigures  # true depth z − z_d
    logged_reading_peak_to_peak_m: float  # noisy logged reading − z_d, peak-to-peak
    surge_mean_mps: float
    pitch_mean_rad: float
    pitch_peak_to_peak_rad: float
    bow_saturated_fraction: float  # fraction of the window with |f_bow| at the limit

    def to_dict(self) -> dict:
        return asdict(self)

    def summary(self) -> str:
        d = self.detection
        det = (f"detected a fault at t = {d['detected_s']:.2f} s, identified the {d['thruster']} "
               f"thruster, switched to {d['switched_to']} at t = {d['switched_s']:.2f} s"
               if d else "no fault detected (no reconfiguration)")
        a, b = self.window_s
        return "\n".join([
            f"mission {self.mission}: {det}",
            f"after convergence (t = {a:.1f}–{b:.1f} s), u = {self.surge_mean_mps:.2f} m/s, "
            f"pitch {self.pitch_mean_rad:+.3f} rad (p-p {self.pitch_peak_to_peak_rad:.3f}):",
            f"  depth-sensor reading − z_d: RMS {100 * self.reading.rms_m:.1f} cm, mean "
            f"{100 * self.reading.mean_m:+.1f} cm, peak-to-peak {100 * self.reading.peak_to_peak_m:.1f} cm",
            f"  true depth (CB) − z_d:      RMS {100 * self.true_depth.rms_m:.1f} cm, mean "
            f"{100 * self.true_depth.mean_m:+.1f} cm, "
            f"peak-to-peak {100 * self.true_depth.peak_to_peak_m:.1f} cm",
            f"  logged reading (with sensor noise) peak-to-peak "
            f"{100 * self.logged_reading_peak_to_peak_m:.1f} cm",
        ])


def scenario_figures(res: SimResult, switch_s: float | None, detection: dict | None,
                     settle_s: float = 30.0) -> ScenarioResult:
    tr = res.truth
    t = tr["t_s"].to_numpy()
    start = (switch_s if switch_s is not None else 0.0) + settle_s
    if start >= t[-1]:
        start = t[0] + 0.5 * (t[-1] - t[0])
    sel = t >= start
    zd = tr["depth_ref_m"].to_numpy()
    ft, fd = res.frame.series("depth_m")
    ref_at_ft = np.interp(ft, t, zd)
    logged = (fd - ref_at_ft)[ft >= start]
    lim = res.vehicle.vertical_pair.vertical_limit_n
    fb = tr["f_cmd_bow"].to_numpy()[sel]
    th = tr["theta"].to_numpy()[sel]
    fault = res.ground_truth["faults"][0] if res.ground_truth["faults"] else None
    return ScenarioResult(
        mission=res.mission.name, fault=fault, detection=detection, switch_s=switch_s,
        window_s=(float(t[sel][0]), float(t[-1])),
        reading=error_figures(tr["depth_reading_clean_m"].to_numpy()[sel] - zd[sel]),
        true_depth=error_figures(tr["z"].to_numpy()[sel] - zd[sel]),
        logged_reading_peak_to_peak_m=float(np.ptp(logged)) if logged.size else float("nan"),
        surge_mean_mps=float(np.mean(tr["u"].to_numpy()[sel])),
        pitch_mean_rad=float(np.mean(th)), pitch_peak_to_peak_rad=float(np.ptp(th)),
        bow_saturated_fraction=float(np.mean(np.abs(fb) >= lim - 1e-6)),
    )


def run_reconfiguration(mission: Mission, vehicle: VehicleParams | None = None,
                        degraded: DegradedConfig | None = None, analysis: AnalysisConfig | None = None,
                        normal: NormalGains | None = None, settle_s: float = 30.0, progress=None,
                        ) -> tuple[SimResult, ScenarioResult, Reconfigurer]:
    """Run ``mission`` starting with the normal controller and the in-loop reconfiguration."""
    vp = vehicle if vehicle is not None else load_vehicle()
    mdl = VerticalModel.from_params(vp)
    degraded = degraded if degraded is not None else load_degraded_config(model=mdl)
    analysis = analysis if analysis is not None else load_analysis_config()
    normal = normal if normal is not None else load_gains(overrides=mission.controller)
    ctrls = build_controllers(mdl, degraded, normal)
    sup = Reconfigurer(vp, {m: c for m, c in ctrls.items() if m != "normal"}, analysis,
                       settings=degraded.supervisor)
    res = simulate(mission, vp, controller=ctrls["normal"], supervisor=sup, progress=progress)
    det = sup.detection.to_dict() if sup.detection else None
    switch = sup.detection.switched_s if sup.detection else None
    return res, scenario_figures(res, switch, det, settle_s), sup
