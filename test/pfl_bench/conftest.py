"""Shared fixtures of the benchmark-suite tests: one arm model."""

import pytest

from lwa4_posture_control.core.robot.model import ArmModel


@pytest.fixture(scope="session")
def model():
    return ArmModel()
