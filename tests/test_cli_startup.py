"""Start-up: the CLI parses arguments and prints --help without the numeric stack.

Heavy modules are imported by each subcommand's ``run`` only; the time and memory of
``--help`` are measured by benchmarks/cli_startup.py (no wall-clock thresholds here).
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

HEAVY = ("numpy", "pandas", "scipy", "numba", "pyarrow", "plotly", "rerun", "mcap", "pymavlink", "tqdm",
         "mares_logs.analysis", "mares_logs.estimation", "mares_logs.ingest", "mares_logs.sim",
         "mares_logs.vehicle", "mares_logs.frame", "mares_logs.report")

COMMANDS = ("info", "ingest", "fdi", "simulate", "diagnose", "report", "view", "sample", "vehicle")


def _loaded_after(code: str) -> list[str]:
    probe = (f"import sys\n{code}\n"
             "import json\n"
             f"heavy = {HEAVY!r}\n"
             "print(json.dumps(sorted(m for m in sys.modules if any(m == h or m.startswith(h + '.') "
             "for h in heavy))))\n")
    r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    return json.loads(r.stdout.strip().splitlines()[-1])


def test_importing_the_cli_and_building_the_parser_pulls_no_heavy_module():
    assert _loaded_after("import mares_analyze.main as m\nm.build_parser()") == []


@pytest.mark.parametrize("argv", [["--help"], ["--version"]] + [[c, "--help"] for c in COMMANDS])
def test_help_and_version_pull_no_heavy_module(argv):
    code = ("import contextlib, io\nfrom mares_analyze.main import main\n"
            f"with contextlib.redirect_stdout(io.StringIO()):\n    assert main({argv!r}) == 0\n")
    assert _loaded_after(code) == []


def test_sample_format_lists_copied_for_help_equal_the_writers():
    from mares_analyze.commands import sample

    from mares_logs.sim.writers import ALL_FORMATS, FORMATS
    from mares_logs.sim.writers.ardusub_logs import ROV_FORMATS

    assert (sample.FORMATS, sample.ALL_FORMATS, sample.ROV_FORMATS) == (FORMATS, ALL_FORMATS, ROV_FORMATS)


# χ² quantiles before the change (scipy.stats.chi2.ppf, scipy 1.17): (q, dof) -> value
OLD_CHI2 = {(0.005, 6000): 5721.589453754164, (0.995, 6000): 6285.923474182176,
            (0.95, 1): 3.841458820694124, (0.95, 3): 7.814727903251179, (0.005, 2): 0.010025083647088564}


def test_chi2_ppf_equals_scipy_stats():
    from scipy import stats

    from mares_logs.estimation.measures import chi2_ppf

    for dof in (1, 2, 3, 5, 17, 600, 6000, 123_456):
        for q in (0.005, 0.025, 0.5, 0.95, 0.975, 0.995):
            assert chi2_ppf(q, dof) == stats.chi2.ppf(q, dof)
    assert np.array_equal(chi2_ppf([0.005, 0.995], 6000), stats.chi2.ppf([0.005, 0.995], 6000))
    for (q, dof), old in OLD_CHI2.items():
        assert chi2_ppf(q, dof) == old


def test_nis_summary_bounds_unchanged():
    from mares_logs.estimation.measures import nis_summary

    s = nis_summary(np.ones(3000), np.full(3000, 2), probability=0.99)
    assert (s.lower, s.upper) == (0.9535982422923608, 1.0476539123636959)  # before the change


def test_fdi_run_does_not_import_scipy_stats_or_signal():
    """scipy.stats (and scipy.signal, which imports it) cost about a second; fdi uses closed forms."""
    from pathlib import Path

    log = Path(__file__).resolve().parent.parent / "sample_logs" / "healthy_dive.mcap"
    code = ("import contextlib, io\nfrom mares_analyze.main import main\n"
            f"with contextlib.redirect_stdout(io.StringIO()):\n    assert main(['fdi', {str(log)!r}]) == 0\n"
            "assert 'scipy.stats' not in sys.modules and 'scipy.signal' not in sys.modules, "
            "[m for m in sys.modules if m.startswith('scipy.')]")
    subprocess.run([sys.executable, "-c", "import sys\n" + code], check=True, capture_output=True)
