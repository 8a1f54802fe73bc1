"""Shared fixtures of the core tests: one model and the paper rest posture."""

import numpy as np
import pytest

from lwa4_posture_control.core.offline.experiment import PAPER_Q0
from lwa4_posture_control.core.robot.model import ArmModel


@pytest.fixture(scope="session")
def model():
    return ArmModel()


@pytest.fixture(scope="session")
def q0():
    return np.array(PAPER_Q0)
