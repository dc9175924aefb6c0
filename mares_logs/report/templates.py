"""The page shell: inline CSS and the small script that draws the plots.

Everything is inline (no CDN, no web fonts) so a report opens offline from a file or
an e-mail attachment. plotly.js comes from the installed ``plotly`` package.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

CSS = """
:root { --fault:#b00020; --ok:#1b7f3b; --und:#a86400; --mismatch:#e08a00; --none:#555; --line:#ddd; }
* { box-sizing: border-box; }
body { font-family: system-ui, -apple-system, "Segoe UI", Roboto, Helvetica, Arial, sans-serif;
       margin: 0; color: #1a1a1a; background: #f6f7f9; font-size: 14px; }
header { background: #13294b; color: #fff; padding: 10px 20px; display: flex; align-items: baseline;
         gap: 16px; flex-wrap: wrap; }
header h1 { font-size: 18px; margin: 0; font-weight: 600; }
header .sub { opacity: .8; font-size: 13px; }
main { padding: 12px 20px 40px; max-width: 1800px; margin: 0 auto; }
.verdict { border-left: 8px solid var(--none); background: #fff; padding: 10px 16px; margin: 0 0 12px;
           border-radius: 4px; box-shadow: 0 1px 2px rgba(0,0,0,.08); }
.verdict h2 { margin: 2px 0 6px; font-size: 22px; }
.verdict ul { margin: 4px 0; padding-left: 20px; } .verdict li { margin: 2px 0; }
.v-fault { border-color: var(--fault); } .v-fault h2 { color: var(--fault); }
.v-ok { border-color: var(--ok); } .v-ok h2 { color: var(--ok); }
.v-undecidable { border-color: var(--und); } .v-undecidable h2 { color: var(--und); }
.v-none h2 { color: var(--none); }
.v-mismatch { border-color: var(--mismatch); background: #fff6e0; } .v-mismatch h2 { color: #9a5b00; }
.untrusted summary { color: #9a5b00; font-weight: 600; }
.row { display: flex; gap: 12px; flex-wrap: wrap; align-items: stretch; }
.box { background: #fff; padding: 8px 14px; border-radius: 4px; flex: 1 1 420px;
       box-shadow: 0 1px 2px rgba(0,0,0,.08); }
.box.warn { border-top: 3px solid var(--und); }
.damage-warning { background: #fff0c8; border: 1px solid #a86400; color: #5a3400; padding: 6px 10px;
                  margin: 6px 0; font-weight: 600; }
.damage-warning ul { margin: 2px 0; font-weight: normal; }
.box h3, section h2.sec { margin: 4px 0 6px; font-size: 15px; }
table { border-collapse: collapse; }
table.kv th { text-align: left; font-weight: 600; padding: 2px 12px 2px 0; vertical-align: top;
              white-space: nowrap; color: #333; }
table.kv td { padding: 2px 0; }
table.events, table.log-events, .undecidable table { margin: 6px 0; font-size: 13px; }
table.events th, table.events td, table.log-events th, table.log-events td, .undecidable th,
.undecidable td { border-bottom: 1px solid var(--line); padding: 3px 10px 3px 0; text-align: left; }
.note { color: #666; font-size: 13px; }
section.plots, section.part { background: #fff; margin-top: 12px; padding: 8px 10px; border-radius: 4px;
                              box-shadow: 0 1px 2px rgba(0,0,0,.08); }
.plot { width: 100%; min-height: 200px; }
pre.config { background: #f3f3f3; padding: 8px; overflow: auto; max-height: 420px; font-size: 12px; }
code { font-size: 12px; word-break: break-all; }
details summary { cursor: pointer; color: #333; margin: 4px 0; }
th.sortable-h { cursor: pointer; user-select: none; } th.sortable-h:after { content: " \\2195"; color: #aaa; }
a { color: #13509b; }
"""

JS = r"""
(function () {
  window.__report = {errors: [], plots: 0, drawn: 0, done: false};
  window.addEventListener('error', function (e) { window.__report.errors.push(String(e.message)); });
  var plots = Array.prototype.slice.call(document.querySelectorAll('div.plot[data-fig]'));
  window.__report.plots = plots.length;
  var syncing = false;
  function newRange(ev) {
    // a zoom in any row of a figure with matched x axes: 'xaxisN.range[0]'/'[1]' or 'xaxisN.range'
    var keys = Object.keys(ev);
    for (var i = 0; i < keys.length; i++) {
      var m = /^(xaxis\d*)\.(range(\[0\])?|autorange)$/.exec(keys[i]);
      if (!m) continue;
      if (m[2] === 'autorange') return 'auto';
      if (m[3]) return [ev[keys[i]], ev[m[1] + '.range[1]']];
      return ev[keys[i]].slice(0, 2);
    }
    return null;
  }
  function syncX(src, ev) {
    if (syncing) return;
    var r = newRange(ev);
    if (r === null) return;
    syncing = true;
    var upd = r === 'auto' ? {'xaxis.autorange': true} : {'xaxis.range': r};
    var jobs = plots.filter(function (p) { return p !== src && p.classList.contains('timeaxis'); })
                    .map(function (p) { return Plotly.relayout(p, upd); });
    Promise.all(jobs).then(function () { syncing = false; }, function () { syncing = false; });
  }
  var jobs = plots.map(function (el) {
    var fig = JSON.parse(document.getElementById(el.dataset.fig).textContent);
    if (fig.timeaxis) el.classList.add('timeaxis');
    return Plotly.newPlot(el, fig.data, fig.layout,
                          {responsive: true, displaylogo: false, scrollZoom: false})
      .then(function () {
        el.dataset.drawn = '1'; window.__report.drawn += 1;
        el.on('plotly_relayout', function (ev) { syncX(el, ev); });
      });
  });
  Promise.all(jobs).then(function () { window.__report.done = true; }, function (e) {
    window.__report.errors.push(String(e)); window.__report.done = true; });
})();
"""

SORT_JS = r"""
(function () {
  function key(td) { var v = td.getAttribute('data-sort'); if (v === null) v = td.textContent.trim();
                     var n = parseFloat(v); return isNaN(n) || !/^-?[0-9.]/.test(v) ? v.toLowerCase() : n; }
  document.querySelectorAll('table.sortable').forEach(function (table) {
    var ths = table.querySelectorAll('thead th');
    ths.forEach(function (th, i) {
      th.classList.add('sortable-h');
      th.addEventListener('click', function () {
        var body = table.tBodies[0], rows = Array.prototype.slice.call(body.rows);
        var asc = th.dataset.dir !== 'asc'; ths.forEach(function (h) { delete h.dataset.dir; });
        th.dataset.dir = asc ? 'asc' : 'desc';
        rows.sort(function (a, b) {
          var x = key(a.cells[i]), y = key(b.cells[i]);
          if (typeof x !== typeof y) { x = String(x); y = String(y); }
          return (x < y ? -1 : x > y ? 1 : 0) * (asc ? 1 : -1);
        });
        rows.forEach(function (r) { body.appendChild(r); });
      });
    });
  });
})();
"""


@lru_cache(maxsize=1)
def plotly_js() -> str:
    """The plotly.js bundle shipped inside the installed ``plotly`` Python package."""
    from plotly.offline import get_plotlyjs

    return get_plotlyjs().replace("</script", "<\\/script")


PLOTLY_FILE = "plotly.min.js"  # the shared copy beside a fleet index (write_plotly_js)


def write_plotly_js(folder) -> Path:
    """Write the plotly.js bundle once into ``folder`` for reports that refer to it."""
    from plotly.offline import get_plotlyjs

    path = Path(folder) / PLOTLY_FILE
    text = get_plotlyjs()
    if not path.exists() or path.stat().st_size != len(text.encode("utf-8")):
        path.write_text(text, encoding="utf-8")
    return path


def page(title: str, header_html: str, body_html: str, *, with_plotly: bool = True,
         plotly_src: str | None = None) -> str:
    """The HTML page; plotly.js inline (self-contained), or from ``plotly_src`` (a file next to the
    page, shared by the reports of a fleet) when given."""
    plotly = f"<script src='{plotly_src}'></script>" if plotly_src else f"<script>{plotly_js()}</script>"
    scripts = f"{plotly}<script>{JS}</script>" if with_plotly else ""
    return ("<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
            "<meta name='viewport' content='width=device-width, initial-scale=1'>"
            f"<title>{title}</title><style>{CSS}</style></head><body>"
            f"<header>{header_html}</header><main>{body_html}</main>"
            f"{scripts}<script>{SORT_JS}</script></body></html>")
