"""Write time of the HTML report and the rerun recording for a 1-hour, 50 Hz log.

The inputs (frame, EKF trace, detection) are made once: a 1 h, 50 Hz frame with every
vertical-plane signal, a trace of the same length in the estimation stage's Trace type,
and the real detector on it. Then the report is written (decimating for display) and,
side by side in the same process, the same report with NO decimation (every sample
drawn) as the peer, to show what decimation buys in write time and file size. The
recording (.rrd, every sample) is timed too.

With ``--pipeline`` it also simulates a dive of the same length, writes it as MCAP and times
``mares-analyze report`` end to end on it: ingest + EKF + detector (``analyze_log``), then the
report (``write_report``).

    python benchmarks/report_speed.py [--minutes 60] [--rate 50] [--repeat 3] [--pipeline]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from _report_helpers import make_inputs  # noqa: E402

from mares_logs.report import decimate, write_report  # noqa: E402
from mares_logs.report.rerun_rec import write_recording  # noqa: E402


def _best(fn, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def _draw_times(pages: list[Path], repeat: int = 2) -> list[float]:
    """Best seconds from navigation until every plot has drawn, per page, in a warmed-up
    headless Chromium (the first load of a fresh browser is discarded: it measures the
    browser's own start-up). Empty without chromium."""
    from _browser import Browser, find_chromium

    exe = find_chromium()
    if exe is None:
        return []
    b = Browser(exe)

    def load(page: Path) -> float:
        b.open("about:blank")
        t0 = time.perf_counter()
        b.open(page.as_uri())
        b.wait_for("window.__report && window.__report.done === true", timeout_s=300)
        return time.perf_counter() - t0

    try:
        load(pages[0])  # warm-up
        return [min(load(p) for _ in range(repeat)) for p in pages]
    finally:
        b.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=60.0)
    ap.add_argument("--rate", type=float, default=50.0, help="sample rate [Hz]")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--pipeline", action="store_true", help="also time ingest + analysis + report of a "
                                                             "simulated MCAP log of the same length")
    args = ap.parse_args()
    t0 = time.perf_counter()
    inputs = make_inputs(duration_s=args.minutes * 60.0, rate_hz=args.rate, fault_at_s=args.minutes * 30.0,
                         gap=(600.0, 603.0))
    n = len(inputs.frame.data)
    made = time.perf_counter() - t0
    print(f"inputs: {n:,} rows ({args.minutes:g} min at {args.rate:g} Hz), made in {made:.1f} s")
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "report.html"
        t_report = _best(lambda: write_report(inputs, out), args.repeat)
        size = out.stat().st_size
        # peer: the same report without display decimation (every sample drawn)
        full = Path(d) / "full.html"
        t_full = _best(lambda: write_report(inputs, full, max_points=10 * n), 1)
        size_full = full.stat().st_size
        # a fleet's report: plotly.js in the shared plotly.min.js beside the index, not inline
        fleet = Path(d) / "fleet.html"
        write_report(inputs, fleet, plotly_src="plotly.min.js")
        size_fleet = fleet.stat().st_size
        draw = _draw_times([out, full])
        rrd = Path(d) / "dive.rrd"
        t_rrd = _best(lambda: write_recording(inputs, rrd), args.repeat)
        size_rrd = rrd.stat().st_size
    pts = decimate.DEFAULT_POINTS
    print(f"HTML report, decimated for display (<= {pts} pts/trace): {t_report:.2f} s, {size / 1e6:.1f} MB")
    print(f"HTML report, every sample drawn (peer):           {t_full:.2f} s, {size_full / 1e6:.1f} MB")
    print(f"ratio peer / decimated: time {t_full / t_report:.1f}x, size {size_full / size:.1f}x")
    print(f"size per report in a fleet (report DIR: shared plotly.min.js, 4.8 MB once): {size_fleet / 1e6:.2f} MB"
          f" (self-contained: {size / 1e6:.2f} MB)")
    if draw:
        print(f"headless Chromium (warm), load + draw every plot: decimated {draw[0]:.2f} s, "
              f"every sample {draw[1]:.2f} s "
              f"({draw[1] / draw[0]:.1f}x)")
    else:
        print("headless Chromium not found: draw times not measured")
    print(f"rerun recording (.rrd, every sample): {t_rrd:.2f} s, {size_rrd / 1e6:.1f} MB")
    if args.pipeline:
        _pipeline(args.minutes * 60.0)


def _pipeline(duration_s: float) -> None:
    from mares_logs.report.pipeline import analyze_log
    from mares_logs.sim import mission_from_dict, simulate
    from mares_logs.sim.writers.mcap import write_mcap

    m = mission_from_dict({
        "name": "bench", "duration_s": duration_s, "seed": 1,
        "reference": {"t_s": [0.0, 30.0, duration_s / 2, duration_s / 2 + 30],
                      "depth_m": [0.1, 3.0, 3.0, 5.0], "surge_mps": [0.0, 0.8, 0.8, 0.8]},
        "faults": [{"thruster": "bow", "kind": "dead", "onset_s": duration_s * 0.6}],
    })
    with tempfile.TemporaryDirectory() as d:
        log = write_mcap(simulate(m), Path(d) / "dive.mcap")
        analyze_log(log)  # warm-up: numba kernels loaded from their cache
        t0 = time.perf_counter()
        inputs = analyze_log(log)
        t1 = time.perf_counter()
        s = write_report(inputs, Path(d) / "dive.html")
        t2 = time.perf_counter()
    print(f"end to end on a simulated {duration_s / 60:g}-min MCAP ({len(inputs.frame.data):,} rows): "
          f"ingest + EKF + detector {t1 - t0:.1f} s, report {t2 - t1:.2f} s; verdict: {s.headline}")


if __name__ == "__main__":
    main()
