"""Peak memory of this process, for the memory tests and benchmarks."""

from __future__ import annotations

import resource


def peak_rss_mb() -> float:
    """This process's own peak RSS [MiB]: VmHWM on Linux; elsewhere ``ru_maxrss``. On Linux
    ``ru_maxrss`` survives fork and exec, so a child started by a large process would report
    its parent's peak instead of its own."""
    try:
        with open("/proc/self/status") as f:
            return next(int(x.split()[1]) for x in f if x.startswith("VmHWM:")) / 1024
    except (OSError, StopIteration):
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
