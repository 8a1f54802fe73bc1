"""The speed governor keeps the path's own joint velocity within the joint speed limits
(governor.py "The joint speeds"; limits.path_speed_scaling): σ* ≤ σ_q."""

import numpy as np
import pytest

from lwa4_posture_control.core.control.config import ControllerConfig
from lwa4_posture_control.core.control.session import ControlSession
from lwa4_posture_control.core.offline.experiment import PAPER_Q0
from lwa4_posture_control.core.robot.limits import path_speed_scaling
from lwa4_posture_control.core.robot.simulator import ArmSimulator


def test_path_speed_scaling_meets_the_tightest_joint_bound():
    rng = np.random.default_rng(5)
    limit = np.linspace(0.4, 1.2, 7)
    for _ in range(200):
        velocity = rng.normal(scale=0.6, size=7)
        sigma = path_speed_scaling(velocity, limit, 0.9)
        room = 0.9 * limit - sigma * np.abs(velocity)
        assert 0.0 <= sigma <= 1.0 and room.min() >= -1e-12
        # the largest such σ: 1, or one joint exactly at its bound
        assert sigma == 1.0 or room.min() == pytest.approx(0.0, abs=1e-12)
        assert sigma == pytest.approx(min(1.0, np.min(0.9 * limit / np.abs(velocity))), rel=1e-14)
    assert path_speed_scaling(np.ones(7), limit, 0.0) == 1.0          # fraction 0: off
    assert path_speed_scaling(np.zeros(7), limit, 0.9) == 1.0


def _run(model, governor: str, seconds: float = 2.0):
    """The paper's closed curve five times as fast (1 s period): its own joint velocity exceeds
    the LWA4D's limits; no person."""
    config = ControllerConfig.from_parameters({"objective": "none", "speed_governor": governor,
                                               "trajectory.duration": 1.0})
    session, sim = ControlSession(model, config), ArmSimulator(model, np.array(PAPER_Q0))
    speeds, sigma = [], []
    for k in range(int(seconds * 1000)):
        step = session.step(sim.q, sim.qd, k * 1e-3)
        sim.step(step.output.tau, 1e-3)
        speeds.append(np.max(np.abs(sim.qd) / model.limits.velocity))
        sigma.append(step.speed_scaling)
    return np.array(speeds), np.array(sigma)


def test_the_governor_slows_a_path_too_fast_for_the_joints(model):
    fast, _ = _run(model, "off")
    governed, sigma = _run(model, "iso_ts_15066")
    settled = slice(500, None)                  # after σ has fallen from its start at 1
    assert fast[settled].max() > 1.2, "the test path must exceed the joint speed limits"
    assert sigma.min() < 0.9
    # σ follows σ_q within its rate limits, so f·q̇_max (0.9) may be passed while σ_q falls
    # along the path (0.95 measured here), the URDF limit not
    assert governed[settled].max() < 1.0, governed[settled].max()
    assert np.median(governed[settled]) <= 0.9 * 1.01
    assert np.all(np.isfinite(sigma))
