"""Marker geometry: force ellipsoid axes against an independent computation."""

import numpy as np
import pytest

from lwa4_posture_control.core.control.trajectory import make_trajectory
from lwa4_posture_control.core.robot.visual import (direction_arrow, force_ellipsoid,
                                                    rotation_to_quaternion, sample_path)
from lwa4_posture_control.errors import InvalidInput


def _quaternion_to_rotation(q):
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def test_semi_axis_along_an_eigenvector_is_the_force_transmission_ratio(model, q0):
    J = model.state(q0, np.zeros(7), dynamics=False).J
    ellipsoid = force_ellipsoid(J)
    # independent: SVD of J, σ_i² are the eigenvalues of JJᵀ, left singular vectors the axes
    U, sigma, _ = np.linalg.svd(J)
    for i in range(3):
        u = U[:, i]
        phi = (u @ J @ J.T @ u) ** -0.5
        assert phi == pytest.approx(1.0 / sigma[i], rel=1e-9)
        assert ellipsoid.radius_along(u) == pytest.approx(phi, rel=1e-9)
    assert np.sort(ellipsoid.semi_axes) == pytest.approx(np.sort(1.0 / sigma), rel=1e-9)
    # each axis column is an eigenvector with its semi-axis
    for i in range(3):
        v = ellipsoid.axes[:, i]
        assert (v @ J @ J.T @ v) ** -0.5 == pytest.approx(ellipsoid.semi_axes[i], rel=1e-9)


def test_ellipsoid_surface_points_satisfy_the_quadratic_form(model):
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.uniform(-1.0, 1.0, 7)
        J = model.state(q, np.zeros(7), dynamics=False).J
        e = force_ellipsoid(J)
        for _ in range(5):
            u = rng.normal(size=3)
            u /= np.linalg.norm(u)
            F = e.radius_along(u) * u
            assert F @ (J @ J.T) @ F == pytest.approx(1.0, rel=1e-9)


def test_marker_orientation_maps_local_axes_to_the_eigenvectors(model, q0):
    J = model.state(q0 + 0.3, np.zeros(7), dynamics=False).J
    e = force_ellipsoid(J)
    R = _quaternion_to_rotation(e.quaternion())
    assert R == pytest.approx(e.axes, abs=1e-9)
    assert np.linalg.det(e.axes) == pytest.approx(1.0)
    assert np.linalg.norm(e.quaternion()) == pytest.approx(1.0)


@pytest.mark.parametrize("angle", [0.0, 0.5, np.pi - 1e-3, np.pi])
def test_rotation_to_quaternion_round_trip(angle):
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    R = np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K
    assert _quaternion_to_rotation(rotation_to_quaternion(R)) == pytest.approx(R, abs=1e-9)


def test_display_diameters_scale_and_clip(model, q0):
    e = force_ellipsoid(model.state(q0, np.zeros(7), dynamics=False).J)
    d = e.display_diameters(scale=0.02, min_diameter=0.01, max_diameter=0.3)
    expected = np.clip(2 * 0.02 * e.semi_axes, 0.01, 0.3)
    assert d == pytest.approx(expected)
    singular = force_ellipsoid(np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 0.0]]))
    assert np.isinf(singular.semi_axes).sum() == 1
    assert np.all(np.isfinite(singular.display_diameters()))


def test_bad_jacobian_is_refused():
    with pytest.raises(InvalidInput):
        force_ellipsoid(np.full((3, 7), np.nan))
    with pytest.raises(InvalidInput):
        force_ellipsoid(np.zeros((2, 7)))


def test_arrow_and_path():
    start, end = direction_arrow([0, 0, 1], [0, 2, 0], length=0.5)
    assert end == pytest.approx([0, 0.5, 1])
    traj = make_trajectory("closed_curve", [0.1, 0.2, 0.3], duration=10.0)
    pts = sample_path(traj, samples=50)
    assert pts.shape == (50, 3)
    assert pts[0] == pytest.approx([0.1, 0.2, 0.3]) and pts[-1] == pytest.approx(pts[0])
    assert sample_path(make_trajectory("setpoint", [1, 2, 3]), samples=3) == pytest.approx(
        np.tile([1, 2, 3], (3, 1)))


# --------------------------------------------------------------------------- contact marker

from lwa4_posture_control.core.robot.visual import contact_marker, speed_ratio_color  # noqa: E402
from lwa4_posture_control.interface import CONTACT_NAMES  # noqa: E402


def _contact_values(**named):
    values = dict.fromkeys(CONTACT_NAMES, 0.0)
    values.update(named)
    return [values[n] for n in CONTACT_NAMES]


def test_speed_ratio_colour_runs_green_yellow_red():
    assert speed_ratio_color(0.0) == (0.0, 1.0, 0.0)
    assert speed_ratio_color(-3.0) == (0.0, 1.0, 0.0)     # receding: green
    assert speed_ratio_color(0.5) == (1.0, 1.0, 0.0)
    assert speed_ratio_color(1.0) == (1.0, 0.0, 0.0)
    assert speed_ratio_color(7.0) == (1.0, 0.0, 0.0)
    assert speed_ratio_color(0.25) == pytest.approx((0.5, 1.0, 0.0))
    assert speed_ratio_color(float("nan")) == (0.5, 0.5, 0.5)
    assert speed_ratio_color(float("inf")) == (1.0, 0.0, 0.0)     # v_max = 0: no speed is safe
    assert speed_ratio_color(float("-inf")) == (0.0, 1.0, 0.0)    # ... while receding


def test_contact_marker_joins_the_closest_pair_and_names_the_region():
    values = _contact_values(distance=0.2, body_region=2, contact_point_x=0.1, contact_point_y=0.2,
                             contact_point_z=0.3, body_point_x=0.3, body_point_y=0.2,
                             body_point_z=0.3, permissible_speed=1.505, speed_ratio=0.75)
    marker = contact_marker(values, ["face", "chest", "hands_fingers"])
    assert marker.start == pytest.approx([0.1, 0.2, 0.3])
    assert marker.end == pytest.approx([0.3, 0.2, 0.3])
    assert marker.color == pytest.approx((1.0, 0.5, 0.0))
    assert marker.text.startswith("hands_fingers: v_max 1.50 m/s")
    assert marker.text_position == pytest.approx([0.2, 0.2, 0.38])
    assert "unknown region" in contact_marker(_contact_values(body_region=9), ["face"]).text
    with pytest.raises(InvalidInput):
        contact_marker(values[:-1], ["face"])
    with pytest.raises(InvalidInput):
        contact_marker(_contact_values(contact_point_x=float("nan")), ["face"])
