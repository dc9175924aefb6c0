"""Whole-process timing for the ingest benchmarks: ``mares-analyze ingest`` as a user runs it
(interpreter start, imports, decode, frame, Parquet write) against the peer's loop as a
script of its own (interpreter start, its imports, the loop)."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def cli() -> list[str]:
    exe = Path(sys.executable).parent / "mares-analyze"
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "mares_analyze"]


def best_process_time(argv: list[str], repeat: int) -> float:
    """Best wall time of ``argv`` over ``repeat`` runs (stdout/stderr discarded); a failing run raises."""
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        p = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        _, err = p.communicate()
        dt = time.perf_counter() - t
        if p.returncode != 0:
            raise RuntimeError(f"{' '.join(argv)} failed ({p.returncode}): {err.decode()[-500:]}")
        best = min(best, dt)
    return best


def compare(log: Path, peer_code: str, repeat: int, target: float, label: str) -> float:
    """Print and return peer / ours for whole processes: ``mares-analyze ingest LOG -o x.parquet -q``
    against ``python -c PEER_CODE LOG``."""
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "frame.parquet")
        ours = best_process_time(cli() + ["ingest", str(log), "-o", out, "-q"], repeat)
    peer = best_process_time([sys.executable, "-c", peer_code, str(log)], repeat)
    ratio = peer / ours
    print(f"whole process, best of {repeat}: peer {label} {peer:.2f} s, "
          f"'mares-analyze ingest LOG -o frame.parquet' {ours:.2f} s: ratio {ratio:.1f}x "
          f"(target >= {target:g}: {'met' if ratio >= target else 'NOT MET'})")
    return ratio
