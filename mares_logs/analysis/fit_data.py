"""From a :class:`~mares_logs.frame.Frame` to the arrays the window fit reads.

* A uniform grid t_k = t_0 + k·Δt over the whole log (Δt = ``fit.step_s``). The thruster
  commands and the surge speed are inputs, held from each of their samples to the next
  (zero-order hold: that is how a command acts); the thruster-lag state at each grid point
  is the exact lag response to the held commands from the start of the log.
* Measurements stay at their own sample times (never resampled): each sample is matched to
  the grid step that contains it, and the simulated output is interpolated linearly within
  that step (exact when samples fall on the grid, as in simulated logs).
* The surge speed is smoothed with a centred moving average of ``surge_smooth_s``: it is
  an input of the model, and its sensor noise would otherwise act as a disturbance.
* Usable grid points: all three measurements (depth reading, θ, q) and the commands have
  samples no more than ``gap_s`` apart around the point, the depth reading is at least
  ``min_depth_m`` once corrected by the file's lever arm (away from the surface, where the
  buoyancy changes as the hull breaks the surface; the reading's offset is unknown, hence the
  margin), and the point is inside the requested time range.
  Usable stretches are cut into windows of ``window_s``; a left-over shorter than
  ``min_window_s`` is dropped (counted).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import AnalysisError, MissingChannelError
from ..vehicle import VehicleParams
from . import _sim_kernels as S
from .config import FitConfig

REQUIRED = ("depth_m", "pitch_rad", "pitch_rate_rad_s", "thrust_stern_n", "thrust_bow_n")
CHANNELS = ("depth_m", "pitch_rad", "pitch_rate_rad_s")
#: sample times within this of a grid time are on it (frame times relative to a Unix epoch carry
#: float64 rounding of ~1e-7 s; a sample read as just after its grid time would act one step late)
TIME_TOL_S = 1e-5


@dataclass
class Channel:
    """The samples of one measurement inside the windows."""

    name: str
    t: np.ndarray  # sample times [s]
    y: np.ndarray  # values
    k: np.ndarray  # grid step containing the sample (flat output index is offset[w] + k − k0[w])
    frac: np.ndarray  # position inside the step, 0 … 1
    window: np.ndarray  # window index of each sample
    sigma: float  # sensor σ from the vehicle file


@dataclass
class FitData:
    """Grid inputs, windows and measurement samples of one analysed time range."""

    source: str
    dt: float
    t_grid: np.ndarray
    fcmd_stern: np.ndarray  # held commands on the grid [N]
    fcmd_bow: np.ndarray
    f_lag_stern: np.ndarray  # thruster force after the lag at each grid point [N]
    f_lag_bow: np.ndarray
    u: np.ndarray  # held (smoothed) surge speed [m/s]
    udot: np.ndarray  # its rate [m/s²] (smoothed derivative)
    tau: float
    k0: np.ndarray  # first grid index of each window
    nsteps: np.ndarray  # steps per window
    offset: np.ndarray  # first row of each window in the flat output
    channels: dict[str, Channel]
    surge_source: str
    counts: dict[str, float] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)

    @property
    def n_windows(self) -> int:
        return int(self.k0.size)

    @property
    def n_points(self) -> int:
        return int((self.nsteps + 1).sum())

    @property
    def fitted_s(self) -> float:
        return float(self.nsteps.sum() * self.dt)

    def window_mask(self, keep: np.ndarray) -> FitData:
        """The same data restricted to the windows where ``keep`` is True."""
        keep = np.asarray(keep, bool)
        old_idx = np.flatnonzero(keep)
        remap = -np.ones(self.n_windows, int)
        remap[old_idx] = np.arange(old_idx.size)
        nsteps = self.nsteps[keep]
        offset = np.concatenate([[0], np.cumsum(nsteps + 1)[:-1]]).astype(np.int64)
        chans = {}
        for name, ch in self.channels.items():
            sel = keep[ch.window]
            chans[name] = Channel(
                name, ch.t[sel], ch.y[sel], ch.k[sel], ch.frac[sel], remap[ch.window[sel]], ch.sigma
            )
        out = FitData(
            **{
                **self.__dict__,
                "k0": self.k0[keep],
                "nsteps": nsteps,
                "offset": offset,
                "channels": chans,
                "counts": dict(self.counts),
                "warnings": list(self.warnings),
            }
        )
        return out

    def window_times(self) -> tuple[np.ndarray, np.ndarray]:
        t0 = self.t_grid[self.k0]
        return t0, t0 + self.nsteps * self.dt


def _source(frame) -> str:
    return frame.meta.source_path or "frame"


def _held_on_grid(t_s: np.ndarray, v: np.ndarray, tg: np.ndarray) -> np.ndarray:
    """Zero-order hold of samples (t_s, v) at grid times tg (NaN before the first sample)."""
    i = np.searchsorted(t_s, tg + TIME_TOL_S, side="right") - 1
    out = np.full(tg.size, np.nan)
    ok = i >= 0
    out[ok] = v[i[ok]]
    return out


def _smooth(x: np.ndarray, n: int) -> np.ndarray:
    """Centred moving average over n grid points (edges: the available points)."""
    if n <= 1 or x.size < 2:
        return x
    c = np.concatenate([[0.0], np.cumsum(x)])
    i = np.arange(x.size)
    lo = np.maximum(i - n // 2, 0)
    hi = np.minimum(i + n - n // 2, x.size)
    return (c[hi] - c[lo]) / (hi - lo)


def _gap_ok(t_s: np.ndarray, tg: np.ndarray, gap_s: float) -> np.ndarray:
    """Grid points whose surrounding samples (previous and next) are at most gap_s apart."""
    if t_s.size == 0:
        return np.zeros(tg.size, bool)
    i = np.searchsorted(t_s, tg + TIME_TOL_S, side="right")
    prev = np.where(i > 0, t_s[np.maximum(i - 1, 0)], -np.inf)
    nxt = np.where(i < t_s.size, t_s[np.minimum(i, t_s.size - 1)], np.inf)
    return (tg - prev <= gap_s) & (nxt - tg <= gap_s)


def check_channels(frame) -> None:
    missing = [c for c in REQUIRED if not frame.has(c)]
    if missing:
        raise MissingChannelError(
            f"{_source(frame)}: model-error diagnosis needs column(s) {missing} which the log does not "
            f"provide (present: {sorted(frame.columns_present())})"
        )


def build_fit_data(
    frame,
    vehicle: VehicleParams,
    cfg: FitConfig,
    *,
    t_range: tuple[float, float] | None = None,
) -> FitData:
    """Grid, inputs, usable windows and measurement samples for ``t_range`` of the frame."""
    check_channels(frame)
    src = _source(frame)
    warnings: list[str] = []
    ts, fs = frame.series("thrust_stern_n")
    tb, fb = frame.series("thrust_bow_n")
    if frame.has("surge_mps"):
        tu, uu = frame.series("surge_mps")
        surge_source = "surge_mps"
    elif frame.has("surge_ref_mps"):
        tu, uu = frame.series("surge_ref_mps")
        surge_source = "surge_ref_mps"
        warnings.append("no surge_mps in the log: the surge reference is used as surge speed")
    else:
        tu, uu = np.empty(0), np.empty(0)
        surge_source = "zero"
        warnings.append("no surge speed in the log: assumed 0 m/s (hovering)")
    meas = {c: frame.series(c) for c in CHANNELS}
    t_first = max(ts[0], tb[0], *(meas[c][0][0] for c in CHANNELS))
    t_last = min(ts[-1] + cfg.gap_s, tb[-1] + cfg.gap_s, *(meas[c][0][-1] for c in CHANNELS))
    if not t_last > t_first:
        raise AnalysisError(f"{src}: no stretch where commands and measurements are all present")
    dt = cfg.step_s
    n = int(np.floor((t_last - t_first) / dt)) + 1
    tg = t_first + dt * np.arange(n)
    fcs, fcb = _held_on_grid(ts, fs, tg), _held_on_grid(tb, fb, tg)
    u = _held_on_grid(tu, uu, tg) if tu.size else np.zeros(n)
    u = np.where(np.isnan(u), 0.0, u)
    if cfg.surge_smooth_s > 0 and tu.size:
        u = _smooth(u, max(int(round(cfg.surge_smooth_s / dt)), 1))
    udot = np.gradient(u, dt) if n > 1 else np.zeros(n)
    if cfg.surge_smooth_s > 0 and tu.size:
        udot = _smooth(udot, max(int(round(cfg.surge_smooth_s / dt)), 1))
    tau = float(vehicle.vertical_pair.time_constant_s)
    fls = S.lag_response(np.ascontiguousarray(fcs), dt, tau, float(fcs[0]))
    flb = S.lag_response(np.ascontiguousarray(fcb), dt, tau, float(fcb[0]))

    ok = np.isfinite(fcs) & np.isfinite(fcb) & np.isfinite(u)
    ok &= _gap_ok(ts, tg, cfg.gap_s) & _gap_ok(tb, tg, cfg.gap_s)
    for c in CHANNELS:
        ok &= _gap_ok(meas[c][0], tg, cfg.gap_s)
    depth_held = _held_on_grid(*meas["depth_m"], tg)
    pitch_held = _held_on_grid(*meas["pitch_rad"], tg)
    # depth of the CB from the reading with the file's lever arm (the offset is unknown)
    shallow = ~(depth_held + vehicle.sensors.depth_x_m * np.sin(pitch_held) >= cfg.min_depth_m)
    wild = ~(np.abs(pitch_held) < 1.2)
    counts = {
        "grid_points": int(n),
        "grid_points_gaps": int((~ok).sum()),
        "grid_points_shallow": int((ok & shallow).sum()),
        "grid_points_pitch_over_1p2rad": int((ok & wild).sum()),
    }
    ok &= ~shallow & ~wild
    if t_range is not None:
        inside = (tg >= t_range[0] - TIME_TOL_S) & (tg <= t_range[1] + TIME_TOL_S)
        counts["grid_points_outside_range"] = int((ok & ~inside).sum())
        ok &= inside

    # usable runs -> windows
    wn = int(round(cfg.window_s / dt))
    wmin = int(round(cfg.min_window_s / dt))
    k0s, ns = [], []
    dropped_s = 0.0
    d = np.diff(np.concatenate([[0], ok.astype(np.int8), [0]]))
    for a, b in zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1)):
        steps = b - 1 - a  # grid points a … b−1
        nw, r = divmod(steps, wn)
        lens = [wn] * nw
        if r >= wmin:
            lens.append(r)
        elif r > 0 and nw > 0:
            lens[-1] += r  # a short tail joins the last window
        elif r > 0:
            dropped_s += r * dt
        j = a
        for take in lens:
            k0s.append(j)
            ns.append(take)
            j += take
    counts["dropped_short_stretches_s"] = round(dropped_s, 3)
    k0 = np.asarray(k0s, dtype=np.int64)
    nsteps = np.asarray(ns, dtype=np.int64)
    offset = np.concatenate([[0], np.cumsum(nsteps + 1)[:-1]]).astype(np.int64) if k0.size else k0
    sig = {
        "depth_m": vehicle.sensors.depth_sigma_m,
        "pitch_rad": vehicle.sensors.pitch_sigma_rad,
        "pitch_rate_rad_s": vehicle.sensors.pitch_rate_sigma_rad_s,
    }
    chans = {}
    wstart = tg[k0] if k0.size else np.empty(0)
    wend = tg[k0 + nsteps] if k0.size else np.empty(0)
    for c in CHANNELS:
        t, y = meas[c]
        fin = np.isfinite(y)
        t, y = t[fin], y[fin]
        wi = np.searchsorted(wstart, t + TIME_TOL_S, side="right") - 1
        inside = wi >= 0
        inside[inside] &= t[inside] <= wend[wi[inside]] + TIME_TOL_S
        t, y, wi = t[inside], y[inside], wi[inside]
        kf = (t - t_first) / dt
        k = np.floor(kf + TIME_TOL_S / dt).astype(np.int64)
        k = np.minimum(
            k, k0[wi] + nsteps[wi] - 1
        )  # the last sample of a window interpolates in its last step
        frac = np.clip(kf - k, 0.0, 1.0)
        chans[c] = Channel(c, t, y, k, frac, wi, float(sig[c]))
    counts["windows"] = int(k0.size)
    counts["fitted_s"] = round(float(nsteps.sum() * dt), 3)
    for c in CHANNELS:
        counts[f"samples_{c}"] = int(chans[c].t.size)
    return FitData(
        src,
        dt,
        tg,
        fcs,
        fcb,
        fls,
        flb,
        u,
        udot,
        tau,
        k0,
        nsteps,
        offset,
        chans,
        surge_source,
        counts,
        warnings,
    )
