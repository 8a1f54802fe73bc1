"""Contact monitor (core/safety/contact.py) against independent computations: the distance against
brute-force sampling of the URDF's collision shapes, J_c, J̇_c, u̇_c and v_c against finite
differences of the contact point's position (held fixed in its link), m_R against Pinocchio's
M⁻¹ directly, v_max and F against the body model's formulas; penetration and bad input."""

import math
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest

from lwa4_posture_control.core.safety.body_model import (load_body_model, permissible_speed,
                                                         predicted_force)
from lwa4_posture_control.core.safety.contact import BodyPoints, ContactMonitor
from lwa4_posture_control.errors import InvalidInput
from lwa4_posture_control.interface import CONTACT_NAMES

H = 1e-6


@pytest.fixture(scope="module")
def body():
    return load_body_model()


@pytest.fixture(scope="module")
def monitor(model, body):
    return ContactMonitor(model, body)


def _postures(model, count, seed=3):
    rng = np.random.default_rng(seed)
    lower, upper = model.limits.lower, model.limits.upper
    return [rng.uniform(0.6 * lower, 0.6 * upper) for _ in range(count)]


def _surface_samples(model, q):
    """{link: (K, 3) points in the base frame} sampled on each moving link's URDF collision
    shape (cylinder side and caps, or sphere), placed with Pinocchio's frame placements."""
    root = ET.parse(model.urdf_path).getroot()
    data = model.model.createData()
    pin.framesForwardKinematics(model.model, data, q)
    base = data.oMf[model.model.getFrameId(model.base_frame)]
    samples = {}
    for link in root.findall("link"):
        collision = link.find("collision")
        name = link.get("name")
        frame = model.model.getFrameId(name)
        if collision is None or model.model.frames[frame].parentJoint == 0:
            continue
        origin = collision.find("origin")
        xyz = np.array([float(v) for v in origin.get("xyz").split()])
        rpy = np.array([float(v) for v in origin.get("rpy", "0 0 0").split()])
        shape = collision.find("geometry")[0]
        radius = float(shape.get("radius"))
        theta = np.linspace(0.0, 2 * np.pi, 240, endpoint=False)
        if shape.tag == "cylinder":
            half = float(shape.get("length")) / 2
            z = np.linspace(-half, half, 120)
            side = np.stack([np.repeat(radius * np.cos(theta)[None], z.size, 0),
                             np.repeat(radius * np.sin(theta)[None], z.size, 0),
                             np.repeat(z[:, None], theta.size, 1)], -1).reshape(-1, 3)
            rho = np.linspace(0.0, radius, 40)
            disc = np.stack([np.outer(rho, np.cos(theta)), np.outer(rho, np.sin(theta))], -1).reshape(-1, 2)
            caps = [np.column_stack([disc, np.full(len(disc), s * half)]) for s in (-1, 1)]
            local = np.vstack([side] + caps)
        else:
            phi = np.linspace(0.0, np.pi, 120)
            local = radius * np.stack([np.outer(np.sin(phi), np.cos(theta)),
                                       np.outer(np.sin(phi), np.sin(theta)),
                                       np.outer(np.cos(phi), np.ones_like(theta))], -1).reshape(-1, 3)
        placement = base.actInv(data.oMf[frame] * pin.SE3(pin.rpy.rpyToMatrix(*rpy), xyz))
        samples[name] = local @ placement.rotation.T + placement.translation
    return samples


def test_distance_and_closest_point_against_brute_force_sampling(model, monitor):
    rng = np.random.default_rng(7)
    for q in _postures(model, 6):
        samples = _surface_samples(model, q)
        state = model.state(q, np.zeros(7))
        tip = state.x
        for _ in range(3):
            centre = tip + rng.normal(size=3) * 0.4
            radius = rng.uniform(0.0, 0.1)
            contact = monitor.evaluate(state, BodyPoints.single(centre, radius, "chest"))
            per_link = {name: np.linalg.norm(s - centre, axis=1).min() - radius for name, s in samples.items()}
            nearest = min(per_link, key=per_link.get)
            if per_link[nearest] < 0:
                continue   # inside: the sampled surface distance is not the signed one
            # sampling finds points on the surface only, so it can only over-estimate (by the
            # grid's sagitta, < 0.1 mm here)
            assert per_link[nearest] - 1e-4 <= contact.signed_distance <= per_link[nearest] + 1e-9
            second = sorted(per_link.values())[1]
            if second - per_link[nearest] > 2e-3:     # a clear winner: the same link
                assert contact.link_name == nearest
            # p_c lies on that link's sampled surface and d = ‖c − p_c‖ − radius
            assert np.linalg.norm(samples[contact.link_name] - contact.contact_point, axis=1).min() < 4e-3
            assert np.linalg.norm(centre - contact.contact_point) - radius == pytest.approx(contact.distance, abs=1e-7)
            assert np.linalg.norm(contact.body_point - centre) == pytest.approx(radius, abs=1e-7)


def _point_position(model, q, joint_id, local):
    data = model.model.createData()
    pin.framesForwardKinematics(model.model, data, q)
    base = data.oMf[model.model.getFrameId(model.base_frame)]
    return base.actInv(data.oMi[joint_id].act(local))


def test_jacobian_rates_speed_and_reflected_mass_against_finite_differences(model, monitor):
    rng = np.random.default_rng(11)
    for q in _postures(model, 5, seed=5):
        qd = rng.uniform(-0.4, 0.4, 7)
        state = model.state(q, qd)
        centre = state.x + rng.normal(size=3) * 0.3
        c = monitor.evaluate(state, BodyPoints.single(centre, 0.05, "face"))
        position = lambda qq: _point_position(model, qq, c.joint_id, c.local_point)
        assert position(q) == pytest.approx(c.contact_point, abs=1e-12)
        J_fd = np.column_stack([(position(q + H * e) - position(q - H * e)) / (2 * H) for e in np.eye(7)])
        assert c.jacobian == pytest.approx(J_fd, abs=1e-8)
        later = c.joint_id   # columns after the link's joint are zero
        assert np.all(c.jacobian[:, later:] == 0.0)
        # J̇_c and u̇_c along the motion, p_c fixed in the link, the person at rest; J_c at
        # q ± hq̇ from point_jacobian, itself checked against the position's differences here
        J_at = lambda qq: monitor.point_jacobian(qq, c.joint_id, c.local_point)[1]
        assert J_at(q) == pytest.approx(J_fd, abs=1e-8)
        J_rate_fd = (J_at(q + H * qd) - J_at(q - H * qd)) / (2 * H)
        assert c.jacobian_rate == pytest.approx(J_rate_fd, abs=1e-8)
        unit = lambda qq: (centre - position(qq)) / np.linalg.norm(centre - position(qq))
        assert c.direction == pytest.approx(unit(q), abs=1e-12)
        assert c.direction_rate == pytest.approx((unit(q + H * qd) - unit(q - H * qd)) / (2 * H), abs=1e-7)
        point_speed = (position(q + H * qd) - position(q - H * qd)) / (2 * H)
        assert c.approach_speed == pytest.approx(c.direction @ point_speed, abs=1e-9)
        # m_R with Pinocchio's own M⁻¹ (upper triangle mirrored) and the finite-difference J
        data = model.model.createData()
        M_inv = pin.computeMinverse(model.model, data, q)
        M_inv = np.triu(M_inv) + np.triu(M_inv, 1).T
        w = J_fd.T @ c.direction
        assert c.reflected_mass == pytest.approx(1.0 / (w @ M_inv @ w), rel=1e-7)
        region = load_body_model().region("face")
        assert c.permissible_speed == pytest.approx(permissible_speed(region, c.reflected_mass), rel=1e-12)
        assert c.predicted_force == pytest.approx(predicted_force(region, c.reflected_mass, c.approach_speed))
        assert c.speed_ratio == pytest.approx(c.approach_speed / c.permissible_speed)
        assert c.force_limit == region.force_limit


def test_values_follow_the_published_layout(model, monitor, body, q0):
    state = model.state(q0, np.full(7, 0.1))
    c = monitor.evaluate(state, BodyPoints([[0.0, -0.5, 0.6], [0.3, 0.3, 1.5]], [0.05, 0.1],
                                           ("hands_fingers", "skull_forehead")))
    values = dict(zip(CONTACT_NAMES, c.values))
    assert len(c.values) == len(CONTACT_NAMES)
    assert values["distance"] == c.distance and values["contact_link"] == c.link_index
    assert monitor.link_names[c.link_index] == c.link_name
    assert body.names[int(values["body_region"])] == c.region == ("hands_fingers", "skull_forehead")[c.body_index]
    assert [values[f"contact_point_{a}"] for a in "xyz"] == c.contact_point.tolist()
    assert [values[f"body_point_{a}"] for a in "xyz"] == c.body_point.tolist()
    for name in ("reflected_mass", "approach_speed", "permissible_speed", "predicted_force", "force_limit",
                 "speed_ratio"):
        assert values[name] == getattr(c, name)
    assert monitor.link_names == tuple(f"arm_{i}_link" for i in range(1, 8))


def test_moving_the_person_updates_the_spheres(model, body, monitor, q0):
    state = model.state(q0, np.zeros(7))
    a = BodyPoints.single([0.0, -0.5, 0.6], 0.05, "chest")
    b = BodyPoints.single([0.2, 0.4, 0.9], 0.08, "chest")
    first = monitor.evaluate(state, a).values
    monitor.evaluate(state, b)
    again = monitor.evaluate(state, BodyPoints.single([0.0, -0.5, 0.6], 0.05, "chest")).values
    fresh = ContactMonitor(model, body).evaluate(state, b).values
    assert np.array_equal(first, again)
    assert np.array_equal(monitor.evaluate(state, b).values, fresh)


def test_penetration_is_distance_zero_and_counted(model, body, q0):
    monitor = ContactMonitor(model, body)
    state = model.state(q0, np.full(7, 0.2))
    elbow = model.joint_placements(q0)[3]      # the elbow drum's centre (joint 4)
    c = monitor.evaluate(state, BodyPoints.single(elbow + [0.0, 0.0, 0.02], 0.05, "upper_arms_elbows"))
    assert c.penetrating and c.distance == 0.0 and c.signed_distance < 0.0
    assert monitor.penetrations == 1
    assert np.all(np.isfinite(c.values))


def test_a_point_that_cannot_move_toward_the_person_has_infinite_reflected_mass(model, body):
    # q = 0: arm vertical; a person on joint 1's axis above the base touches link 1, which
    # only turns about that axis: it cannot move toward them
    monitor = ContactMonitor(model, body)
    c = monitor.evaluate(model.state(np.zeros(7), np.full(7, 0.3)),
                         BodyPoints.single([0.3, 0.0, 0.05], 0.02, "thighs_knees"))
    assert c.link_name == "arm_1_link"
    assert math.isinf(c.reflected_mass) and c.approach_speed == pytest.approx(0.0, abs=1e-12)
    region = body.region("thighs_knees")
    assert c.permissible_speed == pytest.approx(region.force_limit / math.sqrt(region.mass * region.stiffness))


@pytest.mark.parametrize("points, radii, regions, message", [
    ([[np.nan, 0, 0]], [0.1], ("chest",), "finite"),
    ([[2e3, 0, 0]], [0.1], ("chest",), "within 1000 m"),
    ([[0, 0, 0]], [-0.1], ("chest",), "radii must be finite numbers >= 0"),
    ([[0, 0, 0], [1, 0, 0]], [0.1], ("chest", "face"), "2 points need 2 radii"),
    (np.zeros((0, 3)), [], (), "at least one point"),
    ([["a", 0, 0]], [0.1], ("chest",), "N×3 numbers"),
    ([[0, 0, 0]], [0.1], (3,), "regions must be names"),
])
def test_bad_body_points_are_refused(points, radii, regions, message):
    with pytest.raises(InvalidInput, match=message):
        BodyPoints(points, radii, regions)


def test_unknown_region_and_wrong_arguments(model, monitor, q0):
    state = model.state(q0, np.zeros(7))
    with pytest.raises(InvalidInput, match="unknown body region 'nose'; accepted: skull_forehead"):
        monitor.evaluate(state, BodyPoints.single([0.3, 0, 0.5], 0.1, "nose"))
    with pytest.raises(InvalidInput, match="must be a BodyPoints"):
        monitor.evaluate(state, [[0.3, 0, 0.5]])
    with pytest.raises(InvalidInput, match="with dynamics"):
        monitor.evaluate(model.state(q0, np.zeros(7), dynamics=False), BodyPoints.single([0.3, 0, 0.5], 0.1, "face"))


def test_evaluate_at_a_given_point_equals_the_closest_one_there(model, monitor, q0):
    state = model.state(q0, np.full(7, 0.15))
    person = BodyPoints.single([0.0, -0.5, 0.6], 0.05, "hands_fingers")
    c = monitor.evaluate(state, person)
    same = monitor.evaluate_at(state, c.link_index, c.local_point, person, 0)
    assert same.values == pytest.approx(c.values, abs=1e-9)
    assert same.jacobian_rate == pytest.approx(c.jacobian_rate, abs=1e-12)


def test_pair_contact_reads_a_given_pair_from_the_same_query(model, body, q0):
    monitor = ContactMonitor(model, body)
    state = model.state(q0, np.full(7, 0.1))
    person = BodyPoints([[0.0, -0.5, 0.6], [0.3, 0.3, 1.5]], [0.05, 0.1], ("hands_fingers", "face"))
    closest = monitor.evaluate(state, person)
    same = monitor.pair_contact(state, closest.link_index, closest.body_index)
    assert np.array_equal(same.packed, closest.packed)
    other_link = (closest.link_index + 2) % 7
    other = monitor.pair_contact(state, other_link, closest.body_index)
    # an independent single-pair query: only that link's shape and that sphere
    alone = ContactMonitor(model, body)
    alone._arm_objects = [o for o in alone._arm_objects
                          if model.model.frames[o.parentFrame].name == monitor.link_names[other_link]]
    alone._object_link = [other_link]
    alone._object_joint = [int(alone._arm_objects[0].parentJoint)]
    single = alone.evaluate(state, BodyPoints.single(person.points[closest.body_index],
                                                     person.radii[closest.body_index],
                                                     person.regions[closest.body_index]))
    assert other.link_name == monitor.link_names[other_link] and other.distance >= closest.distance
    assert other.values[[0, 3, 4, 5, 9, 10, 11]] == pytest.approx(single.values[[0, 3, 4, 5, 9, 10, 11]], abs=1e-12)
    with pytest.raises(InvalidInput, match="no collision pair"):
        monitor.pair_contact(state, 0, 5)



def test_next_closest_links_are_the_links_ranked_by_their_pair_distances(model, body, q0):
    """The governor's neighbour rows (session._neighbour_links): the closest pair switches to
    the link next closest, checked against every link's own pair_contact distance."""
    monitor = ContactMonitor(model, body)
    for q in [np.array(q0)] + _postures(model, 4, seed=8):
        state = model.state(q, np.zeros(7))
        person = BodyPoints([[0.0, -0.5, 0.6], [0.3, 0.3, 1.2]], [0.05, 0.1], ("face", "chest"))
        closest = monitor.evaluate(state, person)
        links = monitor.next_closest_links(closest.body_index, closest.link_index, 2)
        distances = {}
        for link in range(len(monitor.link_names)):
            try:
                distances[link] = monitor.pair_contact(state, link, closest.body_index).signed_distance
            except InvalidInput:         # a link without collision pairs
                continue
        ranked = sorted((d, link) for link, d in distances.items() if link != closest.link_index)
        assert links == [link for _, link in ranked[:2]]
        assert all(distances[link] >= closest.signed_distance for link in links)

CONTACT_NUMBERS = """
import json
import numpy as np
from lwa4_posture_control.core.numerics import jit
from lwa4_posture_control.core.safety.body_model import load_body_model
from lwa4_posture_control.core.safety.contact import BodyPoints, ContactMonitor
from lwa4_posture_control.core.offline.experiment import PAPER_Q0
from lwa4_posture_control.core.robot.model import ArmModel
model = ArmModel()
from lwa4_posture_control.core.safety.controlled_contact import ControlledPrediction
monitor = ContactMonitor(model, load_body_model(), ControlledPrediction(400.0, 40.0, 50.0, distance=5.0))
state = model.state(np.array(PAPER_Q0) + 0.1, np.linspace(-0.4, 0.5, model.n))
c = monitor.evaluate(state, BodyPoints([[0.0, -0.5, 0.6], [0.2, 0.3, 1.2]], [0.05, 0.1], ("face", "chest")))
print(json.dumps({"compiled": jit.COMPILED, "numbers": c.packed.tolist() + [c.controlled_factor]}))
"""


def test_the_contact_kernel_as_plain_python_gives_the_compiled_numbers():
    import json
    import subprocess
    import sys
    runs = [json.loads(subprocess.run([sys.executable, "-c", prelude + CONTACT_NUMBERS], capture_output=True,
                                      text=True, check=True, timeout=120).stdout.splitlines()[-1])
            for prelude in ("", "import sys; sys.modules['numba'] = None\n")]
    assert runs[1]["compiled"] is False
    a, b = np.array(runs[0]["numbers"]), np.array(runs[1]["numbers"])
    assert a.shape == b.shape and np.all(np.isfinite(a)) and np.allclose(a, b, rtol=1e-12, atol=1e-12)
    assert a[-1] > 1.0                       # the controller-aware κ evaluated in both
