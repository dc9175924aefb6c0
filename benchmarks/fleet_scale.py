"""Scale of the fleet engine (issue 18, item 5): N simulated dives of D seconds (default 200 × 10
min), each analysed by `report DIR -o OUT` (ingest, EKF + detector, HTML report, results rows), on
this process (serial), and on a local Dask cluster of 1 and 2 workers. Prints the wall time of
each, the per-log analysis time (the median task time measured inside the workers), the per-log
overhead of the engine (wall × workers / logs − task time) and the efficiency against the core
count (serial wall / (workers × wall)), and writes them as JSON (--json FILE).

    python benchmarks/fleet_scale.py                       # 200 logs × 600 s, workers 1 and 2
    python benchmarks/fleet_scale.py --n 20 --duration 120  # a quick run
    python benchmarks/fleet_scale.py --no-reports           # the dataset and the index only

The logs are simulated once into --dir (default a temporary folder; simulation time is printed
but not counted). The first task of each worker process compiles or loads the numba kernels;
that start-up is part of the measured wall time, as it is for a user.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=200, help="simulated logs (default 200)")
    ap.add_argument("--duration", type=float, default=600.0, help="seconds per log (default 600)")
    ap.add_argument("--workers", default="1,2", help="comma-separated Dask worker counts (default 1,2)")
    ap.add_argument("--no-serial", action="store_true", help="skip the in-process serial run")
    ap.add_argument("--no-reports", action="store_true", help="no HTML per log (dataset + index only)")
    ap.add_argument("--dir", help="folder for the simulated logs (kept; reused when they exist)")
    ap.add_argument("--json", metavar="FILE", help="write the figures as JSON")
    a = ap.parse_args(argv)

    from mares_logs.fleet.simfleet import write_dive
    from mares_logs.report.fleet import write_fleet

    base = Path(a.dir) if a.dir else Path(tempfile.mkdtemp(prefix="fleet-scale-"))
    logs_dir = base / "logs"
    t0 = time.perf_counter()
    logs = []
    for i in range(a.n):
        p = logs_dir / f"dive{i:04d}.parquet"
        if not p.exists():
            write_dive(p, 7000 + i, a.duration, loss=0.3 * i / max(a.n - 1, 1), start_unix_s=1.7e9 + 86400.0 * i)
        logs.append(p)
    sim_s = time.perf_counter() - t0
    size = sum(p.stat().st_size for p in logs)
    print(f"{a.n} logs × {a.duration:.0f} s ({size / 1e6:.0f} MB) in {logs_dir}; simulated in {sim_s:.0f} s "
          f"(not counted); {os.cpu_count()} cores")
    runs = []
    plan = ([] if a.no_serial else [("serial", 1)]) + [("dask", int(w)) for w in a.workers.split(",") if w]
    for kind, w in plan:
        out = base / f"out-{kind}-{w}"
        shutil.rmtree(out, ignore_errors=True)
        t0 = time.perf_counter()
        res = write_fleet(logs, out, root=logs_dir, jobs=1 if kind == "serial" else w, reports=not a.no_reports,
                          force_cluster=kind == "dask")
        wall = time.perf_counter() - t0
        task = [e.seconds for e in res.entries]
        r = {"engine": kind, "workers": w, "wall_s": wall, "task_median_s": statistics.median(task),
             "task_sum_s": sum(task), "failed": len(res.failed), "per_log_wall_s": wall / a.n,
             "per_log_overhead_s": wall * w / a.n - sum(task) / a.n}
        runs.append(r)
        print(f"{kind:6s} {w} worker(s): wall {wall:7.1f} s, {wall / a.n:.3f} s/log, task median "
              f"{r['task_median_s']:.3f} s, overhead {r['per_log_overhead_s']:+.3f} s/log·worker, failed {r['failed']}")
    ref = next((r for r in runs if r["engine"] == "serial"), runs[0])
    for r in runs:
        r["speedup"] = ref["wall_s"] / r["wall_s"]
        r["efficiency"] = r["speedup"] / r["workers"]
        print(f"{r['engine']:6s} {r['workers']}: speed-up {r['speedup']:.2f}×, efficiency {r['efficiency']:.2f} "
              f"(against {ref['engine']} {ref['workers']})")
    if a.json:
        Path(a.json).write_text(json.dumps({"n": a.n, "duration_s": a.duration, "bytes": size, "cores": os.cpu_count(),
                                            "reports": not a.no_reports, "runs": runs}, indent=2) + "\n")
    if not a.dir:
        shutil.rmtree(base, ignore_errors=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
