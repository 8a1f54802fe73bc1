"""ControllerConfig: packaged defaults and validation of every parameter."""

import pytest

from lwa4_posture_control.core.control.config import (ControllerConfig,
                                                      default_controller_parameters, flatten,
                                                      load_ros_parameters)
from lwa4_posture_control.errors import InvalidInput, UnknownObjective


def test_packaged_defaults_parse():
    params = default_controller_parameters()
    assert params["objective"] == "minimize_force" and "trajectory.type" in params
    cfg = ControllerConfig.from_parameters({})
    assert cfg.objective == "minimize_force" and cfg.compensation == "full"
    assert cfg.trajectory["type"] == "closed_curve"


@pytest.mark.parametrize("params, match", [
    ({"objective": "fast"}, "accepted"),
    ({"compensation": "none"}, "compensation"),
    ({"kp": -1.0}, "kp"),
    ({"kv": "abc"}, "kv"),
    ({"k": float("nan")}, "parameter k "),
    ({"default_direction": [0.0, 0.0, 0.0]}, "default_direction"),
    ({"human_timeout": 0.0}, "human_timeout"),
])
def test_invalid_parameters_name_the_parameter(params, match):
    with pytest.raises((InvalidInput, UnknownObjective), match=match):
        ControllerConfig.from_parameters(params)


def test_unknown_trajectory_parameter(model):
    cfg = ControllerConfig.from_parameters({"trajectory.radius": 1.0})
    with pytest.raises(InvalidInput, match="radius"):
        cfg.make_trajectory([0, 0, 0.5])


def test_load_ros_parameters(tmp_path):
    path = tmp_path / "p.yaml"
    path.write_text("posture_controller:\n  ros__parameters:\n    kp: 10.0\n    trajectory:\n      type: setpoint\n")
    assert load_ros_parameters(path, "posture_controller") == {"kp": 10.0, "trajectory.type": "setpoint"}
    with pytest.raises(InvalidInput, match="ros__parameters"):
        load_ros_parameters(path, "sim_arm")
    assert flatten({"a": {"b": {"c": 1}}}) == {"a.b.c": 1}
