"""posture_controller's parameters: its schema declared on the node (``nodes.parameters``;
config/posture_controller.parameters.yaml), the start-up checks that need the robot model,
and the runtime changes (``ros2 param set``) of the schema's ``read_only: false`` parameters.

A runtime change is validated by the core exactly as at start-up
(``ControllerConfig.from_parameters``); an invalid value is refused with a reason and nothing
changes. Types are fixed (rclpy refuses an integer for a double before the callback).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from rcl_interfaces.msg import SetParametersResult

from ..core.control.config import ControllerConfig
from ..core.control.objectives import make_objective
from ..core.robot.model import ArmModel
from ..errors import InvalidInput
from ..parameters import node_schema
from . import robot_parameter
from .parameters import StartupError, declare, startup_error_from

NODE_NAME = "posture_controller"
#: what the checks beyond the schema accept (those that need the body model or the trajectory)
ACCEPTED = {
    "default_direction": "3 finite numbers, not all 0",
    "trajectory": "trajectory.type closed_curve (amplitudes, duration), setpoint (setpoint) or "
                  "waypoints (waypoints, waypoint_times)",
    "body_point_radii": "one number >= 0 (m) per body_point_regions entry",
    "body_model_file": "empty (the package's config/body_model.yaml) or a readable body model "
                       "YAML file (regions with name, max_force, transient_factor, stiffness, mass)",
}


def runtime_parameters() -> tuple:
    """The parameters ``ros2 param set`` may change (``read_only: false`` in the schema)."""
    return node_schema(NODE_NAME).runtime


@dataclass(frozen=True)
class Startup:
    """What the node starts from: the parameter values, the config and model they give."""

    params: dict
    config: ControllerConfig
    model: ArmModel
    joints: list                 # the command order
    gate: tuple                  # (readers of the commands, of each diagnostics topic)
    auxiliary_period_ns: int     # 0: every cycle


def read_startup(node) -> Startup:
    """Declare the schema on ``node`` and check everything that can be checked before the
    first state (``StartupError``: the one start-up error line). The arm is the ``robot``
    parameter's (nodes/robot_parameter.py)."""
    params = declare(node, NODE_NAME)
    config = startup_config(params)
    robot, model = robot_parameter.load_arm(params)
    joints = params["joints"]
    if [j for j in joints if j not in model.joint_names] or len(joints) != model.n:
        raise StartupError("joints", f"{joints!r} is not an ordering of the model's joints",
                           ", ".join(model.joint_names) + " (each once)")
    try:  # the trajectory settings now, not at the first joint state
        config.make_trajectory(model.tip_position(np.zeros(model.n)))
    except InvalidInput as exc:
        raise startup_error_from(exc, parameter="trajectory",
                                 accepted=ACCEPTED["trajectory"]) from None
    rate = params["auxiliary_rate"]
    return Startup(params, config, model, joints,
                   (params["wait_for_command_subscribers"],
                    params["wait_for_diagnostics_subscribers"]),
                   round(1e9 / rate) if rate > 0 else 0)


def startup_config(params: dict) -> ControllerConfig:
    """``ControllerConfig.from_parameters`` with its refusal as a ``StartupError``."""
    try:
        return ControllerConfig.from_parameters(params)
    except InvalidInput as exc:
        error = startup_error_from(exc)
        raise startup_error_from(exc, accepted=error.accepted
                                 or ACCEPTED.get(error.parameter, "")) from None


def on_set_parameters(node, parameters) -> SetParametersResult:
    """The node's set-parameters callback: validate the changes with the start-up values as
    the core does at start-up, then apply them to the running controller and session."""
    runtime = runtime_parameters()
    changes = {}
    for param in parameters:
        if param.name not in runtime:
            # read-only ones are refused by rclpy before this callback; this covers the rest
            return SetParametersResult(
                successful=False, reason=f"{param.name} cannot be changed at runtime; runtime "
                                         f"parameters: {', '.join(runtime)}")
        value = param.value
        changes[param.name] = list(value) if not isinstance(value, (str, float, int)) else value
    try:   # the same validation as at start-up (objective, gains, limits, direction, governor)
        config = ControllerConfig.from_parameters({**node._params, **changes})
    except InvalidInput as exc:
        return SetParametersResult(successful=False, reason=" ".join(str(exc).split()))
    if config.objective != node.config.objective:
        node.controller.objective = make_objective(config.objective)
    node.controller.set_gains(config.gains)
    node.controller.compensation = config.compensation
    node.controller.limits = config.limits      # LimitSettings, validated above
    node.session.direction.set_default_direction(config.default_direction)
    node.config = node.session.config = config
    node._params.update(changes)
    node.get_logger().info("parameters changed: " + ", ".join(
        f"{name}={value}" for name, value in changes.items()))
    return SetParametersResult(successful=True)
