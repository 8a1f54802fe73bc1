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


@pytest.mark.parametrize("params, match", [
    ({"kp": 500}, r"parameter kp must be a number of type double \(write 500.0, not 500\)"),
    ({"default_direction": [1, 0, 0]}, "parameter default_direction must be a list of finite numbers"),
    ({"wait_for_command_subscribers": 1.0}, "parameter wait_for_command_subscribers must be an integer"),
    ({"trajectory.amplitudes": [0.1, 0.1]}, "parameter trajectory.amplitudes has 2 values, expected 3"),
])
def test_offline_parameters_follow_the_nodes_typing_rule(params, match):
    """A --params file is checked as the node's declared parameters are: fixed types."""
    with pytest.raises(InvalidInput, match=match):
        ControllerConfig.from_parameters(params)


def test_the_defaults_are_the_schemas():
    from lwa4_posture_control.parameters import node_schema
    schema = node_schema("posture_controller")
    assert default_controller_parameters() == schema.defaults()
    cfg = ControllerConfig.from_parameters({})
    assert (cfg.gains.kp, cfg.gains.kv, cfg.gains.kn, cfg.gains.k) == tuple(
        schema[n].default for n in ("kp", "kv", "kn", "k"))
    assert list(cfg.default_direction) == schema["default_direction"].default
    assert cfg.trajectory == {"type": "closed_curve", "amplitudes": [0.08, 0.08, -0.04],
                              "duration": 20.0}
