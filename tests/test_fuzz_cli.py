"""Seeded fuzz suite of ``info`` AND ``fdi`` on damaged MCAP, tlog and DataFlash logs (issue 17).

Each source (shipped samples and real third-party logs) is damaged in seeded ways (cuts at
random offsets, byte flips, zeroed ranges, inserted garbage, duplicated ranges); every case
runs ``info --json`` and ``fdi --json`` through the CLI's ``main`` and is judged by
``tests/_fuzz_helpers.py``: exit code 0/1/2 with a one-line error (no traceback, no hang),
damage never silent (``info`` reports it where bytes must have been lost, and ``fdi``'s
warnings say so whenever ``info`` does), a cut keeps exactly its intact prefix. Each source
runs in a fresh process whose peak RSS is bounded.

The default run (CI) takes a few cases per source; ``pytest --slow`` runs every source with
more cases and two seeds.
"""

from __future__ import annotations

import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from _fuzz_helpers import FAST_SOURCES, PEAK_LIMIT_MB, REAL_LOGS, SLOW_SOURCES

HELPER = Path(__file__).resolve().parent / "_fuzz_helpers.py"
FAST_CASES, SLOW_CASES, SLOW_SEEDS = 10, 25, (17, 18)


def _fuzz(source: str, seed: int, cases: int) -> dict:
    r = subprocess.run([sys.executable, str(HELPER), source, str(seed), str(cases)], capture_output=True,
                       text=True, timeout=1800)
    if r.returncode != 0:
        return {"source": source, "cases": 0, "failures": [f"worker failed: {r.stderr[-1500:]}"], "peak_mb": 0}
    return json.loads(r.stdout.strip().splitlines()[-1])


def _run_all(sources, seeds, cases) -> dict[tuple[str, int], dict]:
    """Every (source, seed) worker, two at a time (this machine's cores)."""
    jobs = [(s, seed) for s in sources for seed in seeds]
    with ThreadPoolExecutor(max_workers=2) as ex:
        return dict(zip(jobs, ex.map(lambda j: _fuzz(j[0], j[1], cases), jobs)))


def _check(result: dict, cases: int) -> None:
    assert result["cases"] == cases, result["failures"]
    assert not result["failures"], "\n".join(result["failures"][:20])
    assert 0 < result["peak_mb"] < PEAK_LIMIT_MB, f"peak RSS {result['peak_mb']:.0f} MB"


def _sources(names):
    return [pytest.param(n, marks=pytest.mark.skipif(n.startswith("real:") and not REAL_LOGS.is_dir(),
                                                     reason="real logs not found")) for n in names]


@pytest.fixture(scope="module")
def fast_results():
    have = [s for s in FAST_SOURCES if not s.startswith("real:") or REAL_LOGS.is_dir()]
    return _run_all(have, (17,), FAST_CASES)


@pytest.mark.parametrize("source", _sources(FAST_SOURCES))
def test_info_and_fdi_on_damaged_logs(fast_results, source):
    _check(fast_results[(source, 17)], FAST_CASES)


def test_every_damage_kind_and_format_is_tried(fast_results):
    from _fuzz_helpers import KINDS

    assert FAST_CASES % len(KINDS) == 0  # each kind as often
    assert {Path(s.split(":")[-1]).suffix.lower() for s, _ in fast_results} == {".tlog", ".mcap", ".bin"}
    outcomes: dict[str, int] = {}
    for r in fast_results.values():
        for k, v in r["outcomes"].items():
            outcomes[k] = outcomes.get(k, 0) + v
    assert outcomes.get("info 0 / fdi 0", 0) > 20, outcomes  # most damage leaves something to analyse


@pytest.fixture(scope="module")
def slow_results():
    have = [s for s in SLOW_SOURCES if not s.startswith("real:") or REAL_LOGS.is_dir()]
    return _run_all(have, SLOW_SEEDS, SLOW_CASES)


@pytest.mark.slow
@pytest.mark.parametrize("seed", SLOW_SEEDS)
@pytest.mark.parametrize("source", _sources(SLOW_SOURCES))
def test_info_and_fdi_on_damaged_logs_long(slow_results, source, seed):
    _check(slow_results[(source, seed)], SLOW_CASES)
