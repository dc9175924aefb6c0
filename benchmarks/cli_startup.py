"""Benchmark: start-up time and peak memory of ``mares-analyze --help`` (and friends).

Runs each command as a fresh process several times and prints the median wall time and
the peak resident set size (``ru_maxrss`` of that child, from ``os.wait4``), next to
``python -c pass`` (the interpreter's floor) and, when pymavlink is installed, its
``mavlogdump.py --help`` as a peer command-line tool. Targets (issue 16):
``--help`` and ``--version`` <= 0.3 s and <= 60 MiB.

    python benchmarks/cli_startup.py            # 7 runs each
    python benchmarks/cli_startup.py --runs 3
    python benchmarks/cli_startup.py --fdi      # also a whole fdi run on the 2-minute sample
    python benchmarks/cli_startup.py --ingest   # also info and ingest of an ArduSub sample tlog
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

TARGET_S, TARGET_MIB = 0.3, 60.0


def _run_once(cmd: list[str]) -> tuple[float, float, int]:
    t0 = time.perf_counter()
    p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _, status, ru = os.wait4(p.pid, 0)
    dt = time.perf_counter() - t0
    p.returncode = os.waitstatus_to_exitcode(status)
    return dt, ru.ru_maxrss / 1024.0, p.returncode  # Linux: ru_maxrss in KiB


def measure(cmd: list[str], runs: int) -> dict:
    _run_once(cmd)  # warm the page cache
    res = [_run_once(cmd) for _ in range(runs)]
    return {"median_s": statistics.median(r[0] for r in res), "min_s": min(r[0] for r in res),
            "peak_mib": max(r[1] for r in res), "exit": res[-1][2]}


def _tool(name: str) -> str | None:
    here = Path(sys.executable).parent / name  # the same virtual environment first
    return str(here) if here.exists() else shutil.which(name)


SAMPLE = Path(__file__).resolve().parent.parent / "sample_logs" / "bow_fault_hover.mcap"
#: an ArduSub log that names its frame (FRAME_CONFIG): ingest reads the shipped vehicle file
ARDUSUB_SAMPLE = SAMPLE.parent / "heavy_dead_m7.tlog"


def commands(fdi: bool = False, ingest: bool = False) -> list[tuple[str, list[str], bool]]:
    """(label, argv, has a target) for every command measured."""
    py = sys.executable
    ma = _tool("mares-analyze")
    ma_cmd = [ma] if ma else [py, "-m", "mares_analyze"]
    out = [("python -c pass", [py, "-c", "pass"], False),
           ("mares-analyze --help", ma_cmd + ["--help"], True),
           ("mares-analyze --version", ma_cmd + ["--version"], True),
           ("mares-analyze fdi --help", ma_cmd + ["fdi", "--help"], True)]
    if fdi:
        out.append((f"mares-analyze fdi {SAMPLE.name}", ma_cmd + ["fdi", str(SAMPLE)], False))
    if ingest:
        import tempfile

        out_file = str(Path(tempfile.gettempdir()) / "cli_startup_frame.parquet")
        out.append((f"mares-analyze info {ARDUSUB_SAMPLE.name}", ma_cmd + ["info", str(ARDUSUB_SAMPLE)], False))
        out.append((f"mares-analyze ingest {ARDUSUB_SAMPLE.name} -o frame.parquet",
                    ma_cmd + ["ingest", str(ARDUSUB_SAMPLE), "-o", out_file, "-q"], False))
    mav = _tool("mavlogdump.py")
    if mav:
        out.append(("mavlogdump.py --help (pymavlink, peer)", [py, mav, "--help"], False))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=7, help="runs per command (default 7)")
    ap.add_argument("--fdi", action="store_true", help="also time a whole fdi run on the 2-minute sample")
    ap.add_argument("--ingest", action="store_true", help="also time info and ingest of an ArduSub sample tlog")
    args = ap.parse_args(argv)
    print(f"start-up, median of {args.runs} runs (peak RSS over the runs); "
          f"target {TARGET_S} s and {TARGET_MIB:g} MiB for mares-analyze")
    ok = True
    for label, cmd, has_target in commands(args.fdi, args.ingest):
        m = measure(cmd, args.runs)
        verdict = ""
        if has_target:
            met = m["median_s"] <= TARGET_S and m["peak_mib"] <= TARGET_MIB and m["exit"] == 0
            ok &= met
            verdict = "  target met" if met else "  TARGET MISSED"
        print(f"  {label:<40} {m['median_s']:6.3f} s (min {m['min_s']:.3f})  {m['peak_mib']:6.1f} MiB"
              f"  exit {m['exit']}{verdict}")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
