"""ControlSession: trajectory anchoring, restarts and the live direction (core/control/session.py)."""

import numpy as np

from lwa4_posture_control.core.control.config import ControllerConfig
from lwa4_posture_control.core.control.session import ControlSession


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


def _run_with_brake(model, q0, hold_error):
    """1 kHz loop with the arm held by brakes from 8.0 s to 8.5 s (commands ignored)."""
    from lwa4_posture_control.core.robot.simulator import ArmSimulator
    config = ControllerConfig.from_parameters({"trajectory_hold_error": hold_error})
    session, sim = ControlSession(model, config), ArmSimulator(model, q0)
    errors = []
    for k in range(11000):
        t = k / 1000.0
        out = session.step(sim.q, sim.qd, t).output
        errors.append((t, out.tip_error_norm))
        if k == 8000:
            sim.brake()
        if k == 8500:
            sim.release()
        sim.step(out.tau, 1e-3)
    return np.array(errors)


def test_trajectory_hold_bounds_the_catch_up_after_a_brake_episode(model, q0):
    free = _run_with_brake(model, q0, 0.0)
    held = _run_with_brake(model, q0, 0.005)
    after = free[:, 0] >= 8.0
    print("max tip error after a 0.5 s brake: without hold", free[after, 1].max(),
          "m, with hold", held[after, 1].max(), "m")
    assert free[after, 1].max() > 0.015             # the curve ran on while the arm was held
    assert held[after, 1].max() < 0.0055            # it waited: at most the hold error (+1 step)
    assert held[-1, 1] < 1e-4 and free[-1, 1] < 1e-4  # both track again afterwards
    assert np.array_equal(free[free[:, 0] < 8.0], held[held[:, 0] < 8.0])  # no effect before
