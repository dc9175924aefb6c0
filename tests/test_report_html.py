"""The HTML report: self-contained, verdict first, sections rendered from what is given."""

from __future__ import annotations

import json
import re
from dataclasses import replace

import numpy as np
import pytest
from _report_helpers import make_detection, make_diagnosis, make_fdi, make_frame, make_inputs, make_replay, make_trace

from mares_logs.estimation import AnalysisConfig, DetectorConfig
from mares_logs.estimation.fdi import judge
from mares_logs.report import ReportInputs, RunProvenance, file_sha256, render, write_report
from mares_logs.report.summary import fmt_duration, mission_summary, verdict_lines

FIG = re.compile(r"<script type='application/json' id='fig-([\w-]+)'>(.*?)</script>", re.S)


def _figures(html: str) -> dict[str, dict]:
    return {m.group(1): json.loads(m.group(2).replace("<\\/", "</")) for m in FIG.finditer(html)}


def test_report_is_self_contained_and_verdict_comes_first(tmp_path):
    inputs = make_inputs()
    s = write_report(inputs, tmp_path / "r.html")
    html = (tmp_path / "r.html").read_text()
    assert s.status == "fault" and s.faulty_thrusters == ["bow"]
    # nothing loaded from the network: no external scripts, styles, fonts or images
    assert not re.search(r"<(script|link|img|iframe)[^>]+(src|href)\s*=\s*['\"]?(https?:)?//", html, re.I)
    assert "@import" not in html and "fonts.googleapis" not in html
    assert "Plotly" in html and len(html) > 1_000_000  # plotly.js inline
    # order on the page: verdict, mission, quality, plots, ..., configuration, provenance
    idx = [html.index(f"id='{k}'") for k in ("verdict", "mission", "quality", "timeseries", "comparison",
                                             "diagnosis", "configuration", "provenance")]
    assert idx == sorted(idx)
    verdict_html = html[idx[0]:idx[1]]
    # the headline is the estimation stage's verdict text, as fdi prints it
    assert s.headline == inputs.fdi.verdict.text and s.headline.startswith("FAULT on bow thruster")
    assert f"<h2 class='verdict-text'>{s.headline}</h2>" in verdict_html and "60.0 s" in verdict_html
    assert "95 % interval" in verdict_html and "confidence" in verdict_html.lower()
    assert "ab" * 32 in html and "abc123" in html  # provenance: log hash, configuration hash


def test_plots_share_one_time_axis_and_are_decimated():
    inputs = make_inputs(duration_s=1200.0, rate_hz=50.0)  # 60 000 samples per signal
    figs = _figures(render(inputs))
    main = figs["main"]
    lay = main["layout"]
    xaxes = [k for k in lay if re.fullmatch(r"xaxis\d*", k)]
    assert len(xaxes) >= 8
    assert all(lay[k].get("matches") == "x" for k in xaxes if k != "xaxis")
    for tr in main["data"]:
        assert len(tr["x"]) <= 4100, tr["name"]
    # the extremes survive decimation: the drawn δ peak is the detector's peak
    delta = next(tr for tr in main["data"] if tr["name"] == "fault measure δ")
    peak = float(np.nanmax(inputs.fdi.detection.delta))
    assert abs(max(v for v in delta["y"] if v is not None) - peak) < 1e-3
    keys = [a["text"] for a in lay["annotations"]]
    for title in ("Depth", "Pitch", "Thruster commands", "Loss of effectiveness", "Fault measure",
                  "Normalized innovations", "Normalized innovation squared"):
        assert any(title in k for k in keys), title


def test_no_fault_verdict_states_what_was_judged():
    frame = make_frame(fault_at_s=None, idle_bow=(70.0, 80.0))
    trace = make_trace(frame, fault_at_s=None)
    fdi = make_fdi(trace)
    v = fdi.verdict
    assert v.kind == "no_fault" and not v.events
    assert 0.0 < v.decidable_fraction < 1.0
    assert any("could not be judged" in line for line in verdict_lines(v))
    assert {u.reason.split()[0] for u in v.undecidable} >= {"bow", "no"}
    html = render(ReportInputs(frame=frame, fdi=fdi))
    assert v.text.startswith("no fault detected where decidable") and v.text in html
    assert "Undecidable stretches" in html


def test_not_analysed_report_says_why_and_still_draws_the_frame():
    frame = make_frame()
    html = render(ReportInputs(frame=frame, analysis_skipped="not enough channels: thrust_bow_n missing"))
    assert "Fault analysis not run" in html and "thrust_bow_n missing" in html
    figs = _figures(html)
    names = {tr["name"] for tr in figs["main"]["data"]}
    assert "depth z" in names and not any("γ" in n for n in names)


def test_mission_summary_and_data_quality_from_the_frame_and_ingest_report():
    frame = make_frame(duration_s=100.0, fault_at_s=50.0)
    rep = {"decode": {"records_read": 5000, "skipped": {"bad_crc": 12}},
           "mapping": {"unmapped_tables": ["BATTERY_STATUS", "GPS_RAW_INT"],
                       "missing": {"heave_mps": "no DVL"},
                       "columns": [{"column": "depth_m", "invalid": 3, "out_of_bounds": 0}]}}
    s = mission_summary(frame, rep)
    assert s["start_utc"] == "2023-11-14 22:13:20 UTC"
    assert abs(s["duration_s"] - 99.95) < 1e-9
    assert s["modes_s"]["normal"] == pytest.approx(52.0, abs=0.6)
    assert s["quality"]["gaps"]["depth_m"]["count"] == 1
    assert s["quality"]["dropped"] == {"bad_crc": 12, "depth_m invalid": 3}
    html = render(ReportInputs(frame=frame, ingest_report=rep))
    assert "12 bad crc" in html and "BATTERY_STATUS" in html and "no DVL" in html


def test_optional_sections_render_when_given():
    inputs = make_inputs(duration_s=60.0, fault_at_s=30.0)
    rep, diag = make_replay(), make_diagnosis()
    html = render(replace(inputs, comparison=rep, diagnosis=diag))
    figs = _figures(html)
    assert "comparison" in figs
    assert {tr["name"] for tr in figs["comparison"]["data"]} == {
        "recorded", "simulated: as_recorded", f"simulated: {rep.what_if.label}"}
    assert rep.what_if.label.startswith("what-if: reconfigure to bow_only")
    assert figs["comparison"]["timeaxis"] is True  # zooms together with the main plots
    cmp_html = html[html.index("id='comparison'"):html.index("id='diagnosis'")]
    rmse = rep.run.comparison.whole["depth_m"].rmse
    assert "RMSE" in cmp_html and f"{rmse:.4g}" in cmp_html
    # the replay's model-fit verdict and thrust residuals are shown beside the tracking errors
    assert "model fit: FITS" in cmp_html and "thrust residual" in cmp_html
    diag_html = html[html.index("id='diagnosis'"):html.index("id='log-events'")]
    assert diag.findings[0] in diag_html and "7.1 … 8.7" in diag_html
    assert "short fit window" in diag_html and "Full diagnosis" in diag_html
    plain = render(inputs)
    assert "No simulation was compared" in plain and "No model-error diagnosis" in plain


def test_user_text_is_escaped():
    frame = make_frame()
    frame.events.loc[0, "text"] = "<script>alert(1)</script>"
    html = render(ReportInputs(frame=frame, analysis_skipped="<b>x</b>"))
    assert "<script>alert(1)" not in html and "&lt;script&gt;alert(1)" in html
    assert "&lt;b&gt;x&lt;/b&gt;" in html


def test_provenance_hash_of_the_log_file(tmp_path):
    log = tmp_path / "dive.mcap"
    log.write_bytes(b"\x89MCAP0\r\n" + bytes(range(256)) * 10)
    prov = RunProvenance.for_log(log, config_hash="c0ffee")
    assert prov.log_sha256 == file_sha256(log) and len(prov.log_sha256) == 64
    html = render(ReportInputs(frame=make_frame(), provenance=prov))
    assert prov.log_sha256 in html and "c0ffee" in html


def test_number_formats_do_not_overclaim():
    from mares_logs.report.summary import fmt_confidence, pct

    assert fmt_confidence(0.99999) == "> 99.9 %" and fmt_confidence(0.95) == "95.0 %"
    assert pct(0.003) == "0.3 %" and pct(0.997) == "99.7 %" and pct(0.5) == "50 %"
    assert fmt_duration(599.98) == "10 min 00.0 s"
    assert fmt_duration(3661.0) == "1 h 01 min 01 s"


def test_mostly_undecidable_dive_claims_no_fault_either_way():
    frame = make_frame(fault_at_s=None, idle_bow=(10.0, 110.0))
    trace = make_trace(frame, fault_at_s=None)
    det = make_detection(trace)
    v = judge(trace, det, AnalysisConfig(detector=DetectorConfig(mode="threshold", min_decidable_fraction=0.5))).verdict
    assert v.kind == "undecidable" and v.text.startswith("UNDECIDABLE: only")
    assert v.decidable_fraction < 0.5 and "bow thruster idle" in " ".join(verdict_lines(v))
    # the same dive with a lower bar is called healthy, saying how much was judged
    cfg = AnalysisConfig(detector=DetectorConfig(mode="threshold", min_decidable_fraction=0.1))
    v2 = judge(trace, det, cfg).verdict
    assert v2.kind == "no_fault" and "could not be judged" in verdict_lines(v2)[1]


def test_report_settings_are_strict_and_used(tmp_path):
    from mares_logs.errors import ConfigError
    from mares_logs.report.settings import ReportSettings, load_report_settings

    assert load_report_settings() == ReportSettings()
    bad = tmp_path / "r.toml"
    bad.write_text("max_point = 10\n")
    with pytest.raises(ConfigError, match="r.toml.*max_point"):
        load_report_settings(bad)
    inputs = replace(make_inputs(duration_s=300.0, rate_hz=50.0), settings=ReportSettings(max_points=500))
    figs = _figures(render(inputs))
    assert max(len(tr["x"]) for tr in figs["main"]["data"]) <= 520
