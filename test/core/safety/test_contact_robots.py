"""The contact monitor on every packaged arm (config/robots/*.yaml): the closest pair lies on
that arm's collision geometry, and m_R = 1/(u_cᵀ J_c M⁻¹ J_cᵀ u_c) agrees with an independent
computation on the WHOLE URDF (grippers as joints, set to their locked values): M from
pin.crba there, its arm block inverted with numpy, J_c by central differences of the
contact point's position."""

import numpy as np
import pinocchio as pin
import pytest

from lwa4_posture_control.core.robot.description import load_robot, package_share
from lwa4_posture_control.core.safety.body_model import load_body_model
from lwa4_posture_control.core.safety.contact import BodyPoints, ContactMonitor

H = 1e-6


def _robot(name):
    if name != "lwa4d" and package_share("example-robot-data") is None:
        pytest.skip("example-robot-data is not installed (pip install .[robots])")
    return load_robot(name)


class WholeUrdf:
    """The model file as Pinocchio reads it, nothing locked or reduced: the reference."""

    def __init__(self, robot):
        self.robot = robot
        self.model = pin.buildModelFromUrdf(str(robot.model_file))
        self.data = self.model.createData()
        self.arm_q = [self.model.joints[self.model.getJointId(j)].idx_q for j in robot.joints]

    def configuration(self, q):
        q_full = pin.neutral(self.model)
        q_full[self.arm_q] = q
        for joint, value in self.robot.locked_joints.items():
            q_full[self.model.joints[self.model.getJointId(joint)].idx_q] = value
        return q_full

    def point(self, q, link: str, local_in_link):
        """A point fixed in ``link`` (coordinates in the link frame) in the base frame [m]."""
        pin.framesForwardKinematics(self.model, self.data, self.configuration(q))
        base = self.data.oMf[self.model.getFrameId(self.robot.base_frame)]
        return base.actInv(self.data.oMf[self.model.getFrameId(link)].act(local_in_link))

    def arm_inertia(self, q):
        M = pin.crba(self.model, self.data, self.configuration(q))
        M = np.triu(M) + np.triu(M, 1).T
        return M[np.ix_(self.arm_q, self.arm_q)]


@pytest.mark.parametrize("name", ["lwa4d", "panda", "ur5"])
def test_reflected_mass_agrees_with_the_whole_urdf(name):
    robot = _robot(name)
    model = robot.build_model()
    monitor = ContactMonitor(model, load_body_model())
    reference = WholeUrdf(robot)
    rng = np.random.default_rng(7)
    lower, upper = model.limits.lower, model.limits.upper
    checked = set()
    for _ in range(6):
        q = np.clip(np.array(robot.q0) + rng.uniform(-0.4, 0.4, model.n), lower, upper)
        state = model.state(q, np.zeros(model.n))
        centre = state.x + rng.normal(size=3) * 0.25
        contact = monitor.evaluate(state, BodyPoints.single(centre, 0.05, "hands_fingers"))
        link = contact.link_name
        checked.add(link)
        # the contact point in its link's frame, then moved with the whole URDF's kinematics
        data = model.model.createData()
        pin.framesForwardKinematics(model.model, data, q)
        base = data.oMf[model.model.getFrameId(robot.base_frame)]
        link_placement = base.actInv(data.oMf[model.model.getFrameId(link)])
        local = link_placement.actInv(contact.contact_point)
        assert reference.point(q, link, local) == pytest.approx(contact.contact_point, abs=1e-12)
        J = np.column_stack([(reference.point(q + H * e, link, local)
                              - reference.point(q - H * e, link, local)) / (2 * H)
                             for e in np.eye(model.n)])
        w = J.T @ contact.direction
        m_R = 1.0 / (w @ np.linalg.inv(reference.arm_inertia(q)) @ w)
        assert contact.reflected_mass == pytest.approx(m_R, rel=1e-6)
        assert np.isfinite(contact.distance) and contact.distance >= 0.0
    assert checked   # the closest pairs named links of this arm
    assert checked <= set(monitor.link_names)


def test_the_panda_monitor_uses_its_primitives_and_its_locked_hand():
    robot = _robot("panda")
    monitor = ContactMonitor(robot.build_model(), load_body_model())
    assert {"panda_hand", "panda_leftfinger", "panda_rightfinger", "panda_link7"} <= set(
        monitor.link_names)
    assert "panda_link0" not in monitor.link_names     # fixed to the world: cannot approach
    # the hand's fingers moved with joint 7 (locked into its body): same joint as the flange
    model = monitor.model.model
    assert {monitor._object_joint[i] for i, link in enumerate(monitor._object_link)
            if monitor.link_names[link] in ("panda_leftfinger", "panda_hand")} == {
        model.getJointId("panda_joint7")}


def test_convex_hulls_are_never_farther_than_the_meshes():
    """ur5 (collision_meshes: convex_hull): the distance to a link's hull is at most the
    distance to its mesh (the hull encloses it), at postures and people drawn at random."""
    from dataclasses import replace
    robot = _robot("ur5")
    assert robot.convex_meshes
    hulls = ContactMonitor(robot.build_model(), load_body_model())
    meshes_model = replace(robot, convex_meshes=False).build_model()
    meshes = ContactMonitor(meshes_model, load_body_model())
    rng = np.random.default_rng(3)
    for _ in range(8):
        q = np.array(robot.q0) + rng.uniform(-0.5, 0.5, 6)
        state = meshes_model.state(q, np.zeros(6))
        person = BodyPoints(state.x + rng.normal(size=(3, 3)) * 0.3, [0.05] * 3, ["face"] * 3)
        hull, mesh = hulls.evaluate(state, person), meshes.evaluate(state, person)
        assert hull.distance <= mesh.distance + 1e-9
        assert mesh.distance - hull.distance < 0.03     # a hull close to its mesh
