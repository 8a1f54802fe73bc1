"""Trajectories: derivatives against finite differences, rest at the ends, workspace."""

import numpy as np
import pytest

from lwa4_posture_control.core.control.config import ControllerConfig
from lwa4_posture_control.core.control.trajectory import (ClosedCurve, ConstantSetpoint,
                                                          Waypoints, make_trajectory,
                                                          quintic_time_scaling)
from lwa4_posture_control.errors import InvalidInput

H = 1e-5


def _check_derivatives(traj, times):
    for t in times:
        x, xd, xdd = traj.sample(t)
        xp, xdp, _ = traj.sample(t + H)
        xm, xdm, _ = traj.sample(t - H)
        assert np.allclose(xd, (xp - xm) / (2 * H), atol=1e-8)
        assert np.allclose(xdd, (xdp - xdm) / (2 * H), atol=1e-6)


def test_quintic_time_scaling_ends_at_rest():
    assert quintic_time_scaling(0.0) == (0.0, 0.0, 0.0)
    assert quintic_time_scaling(1.0) == (1.0, 0.0, 0.0)
    s, ds, dds = quintic_time_scaling(0.5)
    assert np.isclose(s, 0.5) and np.isclose(ds, 1.875) and np.isclose(dds, 0.0)


def test_paper_curve_starts_and_ends_at_rest_at_q0_tip(model, q0):
    start = model.tip_position(q0)
    traj = ControllerConfig.from_parameters({}).make_trajectory(start)
    assert isinstance(traj, ClosedCurve)
    for t in (0.0, traj.duration):
        x, xd, xdd = traj.sample(t)
        assert np.allclose(x, start) and np.allclose(xd, 0) and np.allclose(xdd, 0)
    _check_derivatives(traj, np.linspace(0.1, traj.duration - 0.1, 37))


def test_paper_curve_is_3d_sized_and_well_inside_the_workspace(model, q0):
    start = model.tip_position(q0)
    traj = ControllerConfig.from_parameters({}).make_trajectory(start)
    pts = np.array([traj.sample(t)[0] for t in np.linspace(0, traj.duration, 400)])
    extent = pts.max(axis=0) - pts.min(axis=0)
    assert np.all(extent > 0.05) and 0.1 <= extent.max() <= 0.2        # docs/design.md: 0.1–0.2 m
    shoulder = np.array([0.0, 0.0, 0.24])                               # joint-2 axis
    reach = 0.7334                                                      # lwa4d_model.yaml summary
    distance = np.linalg.norm(pts - shoulder, axis=1)
    assert distance.max() <= distance[0] + 1e-9 and distance.max() < 0.96 * reach


def test_waypoints_pass_through_points_smoothly():
    pts = np.array([[0.0, 0.0, 0.5], [0.1, 0.0, 0.5], [0.1, 0.1, 0.4]])
    traj = Waypoints(pts, [0.0, 2.0, 5.0])
    for p, t in zip(pts, (0.0, 2.0, 5.0)):
        x, xd, _ = traj.sample(t)
        assert np.allclose(x, p) and np.allclose(xd, 0.0)
    _check_derivatives(traj, [0.3, 1.0, 1.7, 2.5, 4.9])
    assert np.allclose(traj.sample(10.0)[0], pts[-1])


def test_make_trajectory_variants_and_errors():
    start = np.array([0.1, 0.2, 0.3])
    assert np.allclose(make_trajectory("setpoint", start).sample(3.0)[0], start)
    assert np.allclose(make_trajectory("setpoint", start, setpoint=[1, 2, 3]).sample(0)[0], [1, 2, 3])
    wp = make_trajectory("waypoints", start, waypoints=[0.2, 0.2, 0.3], waypoint_times=[1.0])
    assert np.allclose(wp.sample(0.0)[0], start) and np.allclose(wp.sample(1.0)[0], [0.2, 0.2, 0.3])
    with pytest.raises(InvalidInput, match="accepted"):
        make_trajectory("spiral", start)
    with pytest.raises(InvalidInput, match="increasing"):
        Waypoints([[0, 0, 0], [1, 1, 1]], [1.0, 1.0])
    with pytest.raises(InvalidInput, match="3·k"):
        make_trajectory("waypoints", start, waypoints=[1.0, 2.0], waypoint_times=[1.0])
    with pytest.raises(InvalidInput, match="finite"):
        ConstantSetpoint([np.nan, 0, 0])
