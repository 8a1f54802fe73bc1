"""The simulated person's path: closed, periodic, and passing near the tip when asked."""

import numpy as np
import pytest

from lwa4_posture_control.core.safety.person_path import EllipseWalk, FixedPosition
from lwa4_posture_control.errors import InvalidInput

TIP = (-0.4958, 0.0, 0.727)   # tip of the paper's q0


def _min_distance(path, point, samples=20001):
    times = np.linspace(0.0, path.period, samples)
    return min(np.linalg.norm(path.at(t) - np.asarray(point)) for t in times)


def test_plain_ellipse_is_closed_and_on_the_ellipse():
    path = EllipseWalk(center=(0.1, -0.2), radii=(1.2, 0.8), height=0.9, period=10.0)
    for t in np.linspace(0.0, 10.0, 37):
        p = path.at(t)
        assert ((p[0] - 0.1) / 1.2) ** 2 + ((p[1] + 0.2) / 0.8) ** 2 == pytest.approx(1.0)
        assert p[2] == 0.9
        assert path.at(t + 10.0) == pytest.approx(p)
        assert path.at(t - 30.0) == pytest.approx(p)


def test_approach_passes_at_the_requested_distance_and_stays_periodic():
    path = EllipseWalk(center=(0.0, 0.0), radii=(1.2, 1.0), height=0.9, period=20.0,
                       approach_point=TIP, approach_distance=0.3, approach_phase=0.5)
    t_a = path.closest_approach_time()
    assert np.linalg.norm(path.at(t_a) - np.array(TIP)) == pytest.approx(0.3)
    assert _min_distance(path, TIP) <= 0.3 + 1e-9
    assert _min_distance(path, TIP) > 0.2   # never runs into the tip
    for t in np.linspace(0.0, 20.0, 23):
        assert path.at(t + 20.0) == pytest.approx(path.at(t))
    # far from the approach phase the walk is the plain ellipse
    plain = EllipseWalk(center=(0.0, 0.0), radii=(1.2, 1.0), height=0.9, period=20.0)
    assert path.at(t_a + 10.0) == pytest.approx(plain.at(t_a + 10.0), abs=1e-6)


def test_path_is_smooth():
    path = EllipseWalk(approach_point=TIP, approach_distance=0.3, period=20.0)
    times = np.linspace(0.0, 20.0, 4001)
    pts = np.array([path.at(t) for t in times])
    speed = np.linalg.norm(np.diff(pts, axis=0), axis=1) / np.diff(times)
    assert speed.max() < 3.0                         # a walking person, not a jump
    assert np.abs(np.diff(speed)).max() < 0.05       # continuous velocity


def test_default_config_file_walk_passes_within_0_3_m_of_the_rest_tip(model, q0):
    from lwa4_posture_control.core.control.config import load_ros_parameters
    from lwa4_posture_control.resources import config_path
    p = load_ros_parameters(config_path("human_publisher.yaml"), "human_publisher")
    path = EllipseWalk(center=p["center"], radii=p["radii"], height=p["height"],
                       period=p["period"], phase=p["phase"],
                       approach_point=p["approach_point"] if p["approach"] else None,
                       approach_distance=p["approach_distance"],
                       approach_phase=p["approach_phase"])
    assert _min_distance(path, model.tip_position(q0)) <= 0.3


def test_fixed_and_bad_values():
    assert FixedPosition((1, 2, 3)).at(5.0) == pytest.approx([1, 2, 3])
    with pytest.raises(InvalidInput):
        FixedPosition((1, float("nan"), 3))
    with pytest.raises(InvalidInput):
        EllipseWalk(radii=(0.0, 1.0))
    with pytest.raises(InvalidInput):
        EllipseWalk(period=-1.0)
    with pytest.raises(InvalidInput):
        EllipseWalk(approach_point=(0, 0, 0), approach_distance=0.0)


# --------------------------------------------------------------------------- body points

from lwa4_posture_control.core.safety.person_path import (BODY_POINT_NAMES, BODY_POINT_RADII,
                                                          BODY_POINT_REGIONS, WalkingPerson)


def _walk():
    return EllipseWalk(center=(0.0, 0.0), radii=(1.2, 1.0), height=0.9, period=20.0,
                       approach_point=TIP, approach_distance=0.25, approach_phase=0.5)


def test_body_points_layout_and_chest_is_the_walk_bit_for_bit():
    path = _walk()
    person = WalkingPerson(path)
    assert len(BODY_POINT_NAMES) == len(BODY_POINT_REGIONS) == len(BODY_POINT_RADII) == 4
    for t in np.linspace(0.0, 20.0, 41):
        points = person.at(t)
        assert points.shape == (4, 3)
        assert np.array_equal(points[1], path.at(t))            # chest = /human/position
        assert points[0] == pytest.approx(path.at(t) + [0, 0, 0.40])
        assert points[2][2] == pytest.approx(path.at(t)[2] - 0.45)
        assert person.at(t + 20.0) == pytest.approx(points)     # closed walk


def test_left_hand_is_on_the_persons_left_facing_the_arm():
    # at t = 0 the person is on +x facing -x: their left is -y (z × f), independent of the code
    person = WalkingPerson(EllipseWalk(period=20.0))
    points = person.at(0.0)
    assert points[2] == pytest.approx([1.2, -0.22, 0.45])
    assert points[3] == pytest.approx([1.2, 0.22, 0.45])


def test_right_hand_reaches_to_reach_distance_of_the_tip_only_during_the_approach():
    path = _walk()
    person = WalkingPerson(path, reach_distance=0.15)
    t_a = path.closest_approach_time()
    hands = np.array([person.at(t)[3] for t in np.linspace(0.0, 20.0, 2001)])
    distances = np.linalg.norm(hands - np.array(TIP), axis=1)
    assert np.linalg.norm(person.at(t_a)[3] - np.array(TIP)) == pytest.approx(0.15, abs=1e-9)
    assert 0.13 < distances.min() <= 0.15 + 1e-9    # about there at its closest, never into it
    # half a lap later the hand hangs beside the body
    far = person.at(t_a + 10.0)
    assert far[3][2] == pytest.approx(far[1][2] - 0.45, abs=1e-6)
    speed = np.linalg.norm(np.diff(hands, axis=0), axis=1) / 0.01
    assert speed.max() < 3.0                                    # a reach, not a jump


def test_fixed_person_has_hanging_hands_and_bad_reach_is_refused():
    points = WalkingPerson(FixedPosition((0.0, 1.0, 0.9))).at(3.0)
    assert points[1] == pytest.approx([0.0, 1.0, 0.9])
    assert points[3][2] == pytest.approx(0.45)
    with pytest.raises(InvalidInput):
        WalkingPerson(FixedPosition((0, 1, 1)), reach_distance=-0.1)
