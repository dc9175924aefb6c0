from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
REAL_LOGS = REPO.parent / "shared" / "real_logs"


def pytest_addoption(parser):
    parser.addoption("--slow", action="store_true", default=False,
                     help="also run the long variants (marked 'slow', e.g. the full fuzz suite)")


def pytest_collection_modifyitems(config, items):
    """Tests marked 'slow' are skipped unless --slow is given (the default run, CI's, stays fast)."""
    if config.getoption("--slow"):
        return
    skip = pytest.mark.skip(reason="long variant: run with --slow")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)


@pytest.fixture(scope="session")
def repo() -> Path:
    return REPO


@pytest.fixture(scope="session")
def real_logs() -> Path:
    if not REAL_LOGS.is_dir():
        pytest.skip(f"real logs not found at {REAL_LOGS} (../shared/real_logs beside the checkout)")
    return REAL_LOGS


@pytest.fixture(scope="session")
def vehicle():
    from mares_logs.vehicle import load_vehicle

    return load_vehicle()


@pytest.fixture(scope="session")
def model(vehicle):
    from mares_logs.vehicle import VerticalModel

    return VerticalModel.from_params(vehicle)
