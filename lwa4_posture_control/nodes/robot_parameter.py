"""The nodes' ``robot`` parameter: which arm (core/robot/description.py; DESIGN.md "Other arms").

``robot`` (string, read-only, default ``lwa4d``) is a packaged robot's name or a robot
description file; ``robot_description_file`` (default "") still replaces its model file (a
URDF with the same frames and joints). A bad value stops the node with one line and exit 2
(``StartupError``). The joints, q0, scene and gains of a robot reach the nodes as their own
parameters (``RobotDescription.node_parameters``: ``lwa4 demo`` and the launch file pass them).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from ..core.robot.description import DEFAULT_ROBOT, RobotDescription, load_robot, robot_names
from ..errors import Lwa4Error, ModelError
from .parameters import StartupError

def accepted_robots() -> str:
    return f"{', '.join(robot_names())} or a robot description file (.yaml)"


def load_description(params: dict) -> RobotDescription:
    """The robot of ``params`` (``robot``, ``robot_description_file``), validated."""
    try:
        robot = load_robot(str(params["robot"]) or DEFAULT_ROBOT, check=False)
    except Lwa4Error as exc:
        raise StartupError("robot", " ".join(str(exc).split()), accepted_robots()) from None
    urdf = str(params.get("robot_description_file") or "")
    if urdf:
        if not Path(urdf).is_file():
            raise StartupError("robot_description_file", f"no such file: {urdf}",
                               "a readable URDF file, or \"\" for the robot's own model")
        robot = replace(robot, model_file=Path(urdf).resolve(), package_dirs=())
    return robot


def load_arm(params: dict):
    """(description, ``ArmModel``) of ``params``; ``StartupError`` naming the parameter.

    A ``robot_description_file`` of a robot without locked joints is taken as it is, with the
    robot's frames and collision links (its joints are then checked against the ``joints``
    parameter, as before robots were named); with locked joints it must fit the description."""
    robot = load_description(params)
    try:
        if params.get("robot_description_file") and not robot.locked_joints:
            from ..core.robot.model import ArmModel
            return robot, ArmModel(robot.model_file, robot.base_frame, robot.tip_frame,
                                   collision_links=robot.collision_links, name=robot.name,
                                   convex_meshes=robot.convex_meshes)
        return robot, robot.build_model()
    except (ModelError, Lwa4Error) as exc:
        if params.get("robot_description_file"):
            raise StartupError("robot_description_file", " ".join(str(exc).split()),
                               "a URDF of the arm, or \"\" for the robot's own model") from None
        raise StartupError("robot", " ".join(str(exc).split()), accepted_robots()) from None
