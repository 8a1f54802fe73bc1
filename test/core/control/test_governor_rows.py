"""The governor's constraint rows packed in one compiled call (constraint_rows.py) against the
rows built in Python one by one (governor_rows_reference.py, the session's code before): in a
governed 1 kHz closed loop with 15 body points, objectives ``none`` and ``maximize_pfl_speed``,
both sessions see the same states; every cycle's table (contacts, activity, a, b) and torque
must be the same to the last bit, and the loop must have used every branch (pairs that may
bind and that may not, kept rows, a person whose size changes)."""

import numpy as np
import pinocchio as pin
import pytest

from lwa4_posture_control import resources
from lwa4_posture_control.core.control.config import (CONTROLLER_NODE, ControllerConfig,
                                                      load_ros_parameters)
from lwa4_posture_control.core.offline.experiment import PAPER_Q0
from lwa4_posture_control.core.robot.simulator import ArmSimulator
from lwa4_posture_control.core.robot.joint_jacobians import joint_jacobians_into, support_rows
from lwa4_posture_control.core.safety.contact import BodyPoints
from lwa4_posture_control.core.safety.governor import C_ACTIVE, C_FRESH
from lwa4_posture_control.core.control.session import ControlSession

from governor_rows_reference import PythonRowsSession

REGIONS = ("face", "chest", "face", "lower_arms_wrists", "face")


def _person(rng, tip, count) -> BodyPoints:
    """``count`` spheres 0.08–0.6 m beside the tip: some within pfl_distance, some beyond."""
    directions = rng.normal(size=(count, 3))
    directions /= np.linalg.norm(directions, axis=1)[:, None]
    points = tip + directions * rng.uniform(0.08, 0.6, size=(count, 1))
    return BodyPoints(points, np.full(count, 0.06), [REGIONS[i % 5] for i in range(count)])


@pytest.mark.parametrize("objective", ["none", "maximize_pfl_speed"])
def test_compiled_rows_equal_the_python_rows_in_a_governed_closed_loop(model, objective):
    params = load_ros_parameters(resources.config_path("pfl_scenario.yaml"), CONTROLLER_NODE)
    config = ControllerConfig.from_parameters({**params, "objective": objective,
                                               "objective_point": "tip",
                                               "trajectory.duration": 2.0,   # a fast lap: σ < 1
                                               "speed_governor": "iso_ts_15066",
                                               "pfl_distance": 0.3})
    compiled, python = ControlSession(model, config), PythonRowsSession(model, config)
    sim = ArmSimulator(model, np.array(PAPER_Q0))
    rng = np.random.default_rng(4)
    tip = model.tip_position(np.array(PAPER_Q0))
    fresh = kept = bound = not_bound = sigma_below = 0
    for k in range(700):
        offer = None
        if k % 33 == 0:               # a 30 Hz tracker; one point fewer for a while
            offer = _person(rng, tip, 14 if 300 <= k < 400 else 15)
        t = k * 1e-3
        step = compiled.step(sim.q, sim.qd, t, body_points=offer)
        want = python.step(sim.q, sim.qd, t, body_points=offer)
        assert np.array_equal(step.output.tau, want.output.tau), f"cycle {k}: torques differ"
        assert step.speed_scaling == want.speed_scaling, f"cycle {k}"
        table, reference = compiled._constraint_table, python._constraint_table
        if table is not None:
            assert np.array_equal(table.rows, reference.rows), f"cycle {k}: rows differ"
            active = table.rows[:, C_FRESH] != 0.0
            assert np.array_equal(table.contacts[active], reference.contacts[active]), f"cycle {k}"
            fresh += int(active.sum())
            kept += int(((table.rows[:, C_ACTIVE] != 0.0) & ~active).sum())
        within = [entry[-1] for entry in compiled._body_constraints.values()]
        assert within == [entry[-1] for entry in python._body_constraints.values()]
        assert compiled._neighbour_constraints == python._neighbour_constraints
        bound += sum(within)
        not_bound += len(within) - sum(within)
        sigma_below += step.speed_scaling < 1.0
        sim.step(step.output.tau, 1e-3)
    assert fresh > 700 and kept > 700 and bound > 100 and not_bound > 100 and sigma_below > 100, (
        fresh, kept, bound, not_bound, sigma_below)


def test_joint_jacobians_are_pinocchios_to_the_last_bit(model):
    """``joint_jacobians_into`` from data.J, data.dJ, oMi and ov against getJointJacobian and
    getJointJacobianTimeVariation (LOCAL_WORLD_ALIGNED) and oMi's homogeneous matrix."""
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    data, rng = model.model.createData(), np.random.default_rng(2)
    support = support_rows(model.model)
    J6, J6dot, placement = np.empty((6, model.n)), np.empty((6, model.n)), np.empty((4, 4))
    for _ in range(50):
        q, qd = rng.uniform(-2.5, 2.5, model.n), rng.normal(scale=1.5, size=model.n)
        pin.computeJointJacobiansTimeVariation(model.model, data, q, qd)
        for joint in range(1, model.model.njoints):
            joint_jacobians_into(data.J, data.dJ, support[joint], data.oMi[joint].translation,
                                 data.oMi[joint].rotation, data.ov[joint].linear,
                                 data.ov[joint].angular, J6, J6dot, placement)
            assert np.array_equal(J6, pin.getJointJacobian(model.model, data, joint, lwa))
            assert np.array_equal(J6dot, pin.getJointJacobianTimeVariation(model.model, data, joint, lwa))
            assert np.array_equal(placement, data.oMi[joint].homogeneous)

