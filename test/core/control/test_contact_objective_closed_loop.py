"""``minimize_effective_mass`` at the contact point in the closed loop (controller ↔ simulator):
the governor scenario of config/pfl_scenario.yaml (a wide 10 s lap past a face) with the
governor off and the default k = 2, where the self-motion once ran away (13× the joint speed
limits, ‖ė_N‖ 10 rad/s).

The cause was ġ: it was the rate of the gradient at a point held fixed in its link, while the
g applied each cycle is taken at the pair's closest point, which slides over the link as the
arm moves past the person (ġ was 5× the rate of the applied g and pointed elsewhere; eq. (4)
then commanded an acceleration the applied g did not follow). Checked here against
independent figures of the same run: the central difference of the applied g along the
simulated trajectory, the joint speeds the simulator reached, and the sub-task error.
"""

import numpy as np
import pytest

from lwa4_posture_control import resources
from lwa4_posture_control.core.control.config import (CONTROLLER_NODE, ControllerConfig,
                                                      load_ros_parameters)
from lwa4_posture_control.core.control.contact_objective import ContactSubtask
from lwa4_posture_control.core.offline.experiment import PAPER_Q0
from lwa4_posture_control.core.control.session import ControlSession
from lwa4_posture_control.core.robot.simulator import ArmSimulator

FACE_BESIDE_PATH = (-0.45, -0.35, 0.73)   # docs/speed-governor.md's scenario
DURATION = 3.0   # s; the run away began at 2.8 s (joint speeds 4× their limits by 2.87 s)
DT = 1e-3


@pytest.fixture(scope="module")
def run(model):
    """One run: per cycle the sub-task (g, ġ) the contact objective gave, the pair it followed
    and whether a blend was running, and the simulated q̇ and ‖ė_N‖."""
    params = load_ros_parameters(resources.config_path("pfl_scenario.yaml"), CONTROLLER_NODE)
    config = ControllerConfig.from_parameters({**params, "objective": "minimize_effective_mass",
                                               "objective_point": "contact", "k": 2.0,
                                               "speed_governor": "off"})
    session, sim = ControlSession(model, config), ArmSimulator(model, np.array(PAPER_Q0))
    record = []
    original = ContactSubtask.subtask

    def recording(self, state, contact, time):
        value, g, g_rate = original(self, state, contact, time)
        record.append((g.copy(), g_rate.copy(), self.pair, self._blend is not None))
        return value, g, g_rate

    qd, e_N = [], []
    ContactSubtask.subtask = recording
    try:
        for k in range(int(round(DURATION / DT))):
            step = session.step(sim.q, sim.qd, k * DT, human=np.array(FACE_BESIDE_PATH))
            qd.append(sim.qd.copy())
            e_N.append(step.output.subtask_error_norm)
            sim.step(step.output.tau, DT)
    finally:
        ContactSubtask.subtask = original
    g, g_rate, pairs, blending = zip(*record)
    return {"g": np.array(g), "g_rate": np.array(g_rate), "pairs": pairs,
            "blending": np.array(blending), "qd": np.array(qd), "e_N": np.array(e_N),
            "speed_limit": model.limits.velocity}


def test_the_arm_stays_within_its_joint_speed_limits(run):
    """The commanded speed is at most 0.9 of the limits (limits.py); an arm that follows its
    command stays within them (before: 4.0× the limit at 2.87 s)."""
    ratio = np.abs(run["qd"]) / run["speed_limit"]
    print("max joint speed / limit", ratio.max())
    assert ratio.max() <= 1.0


def test_the_self_motion_follows_its_command(run):
    """‖ė_N‖ after the first 0.5 s (g starts from the rest posture) stays small (before: 1.7
    rad/s at 2.87 s; the tip objectives' runs stay below 0.015). Up to 0.07 rad/s where the
    self-motion's drive is saturated for the joint speed limits (self_motion_limit.py): ė_N
    is then N(s g − q̇) and s changes from cycle to cycle."""
    print("max ‖ė_N‖ after 0.5 s", run["e_N"][500:].max())
    assert run["e_N"][500:].max() <= 0.1


def test_g_rate_is_the_rate_of_the_applied_g_along_the_trajectory(run):
    """ġ of each cycle against the central difference of the g applied one cycle before and
    after, along the simulated motion (before: off by up to 13× the rate itself). Left out: two
    cycles either side of a change of the followed pair or of a blend's start and end, where
    g̈ jumps and the central difference itself is off."""
    g, g_rate = run["g"], run["g_rate"]
    events = [k for k in range(1, len(g)) if run["pairs"][k] != run["pairs"][k - 1]
              or run["blending"][k] != run["blending"][k - 1]]
    near_event = np.zeros(len(g), dtype=bool)
    for k in events:
        near_event[max(k - 2, 0):k + 3] = True
    difference = (g[2:] - g[:-2]) / (2 * DT)
    inner = ~near_event[1:-1]
    error = np.linalg.norm(g_rate[1:-1] - difference, axis=1)[inner]
    scale = np.maximum(np.linalg.norm(difference, axis=1)[inner], 1.0)   # rad/s²
    print("events", len(events), "largest ġ error / max(|Δg/Δt|, 1)", (error / scale).max())
    assert inner.sum() > 0.9 * inner.size
    assert (error / scale).max() <= 0.01
