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
from .common import StartupError, text

def accepted_robots() -> str:
    return f"{', '.join(robot_names())} or a robot description file (.yaml)"


def load_description(params: dict) -> RobotDescription:
    """The robot of ``params`` (``robot``, ``robot_description_file``), validated."""
    try:
        robot = load_robot(text(params, "robot") or DEFAULT_ROBOT, check=False)
    except Lwa4Error as exc:
        raise StartupError("robot", " ".join(str(exc).split()), accepted_robots()) from None
    urdf = text(params, "robot_description_file") if "robot_description_file" in params else ""
    if urdf:
        if not Path(urdf).is_file():
            raise StartupError("robot_description_file", f"no such file: {urdf}",
                               "a readable URDF file, or \"\" for the robot's own model")
        robot = replace(robot, model_file=Path(urdf).resolve(), package_dirs=())
    return robot


def load_arm(params: dict):
    """(description, ``ArmModel``) of ``params``; ``StartupError`` naming the parameter."""
    robot = load_description(params)
    try:
        return robot, robot.build_model()
    except (ModelError, Lwa4Error) as exc:
        parameter = "robot_description_file" if params.get("robot_description_file") else "robot"
        raise StartupError(parameter, " ".join(str(exc).split()), accepted_robots()) from None
