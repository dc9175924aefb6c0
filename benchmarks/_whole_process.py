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


def best_process_time(argv: list[str], repeat: int) -> tuple[float, float]:
    """Best wall time and best CPU time (user + system, from the child's own rusage) of
    ``argv`` over ``repeat`` runs (stdout/stderr discarded); a failing run raises. CPU time
    is the steadier figure on a shared machine: another job's load stretches wall time."""
    best, best_cpu = float("inf"), float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        p = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        err = p.stderr.read()
        _, status, ru = os.wait4(p.pid, 0)
        dt = time.perf_counter() - t
        p.returncode = os.waitstatus_to_exitcode(status)
        p.stderr.close()
        if p.returncode != 0:
            raise RuntimeError(f"{' '.join(argv)} failed ({p.returncode}): {err.decode()[-500:]}")
        best = min(best, dt)
        best_cpu = min(best_cpu, ru.ru_utime + ru.ru_stime)
    return best, best_cpu


def byte_compile() -> None:
    """Byte-compile mares_logs and the CLI as ``pip install`` does. The peer's package
    (site-packages) was compiled when it was installed; an editable checkout run with
    PYTHONDONTWRITEBYTECODE=1 (as on the project's machines) would otherwise compile every
    module from source in every process, a cost no installed copy has (0.05-0.1 s)."""
    import compileall

    import mares_analyze  # the CLI package (the repository's cli/ folder)

    import mares_logs

    for pkg in (mares_logs, mares_analyze):
        compileall.compile_dir(str(Path(pkg.__file__).parent), quiet=1)


def compare(log: Path, peer_code: str, repeat: int, target: float, label: str) -> float:
    """Print and return peer / ours for whole processes: ``mares-analyze ingest LOG -o x.parquet -q``
    against ``python -c PEER_CODE LOG``, both byte-compiled (:func:`byte_compile`), runs
    alternated, best of ``repeat`` each."""
    byte_compile()
    ours = ours_cpu = peer = peer_cpu = float("inf")
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "frame.parquet")
        for _ in range(repeat):  # alternated, so that the machine's drift in speed hits both
            w, c = best_process_time(cli() + ["ingest", str(log), "-o", out, "-q"], 1)
            ours, ours_cpu = min(ours, w), min(ours_cpu, c)
            w, c = best_process_time([sys.executable, "-c", peer_code, str(log)], 1)
            peer, peer_cpu = min(peer, w), min(peer_cpu, c)
    ratio, ratio_cpu = peer / ours, peer_cpu / ours_cpu
    print(f"whole process, best of {repeat}: peer {label} {peer:.2f} s, "
          f"'mares-analyze ingest LOG -o frame.parquet' {ours:.2f} s: ratio {ratio:.1f}x wall "
          f"(target >= {target:g}: {'met' if ratio >= target else 'NOT MET'}); "
          f"CPU time {peer_cpu:.2f} s vs {ours_cpu:.2f} s: {ratio_cpu:.1f}x")
    return ratio
