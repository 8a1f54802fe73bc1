"""Closed loop on the Panda and the UR5 (example-robot-data): the self-motion objectives near
a person, with a gain that drives the null space hard, stay within the joint speed limits at
every sample while the tip holds (self_motion_limit.py). Simulation only, not a certified
safety function."""

import numpy as np
import pytest

from lwa4_posture_control.core.control.controller import Gains, PostureController
from lwa4_posture_control.core.robot.description import load_robot, package_share
from lwa4_posture_control.core.robot.limits import LimitSettings
from lwa4_posture_control.core.robot.simulator import ArmSimulator

STEPS, DT = 400, 1e-3          # 0.4 s at 1 kHz
FRACTION = 0.9                 # speed_limit_fraction
K = 150.0                      # objective gain: drives the null space far past the limits


def _run(robot, model, objective, fraction):
    """(max over samples and joints of |q̇_i|/q̇_max,i, max tip error [m])."""
    controller = PostureController(model, objective, Gains(k=K),
                                   limits=LimitSettings(speed_limit_fraction=fraction))
    sim = ArmSimulator(model, np.array(robot.q0), dt=DT)
    x_hold = model.tip_position(np.array(robot.q0))
    person = x_hold + np.array([0.25, 0.15, 0.0])
    worst, error = 0.0, 0.0
    for _ in range(STEPS):
        u = person - model.tip_position(sim.q)
        out = controller.compute(sim.q, sim.qd, x_hold, np.zeros(3), np.zeros(3), u)
        sim.step(out.tau, DT)
        worst = max(worst, float(np.max(np.abs(sim.qd) / model.limits.velocity)))
        error = max(error, float(np.linalg.norm(out.tip_error)))
    return worst, error


@pytest.fixture(scope="module", params=["panda", "ur5"])
def arm(request):
    if package_share("example-robot-data") is None:
        pytest.skip("example-robot-data is not installed (pip install .[robots])")
    robot = load_robot(request.param)
    return robot, robot.build_model()


def test_self_motion_stays_within_the_joint_speed_limits(arm):
    """With the saturation (speed_limit_fraction 0.9) |q̇_i| ≤ 0.9 q̇_max,i (to the simulator's
    integration, 0.1 %) and the tip holds; with it off (0) the same drive exceeds the limits."""
    robot, model = arm
    worst, error = _run(robot, model, "minimize_effective_mass", FRACTION)
    assert worst <= FRACTION * 1.001, f"{robot.name}: |q̇|/q̇_max {worst:.4f}"
    assert error < 1e-3, f"{robot.name}: tip error {error * 1e3:.2f} mm"
    unlimited, _ = _run(robot, model, "minimize_effective_mass", 0.0)
    assert unlimited > 1.5, f"{robot.name}: the test's drive no longer reaches the limits"
