"""core.link_frames against an independent reading of the URDF: each joint's transform is its
<origin> (xyz, rpy) times the rotation about <axis> by q (Rodrigues), written here from the XML
with numpy; the chain composed from base to flange is the controller model's tip position;
names are matched by name, not index; bad input is refused."""

import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from lwa4_posture_control import resources
from lwa4_posture_control.core.robot.link_frames import LinkFrames
from lwa4_posture_control.core.robot.model import ArmModel
from lwa4_posture_control.errors import InvalidInput, ModelError

RNG = np.random.default_rng(11)


def _rpy(r, p, y):
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def _axis_angle(axis, angle):
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def _quaternion_matrix(x, y, z, w):
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _urdf_joints():
    """{child link: (parent, joint name, type, xyz, R_origin, axis)} read from the URDF XML."""
    root = ET.parse(resources.urdf_path()).getroot()
    joints = {}
    for joint in root.findall("joint"):
        origin = joint.find("origin")
        xyz = [float(v) for v in origin.get("xyz", "0 0 0").split()] if origin is not None else [0] * 3
        rpy = [float(v) for v in origin.get("rpy", "0 0 0").split()] if origin is not None else [0] * 3
        axis = joint.find("axis")
        joints[joint.find("child").get("link")] = (
            joint.find("parent").get("link"), joint.get("name"), joint.get("type"),
            np.array(xyz), _rpy(*rpy),
            np.array([float(v) for v in axis.get("xyz").split()]) if axis is not None else None)
    return joints


@pytest.fixture(scope="module")
def frames():
    return LinkFrames.from_urdf()


def test_every_urdf_joint_gives_its_origin_times_its_axis_rotation(frames):
    joints = _urdf_joints()
    q = RNG.uniform(-2.0, 2.0, len(frames.joint_names))
    result = frames.transforms(q)
    assert {t.child for t in result} == set(joints)       # every joint, fixed ones too
    for t in result:
        parent, name, kind, xyz, R_origin, axis = joints[t.child]
        assert t.parent == parent
        R = R_origin @ (_axis_angle(axis, q[frames.joint_names.index(name)])
                        if kind == "revolute" else np.eye(3))
        np.testing.assert_allclose(t.translation, xyz, atol=1e-12)
        assert abs(np.linalg.norm(t.rotation) - 1.0) < 1e-12
        np.testing.assert_allclose(_quaternion_matrix(*t.rotation), R, atol=1e-12)


def test_chain_from_base_to_flange_is_the_controller_models_tip(frames):
    model = ArmModel()
    assert frames.joint_names == model.joint_names
    for _ in range(5):
        q = RNG.uniform(-2.0, 2.0, model.n)
        by_child = {t.child: t for t in frames.transforms(q)}
        link, R, p = "arm_ee_link", np.eye(3), np.zeros(3)
        while link != "arm_base_link":          # compose child-to-parent up to the base
            t = by_child[link]
            Rt = _quaternion_matrix(*t.rotation)
            R, p = Rt @ R, Rt @ p + t.translation
            link = t.parent
        np.testing.assert_allclose(p, model.tip_position(q), atol=1e-12)


def test_parents_come_before_children(frames):
    seen = {"arm_podest_link"}
    for t in frames.transforms(np.zeros(len(frames.joint_names))):
        assert t.parent in seen, f"{t.child} before its parent {t.parent}"
        seen.add(t.child)


def test_positions_by_name_not_index(frames):
    names = list(reversed(frames.joint_names)) + ["gripper_joint"]
    values = list(range(len(names)))
    q = frames.positions(names, values)
    for name, value in zip(names, values):
        if name in frames.joint_names:
            assert q[frames.joint_names.index(name)] == value
    assert frames.positions(names[1:], values[1:]) is None                      # arm_7 missing
    assert frames.positions(frames.joint_names[1:], [0.0] * 6) is None          # one missing
    assert frames.positions(frames.joint_names, [0.0] * 6 + [math.nan]) is None  # not finite
    assert frames.positions(frames.joint_names, [0.0] * 6) is None              # lengths differ


def test_bad_input_is_refused(frames, tmp_path):
    with pytest.raises(InvalidInput):
        frames.transforms(np.zeros(6))
    with pytest.raises(InvalidInput):
        frames.transforms([math.nan] * 7)
    with pytest.raises(ModelError):
        LinkFrames.from_urdf(tmp_path / "missing.urdf")
    with pytest.raises(ModelError):
        LinkFrames.from_urdf_text("<robot name='x'><link name='a'/><joint/></robot")


def test_from_text_equals_from_file(frames):
    other = LinkFrames.from_urdf_text(resources.urdf_path().read_text())
    q = RNG.uniform(-1.0, 1.0, 7)
    for a, b in zip(frames.transforms(q), other.transforms(q)):
        assert (a.parent, a.child) == (b.parent, b.child)
        np.testing.assert_array_equal(a.translation, b.translation)
        np.testing.assert_array_equal(a.rotation, b.rotation)
