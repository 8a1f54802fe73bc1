"""The placements of the arm's links for a viewer: what robot_state_publisher puts on /tf (ROS-free).

For every joint of the URDF (revolute or fixed) the placement of its child link's frame in its
parent link's frame at joint positions q [rad]:

    ᵖT_c(q) = (⁰T_p(q))⁻¹ · ⁰T_c(q)        (Pinocchio's forward kinematics, ``oMf``)

which is the URDF's ``<origin>`` followed by the rotation about ``<axis>`` by q_j for a revolute
joint (the test checks exactly that against the URDF text). Translation in m, rotation as a unit
quaternion (x, y, z, w). A viewer that knows the URDF (Foxglove's URDF layer, RViz's
RobotModel) draws every link from these transforms; nothing here is used by the controller.

``LinkFrames.from_urdf(path)`` / ``LinkFrames.from_urdf_text(xml)`` load the model;
``positions(names, values)`` picks q out of a joint state by joint NAME (None if a joint is
missing or a value is not finite); ``transforms(q)`` gives one ``LinkTransform`` per joint,
parents before children. Joints a robot description locks (a gripper's fingers; ``locked``,
or read from a /robot_description that carries its description) hold their locked value
and need not be in the joint state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from ... import resources
from ...errors import InvalidInput, ModelError


@dataclass(frozen=True)
class LinkTransform:
    """The child link's frame in the parent link's frame: translation [m], rotation (x, y, z, w)."""

    parent: str
    child: str
    translation: np.ndarray
    rotation: np.ndarray


class LinkFrames:
    """Forward kinematics of a URDF's link tree (every 1-DoF joint and every fixed joint).

    Args:
        model: a Pinocchio model built from a URDF (``from_urdf`` / ``from_urdf_text``).
    """

    def __init__(self, model: pin.Model, locked: dict | None = None):
        self.model = model
        self.locked = dict(locked or {})
        self.data = model.createData()
        self.joint_names = [model.names[j] for j in range(1, model.njoints)]
        for j in range(1, model.njoints):
            if model.joints[j].nq != 1:
                raise ModelError(f"joint {model.names[j]!r} has {model.joints[j].nq} coordinates; "
                                 "only 1-DoF and fixed joints are supported")
        self._index = {name: i for i, name in enumerate(self.joint_names)}
        # (parent body frame, child body frame): a body's parent frame is the joint (or fixed
        # joint) that created it, whose own parent frame is the parent link's body frame.
        body = pin.FrameType.BODY
        self.edges: list[tuple[int, int]] = []
        for child, frame in enumerate(model.frames):
            if frame.type != body or frame.parentFrame == 0:
                continue
            parent = model.frames[frame.parentFrame].parentFrame
            if model.frames[parent].type == body:
                self.edges.append((parent, child))
        self.link_names = [model.frames[c].name for _, c in self.edges]

    @classmethod
    def from_urdf(cls, path: str | Path | None = None, locked: dict | None = None) -> "LinkFrames":
        """From a URDF file (default: the package's ``urdf/lwa4d.urdf``); ``ModelError`` if it
        is missing or not a URDF. ``locked``: {joint: value} held fixed."""
        path = Path(path) if path is not None else resources.urdf_path()
        if not path.is_file():
            raise ModelError(f"URDF file not found: {path}")
        frames = cls.from_urdf_text(path.read_text(errors="replace"), str(path))
        return frames if locked is None else cls(frames.model, locked)

    @classmethod
    def from_urdf_text(cls, xml: str, source: str = "robot_description") -> "LinkFrames":
        """From URDF text (e.g. a /robot_description message); ``ModelError`` if it is not one."""
        try:
            model = pin.buildModelFromXML(xml)
        except Exception as exc:  # Pinocchio raises plain RuntimeError/ValueError
            raise ModelError(f"cannot load the URDF of {source}: {' '.join(str(exc).split())}") \
                from None
        from .description import from_urdf
        robot = from_urdf(xml)
        return cls(model, None if robot is None else robot.locked_joints)

    def positions(self, names, values) -> np.ndarray | None:
        """q [rad] in ``joint_names`` order picked from a joint state's ``names``/``values`` by
        name (extra joints ignored); None if a joint is missing, the arrays' lengths differ or a
        value is not finite."""
        if len(names) != len(values):
            return None
        q = np.full(len(self.joint_names), math.nan)
        for name, value in self.locked.items():
            if name in self._index:
                q[self._index[name]] = value
        for name, value in zip(names, values):
            i = self._index.get(name)
            if i is not None:
                q[i] = value
        return q if np.all(np.isfinite(q)) else None

    def transforms(self, q) -> list[LinkTransform]:
        """One ``LinkTransform`` per joint of the URDF at joint positions q [rad] (parents first)."""
        q = np.asarray(q, dtype=float)
        if q.shape != (len(self.joint_names),) or not np.all(np.isfinite(q)):
            raise InvalidInput(f"q must be {len(self.joint_names)} finite joint positions, got "
                               f"shape {q.shape}")
        pin.framesForwardKinematics(self.model, self.data, q)
        placements, frames = self.data.oMf, self.model.frames
        result = []
        for parent, child in self.edges:
            relative = placements[parent].actInv(placements[child])
            result.append(LinkTransform(frames[parent].name, frames[child].name,
                                        relative.translation.copy(),
                                        pin.Quaternion(relative.rotation).coeffs().copy()))
        return result
