"""Plotly figure specifications (plain dicts) for the report's time-series plots.

One figure, one row per quantity, every x axis ``matches`` the first: zooming or
panning any row moves them all (one shared time axis, t [s] since log start). Data go
through :mod:`.decimate` (display only). Units are converted for display here and
only here (pitch in degrees); the results passed in stay SI.
"""

from __future__ import annotations

import math
from contextvars import ContextVar
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..frame import Frame
from . import decimate
from .adapt import Z95, DetectionView, GammaView, InnovationView

COLORS = {"stern": "#1f77b4", "bow": "#ff7f0e", "port": "#2ca02c", "stbd": "#9467bd",
          "ref": "#444444", "delta": "#d62728", "fault": "#c00000", "sim": "#17becf",
          "untrusted": "#e08a00", "undecidable": "rgba(120,120,120,0.18)"}
RAD2DEG = 180.0 / math.pi
#: points per trace for display; :func:`mares_logs.report.html.render` sets it per report
MAX_POINTS: ContextVar[int] = ContextVar("MAX_POINTS", default=decimate.DEFAULT_POINTS)
GAP_FACTOR: ContextVar[float] = ContextVar("GAP_FACTOR", default=decimate.GAP_FACTOR)


def arr(a: np.ndarray, decimals: int = 5) -> list:
    """numpy -> JSON list, NaN/inf -> null (plotly breaks the line there)."""
    a = np.asarray(a, dtype=float)
    out = np.round(a, decimals).astype(object)
    out[~np.isfinite(a)] = None
    return out.tolist()


def line(t, y, name: str, color: str, *, dash: str = "solid", width: float = 1.4,
         max_points: int | None = None, decimals: int = 4, **extra) -> dict[str, Any]:
    tt, yy = decimate.minmax(t, y, max_points or MAX_POINTS.get(), GAP_FACTOR.get())
    tr = {"type": "scatter", "mode": "lines", "name": name, "x": arr(tt, 3), "y": arr(yy, decimals),
          "line": {"color": color, "dash": dash, "width": width}, "connectgaps": False}
    tr.update(extra)
    return tr


def band(t, lo, hi, name: str, color: str, max_points: int | None = None,
         decimals: int = 4) -> list[dict[str, Any]]:
    """Two traces: the lower edge (invisible) and the upper edge filled down to it."""
    tt, ll, hh = decimate.envelope(t, lo, hi, max_points or MAX_POINTS.get(), GAP_FACTOR.get())
    base = {"type": "scatter", "mode": "lines", "x": arr(tt, 3), "line": {"width": 0, "color": color},
            "hoverinfo": "skip", "showlegend": False, "connectgaps": False}
    return [{**base, "name": f"{name} lower", "y": arr(ll, decimals)},
            {**base, "name": name, "y": arr(hh, decimals), "fill": "tonexty",
             "fillcolor": _alpha(color, 0.2), "showlegend": True}]


def _alpha(hex_color: str, a: float) -> str:
    h = hex_color.lstrip("#")
    r, g, b = (int(h[i:i + 2], 16) for i in (0, 2, 4))
    return f"rgba({r},{g},{b},{a})"


@dataclass
class Row:
    key: str  # stable id, used by tests and the in-page checks
    title: str
    y_title: str
    traces: list[dict[str, Any]]
    height: float = 1.0  # relative height
    yaxis: dict[str, Any] = field(default_factory=dict)
    shade: list[tuple[float, float, str]] = field(default_factory=list)  # (t0, t1, why) grey bands
    hlines: list[tuple[float, str, str]] = field(default_factory=list)  # (y, label, color)


# -- rows from the frame ------------------------------------------------------------------

def depth_row(frame: Frame) -> Row | None:
    if not frame.has("depth_m"):
        return None
    traces = [line(*frame.series("depth_m"), "depth z", "#1f3b73", decimals=3)]
    if frame.has("depth_ref_m"):
        traces.append(line(*frame.series("depth_ref_m"), "depth reference z_d", COLORS["ref"],
                           dash="dash", decimals=3))
    return Row("depth", "Depth", "depth [m] (+ down)", traces, 1.2, {"autorange": "reversed"})


def pitch_row(frame: Frame) -> Row | None:
    if not frame.has("pitch_rad"):
        return None
    t, th = frame.series("pitch_rad")
    traces = [line(t, th * RAD2DEG, "pitch θ", "#1f3b73", decimals=2)]
    if frame.has("pitch_ref_rad"):
        tr, thr = frame.series("pitch_ref_rad")
        traces.append(line(tr, thr * RAD2DEG, "pitch reference θ_d", COLORS["ref"], dash="dash", decimals=2))
    return Row("pitch", "Pitch", "pitch [deg] (+ nose up)", traces)


def thrust_row(frame: Frame) -> Row | None:
    traces = []
    for th, dash in (("stern", "solid"), ("bow", "solid"), ("port", "dot"), ("stbd", "dot")):
        col = f"thrust_{th}_n"
        if frame.has(col):
            traces.append(line(*frame.series(col), f"{th} command f_{th[0] if th != 'stbd' else 'r'}",
                               COLORS[th], dash=dash, decimals=2))
    if not traces:
        return None
    return Row("thrust", "Thruster commands", "force [N] (vertical + down)", traces)


def mode_row(frame: Frame) -> Row | None:
    if not frame.has("mode"):
        return None
    t, m = decimate.steps(*frame.series("mode"))
    tr = {"type": "scatter", "mode": "lines", "name": "controller mode", "x": arr(t, 3),
          "y": [str(v) for v in m], "line": {"shape": "hv", "color": "#555", "width": 2}}
    return Row("mode", "Controller mode", "mode", [tr], 0.6, {"type": "category"})


# -- rows from the estimation results -----------------------------------------------------

def gamma_row(g: GammaView, det: DetectionView | None, bands: bool = True) -> Row:
    """γ per thruster (the pair's stern/bow, or every monitored thruster) with 95 % bands."""
    traces: list[dict[str, Any]] = []
    for j, (th, y) in enumerate(g.gamma.items()):
        color = COLORS.get(th, PALETTE[j % len(PALETTE)])
        sym = th[0] if th in ("stern", "bow") else th
        if bands:
            s = g.sd[th]
            traces += band(g.t, y - Z95 * s, y + Z95 * s, f"γ_{sym} 95 % band", color, decimals=3)
        traces.append(line(g.t, y, f"γ_{sym} ({th})" if sym != th else f"γ_{th}", color, width=1.8, decimals=4))
    title = ("Loss of effectiveness γ (0 healthy, 1 dead, > 1 reversed)" if bands else
             "Loss of effectiveness γ per thruster (0 healthy, 1 dead, > 1 reversed)")
    return Row("gamma", title, "γ [-]", traces, 1.3, shade=list(det.undecidable) if det else [],
               hlines=[(0.0, "", "#999"), (1.0, "dead", "#999")])


DELTA_TITLE = "Fault measure δ = |γ_s − γ_b| / √(λ1 + λ2)  (eq. 12)"
DELTA_TITLE_N = "Fault measure δ = max over thrusters of δ_i (eq. 12 generalised, docs/method.md §2.7)"


def delta_row(det: DetectionView, trusted: bool = True, title: str = DELTA_TITLE) -> Row:
    """δ with its threshold; ``trusted=False`` (model mismatch) marks the detections as not trusted."""
    traces = [line(det.t, det.delta, "fault measure δ", COLORS["delta"], width=1.6, decimals=3)]
    if det.detections:
        traces.append({"type": "scatter", "mode": "markers+text",
                       "name": "detections" if trusted else "detections (not trusted)",
                       "x": arr([t for t, _ in det.detections], 3),
                       "y": arr([float(np.interp(t, det.t, det.delta)) for t, _ in det.detections], 3),
                       "text": [th for _, th in det.detections], "textposition": "top center",
                       "marker": {"symbol": "x", "size": 11,
                                  "color": COLORS["fault"] if trusted else COLORS["untrusted"]}})
    return Row("delta", title, "δ [-]", traces, 1.2,
               shade=list(det.undecidable), hlines=[(det.threshold, f"threshold {det.threshold:g}", "#000")])


def statistic_row(det: DetectionView) -> Row | None:
    """Integrated mode: the decision statistic I = ∫(δ − δ_thr)⁺ dt with forgetting, and I_thr."""
    if det.integral is None or det.integral_threshold is None:
        return None
    traces = [line(det.t, det.integral, "decision statistic I", "#8c1c13", width=1.4, decimals=4)]
    thr = det.integral_threshold
    return Row("statistic", "Decision statistic I = ∫(δ − δ_thr)⁺ dt with forgetting (fault when I > I_thr)",
               "I [s]", traces, 0.8, shade=list(det.undecidable), hlines=[(thr, f"I_thr {thr:g} s", "#000")])


def innovation_row(iv: InnovationView) -> Row | None:
    if not iv.normalized:
        return None
    palette = ["#1f3b73", "#2ca02c", "#9467bd", "#8c564b"]
    traces = []
    for (name, v), c in zip(iv.normalized.items(), palette):
        ok = np.isfinite(v)
        traces.append(line(iv.t[ok], v[ok], f"{name} ν/√S", c, width=1.0, decimals=3))
    return Row("innovations", "Normalized innovations ν/√S (about 95 % should lie within ±2)",
               "ν/√S [-]", traces, hlines=[(2.0, "", "#999"), (-2.0, "", "#999")])


def nis_row(iv: InnovationView) -> Row | None:
    ok = iv.nis_dof > 0
    if not ok.any():
        return None
    traces = [line(iv.t[ok], iv.nis[ok], "NIS", "#1f3b73", width=1.0, decimals=3)]
    # reference: the χ² 95 % point for the most common number of measurements per step
    dof = int(np.bincount(iv.nis_dof[ok].astype(int)).argmax())
    from ..estimation.measures import chi2_ppf

    bound = float(chi2_ppf(0.95, dof))
    return Row("nis", f"Normalized innovation squared (χ²({dof}) 95 % point {bound:.2f})", "NIS [-]",
               traces, yaxis={"type": "log"}, hlines=[(bound, f"χ² 95 % ({dof} dof)", "#000")])


SIM_COLORS = ("#17becf", "#e377c2", "#bcbd22")


def comparison_rows(recorded: Frame, runs: list[tuple[str, Frame]]) -> list[Row]:
    """Recorded against each simulated run (as recorded, what-if, ...), one row per signal."""
    rows = []
    for col, title, unit, scale in (("depth_m", "Depth: recorded vs simulated", "depth [m] (+ down)", 1.0),
                                    ("pitch_rad", "Pitch: recorded vs simulated", "pitch [deg]", RAD2DEG),
                                    ("thrust_stern_n", "Stern command: recorded vs simulated", "[N]", 1.0),
                                    ("thrust_bow_n", "Bow command: recorded vs simulated", "[N]", 1.0)):
        sims = [(label, f) for label, f in runs if f.has(col)]
        if not (recorded.has(col) and sims):
            continue
        tr, yr = recorded.series(col)
        traces = [line(tr, yr * scale, "recorded", "#1f3b73")]
        for (label, f), color in zip(sims, SIM_COLORS):
            ts, ys = f.series(col)
            traces.append(line(ts, ys * scale, f"simulated: {label}", color, dash="dash"))
        rows.append(Row(f"cmp_{col}", title, unit, traces,
                        yaxis={"autorange": "reversed"} if col == "depth_m" else {}))
    return rows


# -- assembling one figure ----------------------------------------------------------------

def figure(rows: list[Row], *, events: list[tuple[float, str]] = (),
           t_range: tuple[float, float] | None = None, row_px: int = 190,
           event_color: str | None = None) -> dict[str, Any]:
    """One plotly figure with stacked rows sharing the x axis.

    ``events``: (t_s, label) drawn as dashed vertical lines through every row (fault onsets
    and detections), red unless ``event_color`` says otherwise (e.g. amber: not trusted)."""
    ev_color = event_color or COLORS["fault"]
    n = len(rows)
    weights = np.array([r.height for r in rows], dtype=float)
    gap_px = 52  # between rows: the x tick labels of one row and the title of the next
    margin = {"l": 70, "r": 230, "t": 70, "b": 45}
    height = int(row_px * weights.sum() + gap_px * (n - 1) + margin["t"] + margin["b"])
    gap = gap_px / (height - margin["t"] - margin["b"]) if n > 1 else 0.0
    usable = 1.0 - gap * (n - 1)
    heights = usable * weights / weights.sum()
    layout: dict[str, Any] = {
        "height": height, "margin": margin,
        "hovermode": "x unified", "showlegend": True, "shapes": [], "annotations": [],
        "plot_bgcolor": "#ffffff", "paper_bgcolor": "#ffffff", "font": {"size": 12},
    }
    data: list[dict[str, Any]] = []
    top = 1.0
    for i, row in enumerate(rows, start=1):
        bottom = top - heights[i - 1]
        xa, ya = ("x", "y") if i == 1 else (f"x{i}", f"y{i}")
        xkey, ykey = ("xaxis", "yaxis") if i == 1 else (f"xaxis{i}", f"yaxis{i}")
        lg = "legend" if i == 1 else f"legend{i}"
        layout[xkey] = {"anchor": ya, "domain": [0, 1], "showgrid": True, "gridcolor": "#eee",
                        "zeroline": False, "showticklabels": True, "ticks": "outside",
                        "showspikes": True, "spikemode": "across", "spikethickness": 1}
        if i > 1:
            layout[xkey]["matches"] = "x"
        if i == n:
            layout[xkey]["title"] = {"text": "time since log start t [s]"}
        if t_range is not None and i == 1:
            layout[xkey]["range"] = list(t_range)
        layout[ykey] = {"anchor": xa, "domain": [max(bottom, 0.0), top], "title": {"text": row.y_title},
                        "gridcolor": "#eee", "zeroline": False, **row.yaxis}
        layout[lg] = {"x": 1.01, "y": top, "xanchor": "left", "yanchor": "top", "xref": "paper",
                      "yref": "paper", "font": {"size": 11}, "bgcolor": "rgba(255,255,255,0.8)"}
        layout["annotations"].append({"text": f"<b>{row.title}</b>", "xref": "paper", "yref": "paper",
                                      "x": 0, "y": top, "xanchor": "left", "yanchor": "bottom",
                                      "showarrow": False, "font": {"size": 12}})
        for tr in row.traces:
            data.append({**tr, "xaxis": xa, "yaxis": ya, "legend": lg})
        for a, b, why in row.shade:
            layout["shapes"].append({"type": "rect", "xref": xa, "yref": f"{ya} domain", "x0": a, "x1": b,
                                     "y0": 0, "y1": 1, "fillcolor": COLORS["undecidable"],
                                     "line": {"width": 0}, "layer": "below", "name": f"undecidable: {why}"})
        log_y = row.yaxis.get("type") == "log"  # plotly places shapes on log axes by log10(value)
        for yv, label, color in row.hlines:
            if log_y:
                if yv <= 0:
                    continue
                yv = math.log10(yv)
            layout["shapes"].append({"type": "line", "xref": f"{xa} domain", "yref": ya, "x0": 0, "x1": 1,
                                     "y0": yv, "y1": yv,
                                     "line": {"color": color, "width": 1, "dash": "dash"}})
            if label:
                layout["annotations"].append({"text": label, "xref": f"{xa} domain", "yref": ya, "x": 1,
                                              "y": yv, "xanchor": "right", "yanchor": "bottom",
                                              "showarrow": False, "font": {"size": 10, "color": color}})
        top = bottom - gap
    for i, (t_ev, label) in enumerate(events):
        layout["shapes"].append({"type": "line", "xref": "x", "yref": "paper", "x0": t_ev, "x1": t_ev,
                                 "y0": 0, "y1": 1, "line": {"color": ev_color, "width": 1.5,
                                                            "dash": "dash"}})
        layout["annotations"].append({"text": label, "xref": "x", "yref": "paper", "x": t_ev, "y": 1.0,
                                      "xanchor": "left", "yanchor": "bottom", "showarrow": False,
                                      # above the row title; close events staggered
                                      "yshift": 18 + 13 * (i % 3),
                                      "font": {"size": 11, "color": ev_color}})
    return {"data": data, "layout": layout}


# -- rows for any thruster layout (the N-thruster stage) ------------------------------------
#: one colour per thruster, in the vehicle file's order
PALETTE = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
           "#bcbd22", "#17becf")
_PAIR = ("stern", "bow", "port", "stbd")


def thrust_row_any(frame: Frame) -> Row | None:
    """Every per-thruster force column the frame has beyond the MARES pair (ArduSub m1..m8)."""
    cols = sorted(c for c in frame.columns_present() if c.startswith("thrust_") and c.endswith("_n")
                  and c[len("thrust_"):-2] not in _PAIR)
    if not cols:
        return None
    traces = [line(*frame.series(c), c[len("thrust_"):-2], PALETTE[i % len(PALETTE)], decimals=2)
              for i, c in enumerate(cols)]
    return Row("thrust_any", "Thruster forces (per motor, + along its direction)", "force [N]", traces)
