"""ControlSession: trajectory anchoring, restarts and the live direction (core/session.py)."""

import numpy as np

from lwa4_posture_control.core.config import ControllerConfig
from lwa4_posture_control.core.session import ControlSession


def test_anchors_at_the_first_state_and_restarts_when_time_goes_back(model, q0):
    session = ControlSession(model, ControllerConfig.from_parameters({}))
    first = session.step(q0, np.zeros(7), 3.0)
    assert first.restarted and session.episode == 1 and session.t_start == 3.0
    assert np.array_equal(first.output.x_desired, model.tip_position(q0))
    later = session.step(q0, np.zeros(7), 4.0)
    assert not later.restarted
    assert not np.allclose(later.output.x_desired, first.output.x_desired)   # the curve moves on
    q1 = q0 + 0.05
    again = session.step(q1, np.zeros(7), 0.5)                                 # time went back
    assert again.restarted and session.episode == 2
    assert np.allclose(again.output.x_desired, model.tip_position(q1))
    # at rest on the re-anchored trajectory: no tracking error, no torque spike
    assert again.output.tip_error_norm == 0.0


def test_human_positions_steer_u_and_bad_ones_are_reported(model, q0):
    config = ControllerConfig.from_parameters({"direction_time_constant": 0.0})
    session = ControlSession(model, config)
    tip = model.tip_position(q0)
    step = session.step(q0, np.zeros(7), 0.0, human=tip + [0.0, 1.0, 0.0])
    assert step.human.accepted and np.allclose(step.output.u, [0.0, 1.0, 0.0])
    step = session.step(q0, np.zeros(7), 0.001, human=[np.nan, 0.0, 0.0])
    assert not step.human.accepted and np.allclose(step.output.u, [0.0, 1.0, 0.0])
    step = session.step(q0, np.zeros(7), 1.0)                                  # silent > timeout
    assert step.human is None and np.allclose(step.output.u, config.default_direction)
