"""Compile the core's kernels once before any test (nodes started by tests then load them
from numba's cache instead of compiling inside their start-up waits)."""

from pathlib import Path

import pytest


@pytest.fixture(scope="session", autouse=True)
def compiled_kernels():
    from lwa4_posture_control.core.offline.warmup import warm_up
    warm_up()


# `pytest -n 2` (pytest-xdist, `make test`): the tests of a file run in one worker, and a whole
# folder whose session fixtures are costly (the sweep's Dask cluster, the analysis' recorded
# bags, the posture suite's runs) in one worker too, so each fixture is built once.
_SHARED_FIXTURE_DIRS = ("sweep", "analysis", "pfl_bench")


def pytest_collection_modifyitems(config, items):
    root = Path(__file__).resolve().parent
    for item in items:
        parts = item.path.relative_to(root).parts
        group = parts[0] if parts[0] in _SHARED_FIXTURE_DIRS else "/".join(parts)
        item.add_marker(pytest.mark.xdist_group(group))
