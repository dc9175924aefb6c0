"""γ trends per thruster across a vehicle's dives (docs/fleet.md "γ trends").

For each vehicle and thruster, the dives' γ (``gamma_mean`` of the results dataset, the mean
over the dive's decidable time) are ordered by start time (log name where a log has no absolute
time) and numbered 0, 1, …; an ordinary least-squares line γ = a + b·n is fitted, with the
slope's standard error from the residual scatter (so dive-to-dive scatter from model errors
widens it; the filter's per-dive interval is shown, not used as weight, since it ignores those
errors). A thruster is flagged when b exceeds ``z_warn`` standard errors above 0: the warning
gives the fitted γ at the last dive and the projected number of dives until the line reaches
``gamma_limit``, with the range from the slope's 95 % interval (open-ended when that interval
reaches 0). Dives with a model mismatch, not analysed, or judged over too little of the dive
do not enter.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from html import escape
from pathlib import Path
from typing import Any

import numpy as np

from .. import config as _config

Z95 = 1.959963984540054


@dataclass(frozen=True)
class TrendConfig:
    gamma_limit: float = 0.5
    min_dives: int = 8
    z_warn: float = 3.0
    min_decidable_fraction: float = 0.2
    verdicts: tuple[str, ...] = ("no_fault", "fault", "undecidable")


@dataclass(frozen=True)
class ThresholdConfig:
    block_s: float = 30.0
    min_block_fraction: float = 0.9
    min_blocks: int = 30
    verdicts: tuple[str, ...] = ("no_fault",)
    fault_dives: int = 12
    fault_gamma: float = 0.5
    fault_seed0: int = 90000


@dataclass(frozen=True)
class FleetConfig:
    trends: TrendConfig = field(default_factory=TrendConfig)
    thresholds: ThresholdConfig = field(default_factory=ThresholdConfig)
    source: str = ""


def load_fleet_config(path: str | Path | None = None) -> FleetConfig:
    """The fleet settings (default: the shipped ``mares_logs/data/fleet.toml``)."""
    return _config.load(FleetConfig, path, default_file="fleet.toml", record_source=True)


@dataclass(frozen=True)
class Trend:
    vehicle: str
    thruster: str
    dives: int  # dives that entered the fit
    dive_logs: tuple[str, ...]
    start_utc: tuple[str, ...]  # ISO time of each dive ("" where the log has none)
    gamma: tuple[float, ...]  # each dive's γ (mean over decidable time)
    ci95: tuple[tuple[float, float], ...]
    slope_per_dive: float = float("nan")
    slope_se: float = float("nan")
    intercept: float = float("nan")
    last_fitted: float = float("nan")  # fitted γ at the last dive
    last_fitted_se: float = float("nan")
    dives_to_limit: float = float("nan")  # projected dives after the last one until γ = limit
    dives_to_limit_range: tuple[float, float] = (float("nan"), float("nan"))
    limit: float = float("nan")
    warning: str = ""
    note: str = ""  # why no trend was fitted

    @property
    def z(self) -> float:
        return self.slope_per_dive / self.slope_se if self.slope_se > 0 else float("nan")

    def to_dict(self) -> dict[str, Any]:
        def n(x):
            return float(x) if x is not None and math.isfinite(x) else None

        return {"vehicle": self.vehicle, "thruster": self.thruster, "dives": self.dives,
                "slope_per_dive": n(self.slope_per_dive), "slope_se": n(self.slope_se), "z": n(self.z),
                "intercept": n(self.intercept), "last_fitted": n(self.last_fitted),
                "last_fitted_se": n(self.last_fitted_se), "limit": n(self.limit),
                "dives_to_limit": n(self.dives_to_limit),
                "dives_to_limit_range": [n(self.dives_to_limit_range[0]), n(self.dives_to_limit_range[1])],
                "warning": self.warning, "note": self.note,
                "points": [{"log": lg, "start_utc": s, "gamma": n(g), "ci95": [n(c[0]), n(c[1])]}
                           for lg, s, g, c in zip(self.dive_logs, self.start_utc, self.gamma, self.ci95)]}


def fit_trend(vehicle: str, thruster: str, points: list[dict[str, Any]], cfg: TrendConfig) -> Trend:
    """The trend of one thruster from its dives' rows (already filtered and ordered)."""
    g = np.array([p["gamma_mean"] for p in points], float)
    base = Trend(vehicle, thruster, len(points), tuple(p["log"] for p in points),
                 tuple(p.get("start") or "" for p in points), tuple(g.tolist()),
                 tuple((float(p["gamma_ci95_low"]), float(p["gamma_ci95_high"])) for p in points),
                 limit=cfg.gamma_limit)
    if len(points) < max(cfg.min_dives, 3):
        return _with(base, note=f"{len(points)} usable dives, fewer than the {max(cfg.min_dives, 3)} needed")
    x = np.arange(len(points), dtype=float)
    xm = x.mean()
    sxx = float(np.sum((x - xm) ** 2))
    b = float(np.sum((x - xm) * (g - g.mean())) / sxx)
    a = float(g.mean() - b * xm)
    resid = g - (a + b * x)
    s2 = float(np.sum(resid ** 2) / (len(x) - 2))
    se_b = math.sqrt(s2 / sxx)
    last = a + b * x[-1]
    se_last = math.sqrt(s2 * (1.0 / len(x) + (x[-1] - xm) ** 2 / sxx))
    lim = cfg.gamma_limit
    to_lim, rng = float("nan"), (float("nan"), float("nan"))
    warning = ""
    z = b / se_b if se_b > 0 else (math.inf if b > 0 else 0.0)
    if last >= lim and z >= cfg.z_warn:
        to_lim, rng = 0.0, (0.0, 0.0)
        warning = (f"{vehicle} {thruster}: γ at the limit {lim:g} already (fitted {last:.2f} at the last dive, "
                   f"rising {b:+.4f}/dive ± {se_b:.4f})")
    elif z >= cfg.z_warn:
        to_lim = (lim - last) / b
        hi_b, lo_b = b + Z95 * se_b, b - Z95 * se_b
        rng = ((lim - last) / hi_b, (lim - last) / lo_b if lo_b > 0 else math.inf)
        upper = "∞" if not math.isfinite(rng[1]) else f"{rng[1]:.0f}"
        warning = (f"{vehicle} {thruster}: γ rising {b:+.4f}/dive ± {se_b:.4f} ({z:.1f} σ), fitted {last:.2f} at "
                   f"the last dive; reaches the limit {lim:g} in about {to_lim:.0f} dives (95 %: {rng[0]:.0f}–{upper})")
    return _with(base, slope_per_dive=b, slope_se=se_b, intercept=a, last_fitted=last, last_fitted_se=se_last,
                 dives_to_limit=to_lim, dives_to_limit_range=rng, warning=warning)


def _with(t: Trend, **kw) -> Trend:
    from dataclasses import replace

    return replace(t, **kw)


def _iso(v) -> str:
    if v is None:
        return ""
    if isinstance(v, (int, float)):
        if not math.isfinite(v):
            return ""
        import datetime as _dt

        return _dt.datetime.fromtimestamp(float(v), _dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
    try:
        import pandas as pd

        if pd.isna(v):
            return ""
        return pd.Timestamp(v).strftime("%Y-%m-%dT%H:%M:%SZ")
    except (TypeError, ValueError):
        return str(v)


def trends_from_rows(rows, cfg: TrendConfig | None = None) -> list[Trend]:
    """Every (vehicle, thruster) trend from results rows (dicts, or a DataFrame's records)."""
    cfg = cfg or load_fleet_config().trends
    if hasattr(rows, "to_dict"):
        rows = rows.to_dict("records")
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for r in rows:
        g, frac = r.get("gamma_mean"), r.get("decidable_fraction")
        if (not r.get("thruster") or r.get("verdict") not in cfg.verdicts or g is None or not math.isfinite(g)
                or frac is None or not math.isfinite(frac) or frac < cfg.min_decidable_fraction
                or r.get("gamma_ci95_low") is None or not math.isfinite(r["gamma_ci95_low"])):
            continue
        groups.setdefault((str(r["vehicle"]), str(r["thruster"])), []).append({**r, "start": _iso(r.get("start_utc"))})
    out = []
    for (veh, thr), pts in sorted(groups.items()):
        dated = all(p["start"] for p in pts)
        pts.sort(key=(lambda p: (p["start"], p["log"])) if dated else (lambda p: p["log"]))
        out.append(fit_trend(veh, thr, pts, cfg))
    return out


def trends_section(trends: list[Trend]) -> str:
    """The fleet index's section: one row per vehicle and thruster."""
    if not trends:
        return ""
    rows = []
    for t in trends:
        d = t.to_dict()
        slope = "—" if d["slope_per_dive"] is None else f"{t.slope_per_dive:+.4f} ± {t.slope_se:.4f}"
        last = "—" if d["last_fitted"] is None else f"{t.last_fitted:.3f} ± {Z95 * t.last_fitted_se:.3f}"
        if d["dives_to_limit"] is None:
            to = "—"
        else:
            hi = t.dives_to_limit_range[1]
            hi_s = "∞" if not math.isfinite(hi) else f"{hi:.0f}"
            to = f"{t.dives_to_limit:.0f} ({t.dives_to_limit_range[0]:.0f}–{hi_s})"
        cls = " class='st-fault'" if t.warning else ""
        note = f"<b>{escape(t.warning)}</b>" if t.warning else escape(t.note or "no trend")
        rows.append(f"<tr{cls}><td>{escape(t.vehicle)}</td><td>{escape(t.thruster)}</td><td>{t.dives}</td>"
                    f"<td>{escape(last)}</td><td>{escape(slope)}</td><td>{escape(to)}</td>"
                    f"<td>{note}</td></tr>")
    n_warn = sum(bool(t.warning) for t in trends)
    return ("<section class='part' id='trends'><h2 class='sec'>γ trends per thruster "
            f"({n_warn} warning{'s' if n_warn != 1 else ''})</h2>"
            "<p class='note'>Each dive's γ (mean over its decidable time), in dive order; least-squares line, "
            "slope ± standard error per dive; dives to the limit projected from the last dive (95 % range). "
            "<code>mares-analyze trends OUT</code> draws them.</p>"
            "<table class='fleet sortable'><thead><tr><th>vehicle</th><th>thruster</th><th>dives</th>"
            "<th>γ fitted at last dive (95 %)</th><th>slope per dive</th><th>dives to limit</th><th>warning</th>"
            f"</tr></thead><tbody>{''.join(rows)}</tbody></table></section>")


def trends_page(trends: list[Trend], title: str, plotly_src: str | None = None) -> str:
    """An HTML page: per vehicle, γ of each thruster against its dives (date or number) with
    the per-dive 95 % interval, the fitted line with its 95 % band, and the limit."""
    import json

    import plotly.graph_objects as go

    from ..report import templates

    figs = []
    for veh in sorted({t.vehicle for t in trends}):
        fig = go.Figure()
        for k, t in enumerate([t for t in trends if t.vehicle == veh]):
            x = list(t.start_utc) if all(t.start_utc) else list(range(t.dives))
            g = np.array(t.gamma)
            lo = np.array([c[0] for c in t.ci95])
            hi = np.array([c[1] for c in t.ci95])
            color = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#7f7f7f"][k % 8]
            fig.add_trace(go.Scatter(x=x, y=g.tolist(), mode="markers", name=f"{t.thruster} γ per dive",
                                     marker={"color": color, "size": 5},
                                     error_y={"type": "data", "symmetric": False, "array": (hi - g).tolist(),
                                              "arrayminus": (g - lo).tolist(), "thickness": 1}))
            if math.isfinite(t.slope_per_dive):
                n = np.arange(t.dives, dtype=float)
                fit = t.intercept + t.slope_per_dive * n
                fig.add_trace(go.Scatter(x=x, y=fit.tolist(), mode="lines", line={"color": color, "dash": "dash"},
                                         name=f"{t.thruster} fit {t.slope_per_dive:+.4f}/dive"
                                              + (" ⚠" if t.warning else "")))
        fig.add_hline(y=trends[0].limit, line={"color": "#b00020", "dash": "dot"},
                      annotation_text=f"limit {trends[0].limit:g}")
        fig.update_layout(title=f"{veh}: γ per thruster by dive", xaxis_title="dive start (UTC) or dive number",
                          yaxis_title="γ (loss of effectiveness)", height=420, margin={"t": 50, "l": 60, "r": 20})
        figs.append(fig)
    divs, data = [], []
    for i, fig in enumerate(figs):
        divs.append(f"<div id='trend{i}' class='plot'></div>")
        data.append(json.loads(fig.to_json()))
    script = ("<script>window.addEventListener('load', function () { var F = "
              + json.dumps(data).replace("</", "<\\/")
              + "; F.forEach(function (f, i) { Plotly.newPlot('trend' + i, f.data, f.layout); }); });</script>")
    body = trends_section(trends) + "".join(divs) + script
    return templates.page(escape(title), f"<h1>{escape(title)}</h1>", body, plotly_src=plotly_src)
