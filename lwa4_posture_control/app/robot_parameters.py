"""The node parameters of a robot for ``lwa4 demo`` (and ``--live``): one ROS 2 parameter file.

``write_parameter_file(robot, path)`` writes ``RobotDescription.node_parameters`` of every node
that takes some (sim_arm: robot, joints, initial_positions; posture_controller: robot, joints,
default direction, path, gains; human_publisher: its frame and walk; foxglove_server: robot)
as ``<node>: ros__parameters:`` sections, nested keys as ROS 2 nests them. The demo passes it
after each node's package config and before its own ``-p`` settings, so ``--set`` still wins.
The default robot (``lwa4d``) needs none: its values are the package configs' own.

``foxglove_layout(robot, out)``: the live view's layout (``config/foxglove_layout.json``) with
its frames (the 3D panel's followed frame and grid) in the robot's base frame.
"""

from __future__ import annotations

from pathlib import Path

import yaml

from .. import resources
from ..core.robot.description import DEFAULT_ROBOT, RobotDescription

LAYOUT_FILE = "foxglove_layout.json"
LAYOUT_FRAME = "arm_base_link"     # the frame the packaged layout is written in (the LWA4D's)

NODES_WITH_ROBOT_PARAMETERS = ("sim_arm", "posture_controller", "human_publisher",
                               "foxglove_server")


def _nested(flat: dict) -> dict:
    """{'trajectory.amplitudes': v} -> {'trajectory': {'amplitudes': v}}."""
    tree: dict = {}
    for name, value in flat.items():
        *parents, leaf = name.split(".")
        node = tree
        for parent in parents:
            node = node.setdefault(parent, {})
        node[leaf] = value
    return tree


def write_parameter_file(robot: RobotDescription, path: Path) -> Path:
    doc = {node: {"ros__parameters": _nested(robot.node_parameters(node))}
           for node in NODES_WITH_ROBOT_PARAMETERS}
    path.write_text(f"# node parameters of the robot {robot.name} ({robot.source})\n"
                    + yaml.safe_dump(doc, sort_keys=False))
    return path


def parameter_files(robot: RobotDescription | None, out: Path) -> tuple:
    """() for the default robot, else (the robot's parameter file under ``out``,)."""
    if robot is None or robot.argument == DEFAULT_ROBOT:
        return ()
    return (write_parameter_file(robot, out / f"robot_{robot.name}.parameters.yaml"),)


def foxglove_layout(robot: RobotDescription | None, out: Path) -> Path:
    """The packaged layout for the default robot, else a copy in ``out`` in its base frame."""
    packaged = resources.config_path(LAYOUT_FILE)
    if robot is None or robot.base_frame == LAYOUT_FRAME:
        return packaged
    text = packaged.read_text().replace(f'"{LAYOUT_FRAME}"', f'"{robot.base_frame}"')
    text = text.replace(f"({LAYOUT_FRAME})", f"({robot.base_frame})")
    path = out / f"foxglove_layout_{robot.name}.json"
    path.write_text(text)
    return path
