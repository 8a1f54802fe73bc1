"""Robustness of the controller: property-based tests over random states,
directions and human positions, and a trajectory through the stretched singularity."""

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from lwa4_posture_control.core.control.controller import PostureController
from lwa4_posture_control.core.offline.experiment import preset, run_experiment
from lwa4_posture_control.core.control.force_direction import ForceDirection
from lwa4_posture_control.core.robot.model import ArmModel
from lwa4_posture_control.core.control.objectives import OBJECTIVES
from lwa4_posture_control.errors import InvalidInput

MODEL = ArmModel()
CONTROLLERS = {name: PostureController(MODEL, name) for name in OBJECTIVES}

finite = st.floats(min_value=-1e3, max_value=1e3, allow_nan=False)
anything = st.floats(allow_nan=True, allow_infinity=True)
joint_positions = st.lists(st.floats(-3.2, 3.2), min_size=7, max_size=7).map(np.array)
joint_speeds = st.lists(st.floats(-2.0, 2.0), min_size=7, max_size=7).map(np.array)
points = st.lists(st.floats(-2.0, 2.0), min_size=3, max_size=3).map(np.array)
directions = st.lists(finite, min_size=3, max_size=3).map(np.array).filter(lambda v: np.linalg.norm(v) > 1e-6)
common = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@common
@given(q=joint_positions, qd=joint_speeds, target=points, u=directions,
       objective=st.sampled_from(sorted(OBJECTIVES)))
def test_torque_is_finite_and_within_effort_limits_everywhere(q, qd, target, u, objective):
    out = CONTROLLERS[objective].compute(q, qd, target, np.zeros(3), np.zeros(3), u, np.zeros(3))
    assert np.all(np.isfinite(out.tau))
    assert np.all(np.abs(out.tau) <= MODEL.limits.effort)


@common
@given(q=joint_positions, qd=joint_speeds, u=directions, u_rate=points,
       objective=st.sampled_from(sorted(OBJECTIVES)))
def test_null_space_acceleration_is_invisible_to_the_task_where_well_conditioned(q, qd, u, u_rate, objective):
    state = MODEL.state(q, qd)
    sigma_min = np.linalg.svd(state.J, compute_uv=False)[-1]
    controller = CONTROLLERS[objective]
    if sigma_min < 2 * controller.damping.sigma_threshold:
        return   # damped region: J·θ̈_N = 0 holds only approximately there
    out = controller.compute_from_state(state, state.x, np.zeros(3), np.zeros(3), u, u_rate)
    scale = max(1.0, np.linalg.norm(out.null_space_acceleration))
    assert np.linalg.norm(state.J @ out.null_space_acceleration) <= 1e-8 * scale


@common
@given(values=st.lists(anything, min_size=7, max_size=7))
def test_non_finite_state_is_refused_not_propagated(values):
    q = np.array(values)
    if np.all(np.isfinite(q)):
        return
    with pytest.raises(InvalidInput):
        CONTROLLERS["minimize_force"].compute(q, np.zeros(7), np.zeros(3), np.zeros(3), np.zeros(3), [1, 0, 0])


@common
@given(human=st.lists(anything, min_size=3, max_size=3), tip=points, t=st.floats(0, 100))
def test_any_human_position_gives_a_unit_direction_with_bounded_rate(human, tip, t):
    fd = ForceDirection(time_constant=0.1)
    fd.update(tip, t)
    fd.offer_human(human, t, tip)
    u, u_rate = fd.update(tip, t + 1e-3)
    assert np.isclose(np.linalg.norm(u), 1.0) and np.all(np.isfinite(u_rate))
    assert np.linalg.norm(u_rate) <= 2.0 / 0.1 + 1e-9


@pytest.mark.parametrize("name", ["paper", "default"])
def test_target_outside_the_workspace_and_back(name):
    """The tip is asked to leave the workspace (0.95 m from the shoulder, through the
    stretched singularity) and come back: torques stay finite and within limits, the
    speed excess of the main task is reported, and tracking recovers."""
    start = MODEL.tip_position(preset(name).q0)
    cfg = preset(name, duration=10.0)
    cfg = replace(cfg, controller=cfg.controller.with_changes(trajectory={
        "type": "waypoints", "waypoints": [-0.9, 0.0, 0.6, *start], "waypoint_times": [3.0, 7.0]}))
    log = run_experiment(cfg, MODEL)
    err = np.linalg.norm(log["x"] - log["x_desired"], axis=1)
    assert np.all(np.isfinite(log["tau"]))
    assert np.all(np.abs(log["tau"]) <= MODEL.limits.effort)
    assert log["sigma_min"].min() < 1e-3              # it really went through the singularity
    assert err.max() > 0.1                             # and could not follow out there
    assert log["task_exceeds_speed_limit"].any()      # the excess was reported
    assert err[log["t"] >= 9.0].max() < 1e-5          # recovered after coming back
