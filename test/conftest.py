"""Compile the core's kernels once before any test (nodes started by tests then load them
from numba's cache instead of compiling inside their start-up waits)."""

import pytest


@pytest.fixture(scope="session", autouse=True)
def compiled_kernels():
    from lwa4_posture_control.core.offline.warmup import warm_up
    warm_up()
