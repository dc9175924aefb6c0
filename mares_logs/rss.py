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


def raw_table_bytes(raw) -> int:
    """Bytes held by the arrays of a :class:`~mares_logs.ingest.raw.RawLog`'s tables, each array
    counted once (tables of one message type's instances may share theirs)."""
    seen, total = set(), 0
    for t in raw.tables.values():
        for a in (t.t, *t.fields.values()):
            if id(a) not in seen:
                seen.add(id(a))
                total += a.nbytes
    return total
