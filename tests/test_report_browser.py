"""The report in a real browser: headless Chromium loads it offline, no JavaScript error may
appear, every plot must have drawn its traces, and a 1280-px-wide screenshot is saved to
artifacts/ for a person to look at."""

from __future__ import annotations

from pathlib import Path

import pytest
from _browser import Browser, chromium_or_skip
from _report_helpers import make_diagnosis, make_inputs, make_replay

from mares_logs.report import write_report
from mares_logs.report.fleet import write_fleet

ARTIFACTS = Path(__file__).resolve().parents[1] / "artifacts"

PLOT_STATUS = """(() => Array.from(document.querySelectorAll('div.plot')).map(el => ({
  id: el.id, drawn: el.dataset.drawn === '1',
  svg: el.querySelectorAll('svg.main-svg').length,
  traces: el.querySelectorAll('.scatterlayer .trace').length,
  paths: Array.from(el.querySelectorAll('.scatterlayer path.js-line'))
    .filter(p => (p.getAttribute('d') || '').length > 10).length,
  expected: JSON.parse(document.getElementById(el.dataset.fig).textContent).data.length })))()"""


@pytest.fixture(scope="module")
def browser():
    b = Browser(chromium_or_skip())
    yield b
    b.close()


@pytest.mark.browser
def test_report_draws_every_plot_without_errors(tmp_path, browser):
    inputs = make_inputs(duration_s=600.0, rate_hz=50.0, idle_bow=(400.0, 420.0))
    inputs.comparison = make_replay()
    inputs.diagnosis = make_diagnosis()
    out = tmp_path / "report.html"
    write_report(inputs, out)
    browser.errors.clear()
    browser.open(out.as_uri())
    browser.wait_for("window.__report && window.__report.done === true")
    status = browser.evaluate(PLOT_STATUS)
    assert {s["id"] for s in status} == {"plot-main", "plot-comparison"}
    assert browser.errors == [], browser.errors
    assert browser.evaluate("window.__report.errors") == []
    assert status and all(s["drawn"] and s["svg"] > 0 for s in status), status
    for s in status:  # every trace of every plot is on the page, and lines have geometry
        assert s["traces"] == s["expected"], s
        assert s["paths"] > 0, s
    # the verdict is on the first screen (above 900 px) and names the thruster
    top = browser.evaluate("document.getElementById('verdict').getBoundingClientRect().bottom")
    assert 0 < top < 900
    assert "bow" in browser.evaluate("document.getElementById('verdict').innerText")
    # screenshots for a person to look at, before any interaction
    shot = browser.screenshot(ARTIFACTS / "report-1280.png")
    assert shot.stat().st_size > 10_000
    browser.screenshot(ARTIFACTS / "report-1280-full.png", full_page=True)
    # one shared time axis: zooming the first row zooms every row
    rng = browser.evaluate("""(async () => { const el = document.getElementById('plot-main');
        await Plotly.relayout(el, {'xaxis.range': [100, 200]}).then(() => 0);
        const L = el._fullLayout; return Object.keys(L).filter(k => /^xaxis\\d*$/.test(k))
          .map(k => L[k].range.map(v => Math.round(v))); })()""")
    assert len(rng) > 5 and all(r == [100, 200] for r in rng), rng
    # ... and the simulated-versus-recorded figure follows the same time axis
    browser.wait_for("(() => { const r = document.getElementById('plot-comparison')._fullLayout.xaxis.range;"
                     " return Math.round(r[0]) === 100 && Math.round(r[1]) === 200; })()", timeout_s=20)
    # a person's drag-zoom on the third row of the main figure (after a reset to the whole dive)
    # zooms every row and the comparison: dragging over 25 %..50 % of the width gives ≈ 150..300 s
    browser.evaluate("Plotly.relayout(document.getElementById('plot-main'), {'xaxis.range': [0, 600]})"
                     ".then(() => 0)")
    browser.wait_for("Math.round(document.getElementById('plot-comparison')._fullLayout.xaxis.range[1])"
                     " === 600")
    box = browser.evaluate("""(() => { const el = document.getElementById('plot-main');
        el.scrollIntoView();
        const r = el.querySelector('.nsewdrag[data-subplot="x3y3"]').getBoundingClientRect();
        return [r.left, r.top, r.width, r.height]; })()""")
    x, y, w, h = box
    browser.drag(x + 0.25 * w, y + 0.5 * h, x + 0.5 * w, y + 0.5 * h)
    browser.wait_for("(() => { const a = document.getElementById('plot-main')._fullLayout.xaxis.range,"
                     " b = document.getElementById('plot-comparison')._fullLayout.xaxis.range;"
                     " return a[0] > 120 && a[0] < 180 && a[1] > 270 && a[1] < 330"
                     " && Math.abs(a[0] - b[0]) < 1e-6"
                     " && Math.abs(a[1] - b[1]) < 1e-6; })()",
                     timeout_s=20)


@pytest.mark.browser
def test_fleet_index_sorts_and_links(tmp_path, browser):
    from mares_logs.frame import save_frame

    logs = tmp_path / "logs"
    for name, fault in (("b_fault.parquet", 40.0), ("a_healthy.parquet", None)):
        inp = make_inputs(duration_s=80.0, rate_hz=10.0, fault_at_s=fault, gap=None)
        save_frame(inp.frame, logs / name)
    (logs / "c_broken.tlog").write_bytes(b"not a log at all" * 10)
    res = write_fleet(sorted(logs.iterdir()), tmp_path / "out", root=logs, jobs=1)
    browser.errors.clear()
    browser.open(Path(res.index).as_uri())
    browser.wait_for("document.readyState === 'complete'")
    assert browser.errors == [], browser.errors
    rows = "Array.from(document.querySelectorAll('table.fleet')[0].tBodies[0].rows)"
    names = rows + ".map(r => r.cells[0].innerText)"
    peaks = rows + ".map(r => parseFloat(r.cells[5].getAttribute('data-sort')))"
    assert browser.evaluate(names) == ["a_healthy.parquet", "b_fault.parquet"]
    click = "document.querySelectorAll('table.fleet')[0].tHead.rows[0].cells[%d].click()"
    browser.evaluate(click % 5)  # peak δ, ascending
    assert browser.evaluate(peaks) == sorted(browser.evaluate(peaks))
    browser.evaluate(click % 5)  # descending
    assert browser.evaluate(peaks) == sorted(browser.evaluate(peaks), reverse=True)
    browser.evaluate(click % 0)  # by name again
    assert browser.evaluate(names) == ["a_healthy.parquet", "b_fault.parquet"]
    hrefs = browser.evaluate("Array.from(document.querySelectorAll('table.fleet a')).map(a => a.href)")
    assert all((tmp_path / "out" / Path(h).name).exists() for h in hrefs) and len(hrefs) == 2
    assert "c_broken.tlog" in browser.evaluate("document.getElementById('failed').innerText")
    browser.screenshot(ARTIFACTS / "fleet-index-1280.png")
    # the fleet's reports load the one plotly.js beside the index and still draw every plot
    report = tmp_path / "out" / "b_fault.parquet.html"
    assert "<script src='plotly.min.js'>" in report.read_text()
    browser.errors.clear()
    browser.open(report.as_uri())
    browser.wait_for("window.__report && window.__report.done === true")
    status = browser.evaluate(PLOT_STATUS)
    assert browser.errors == [], browser.errors
    assert status and all(s["drawn"] and s["traces"] == s["expected"] for s in status), status


@pytest.mark.browser
def test_reports_of_real_logs_draw_without_errors(real_logs, tmp_path, browser):
    from mares_logs.report.pipeline import analyze_log

    for name in ("ardusub-sea-guided.BIN", "ardusub-small.tlog"):
        out = tmp_path / f"{name}.html"
        write_report(analyze_log(real_logs / name), out)
        browser.errors.clear()
        browser.open(out.as_uri())
        browser.wait_for("window.__report && window.__report.done === true")
        assert browser.errors == [], (name, browser.errors)
        assert browser.evaluate("window.__report.errors") == [], name
        status = browser.evaluate(PLOT_STATUS)
        assert status and all(s["drawn"] and s["traces"] == s["expected"] for s in status), (name, status)
        # the first screen holds the verdict and the beginning of the mission and data-quality boxes
        tops = browser.evaluate("['verdict', 'mission', 'quality'].map(id => "
                                "document.getElementById(id).getBoundingClientRect().top)")
        assert all(0 <= t < 800 for t in tops), (name, tops)
        stem = name.replace(".", "-")
        browser.screenshot(ARTIFACTS / f"real-{stem}-1280.png")


#: per panel (y axis) of the main figure: drawn points plotly holds in the page (a line's point
#: counts when it joins the previous one: a segment, with connectgaps off; a marker counts alone),
#: and the rendered line paths of its subplot
PANEL_POINTS = """(() => {
  const gd = document.getElementById('plot-main');
  const out = {};
  gd.data.forEach(tr => {
    const ya = tr.yaxis || 'y', x = tr.x || [], y = tr.y || [];
    const ok = i => i >= 0 && i < x.length && x[i] !== null && y[i] !== null && y[i] !== undefined;
    const lines = (tr.mode || 'lines').indexOf('lines') >= 0;
    let n = 0;
    for (let i = 0; i < x.length; i++) if (ok(i) && (!lines || ok(i - 1))) n++;
    const key = ya === 'y' ? 'y' : ya;
    out[key] = out[key] || {points: 0, title: ''};
    out[key].points += n;
  });
  const lay = gd.layout;
  Object.keys(out).forEach(k => {
    const ax = lay[k === 'y' ? 'yaxis' : 'yaxis' + k.slice(1)];
    out[k].title = (ax && ax.title && ax.title.text) || '';
    const sub = document.querySelector('.subplot.' + (k === 'y' ? 'xy' : 'x' + k.slice(1) + k));
    out[k].paths = sub ? Array.from(sub.querySelectorAll('.scatterlayer path.js-line'))
      .filter(p => (p.getAttribute('d') || '').split(/[MLHV]/).length > 3).length : -1;
  });
  return out;
})()"""


@pytest.mark.browser
def test_every_panel_of_a_real_multi_rate_log_shows_points(real_logs, tmp_path, browser):
    """ardusub-sea-guided.BIN: five 10 Hz DataFlash messages a few µs apart, so the EKF's steps are
    µs apart; the γ, δ and decision-statistic panels drew nothing when gaps were measured against
    the merged trace's median step. Every panel must now show points and drawn lines."""
    from mares_logs.report.pipeline import analyze_log

    inputs = analyze_log(real_logs / "ardusub-sea-guided.BIN")
    out = tmp_path / "sea.html"
    write_report(inputs, out)
    browser.errors.clear()
    browser.open(out.as_uri())
    browser.wait_for("window.__report && window.__report.done === true")
    assert browser.errors == [] and browser.evaluate("window.__report.errors") == []
    panels = browser.evaluate(PANEL_POINTS)
    titles = {p["title"].split(" [")[0]: p for p in panels.values()}
    assert {"γ", "δ", "I"} <= set(titles), sorted(titles)  # γ per thruster, δ, decision statistic I
    for name, p in panels.items():  # the mode row keeps only its changes (steps)
        assert p["points"] >= (1 if p["title"] == "mode" else 100), (name, p)
        assert p["paths"] >= 1, (name, p)  # some line of the panel has geometry on screen
    # every γ line is drawn nearly whole: about its decimation budget of points per thruster
    drawn = min(inputs.fdi.trace.t.size, inputs.settings.max_points)
    assert titles["γ"]["points"] >= 0.9 * drawn * len(inputs.fdi.trace.thrusters), titles["γ"]
    # undecidable stretches are shaded once: no two grey bands of a row overlap
    shapes = browser.evaluate("document.getElementById('plot-main').layout.shapes"
                              ".filter(s => s.type === 'rect').map(s => [s.xref, s.x0, s.x1])")
    by_row: dict[str, list] = {}
    for xref, a, b in shapes:
        by_row.setdefault(xref, []).append((a, b))
    for spans in by_row.values():
        spans.sort()
        assert all(b0 < a1 for (_, b0), (a1, _) in zip(spans, spans[1:])), spans
    browser.screenshot(ARTIFACTS / "real-ardusub-sea-guided-BIN-panels-1280-full.png", full_page=True)
