"""nodes/parameters.py: a schema declared on an rclpy node. Each parameter is declared with the
schema's type, description and read_only (what `ros2 param describe` shows), takes its
overrides with fixed types, and a bad value is the one start-up error. In-process nodes on a
private context; no topic traffic."""

import os
import sys
from pathlib import Path

import pytest

rclpy = pytest.importorskip("rclpy")
from rclpy.parameter import Parameter  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from ros_helpers import domain_id  # noqa: E402

from lwa4_posture_control.nodes.parameters import StartupError, declare  # noqa: E402
from lwa4_posture_control.parameters import node_schema  # noqa: E402
from lwa4_posture_control.parameters.docs import NODES  # noqa: E402

ROS_TYPES = {"bool": Parameter.Type.BOOL, "int": Parameter.Type.INTEGER,
             "double": Parameter.Type.DOUBLE, "string": Parameter.Type.STRING,
             "int_array": Parameter.Type.INTEGER_ARRAY,
             "double_array": Parameter.Type.DOUBLE_ARRAY,
             "string_array": Parameter.Type.STRING_ARRAY}


@pytest.fixture(scope="module")
def context():
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain_id())
    yield ctx
    rclpy.shutdown(context=ctx)


def _node(context, name, overrides=()):
    return rclpy.create_node(name, context=context, start_parameter_services=False,
                             parameter_overrides=[Parameter(k, value=v) for k, v in overrides])


@pytest.mark.parametrize("node_name", NODES)
def test_every_parameter_is_declared_as_its_schema_says(context, node_name):
    schema = node_schema(node_name)
    node = _node(context, node_name)
    try:
        values = declare(node, node_name)
        assert values == schema.defaults()
        for spec in schema.parameters.values():
            (descriptor,) = node.describe_parameters([spec.name])
            assert descriptor.type == ROS_TYPES[spec.type].value, spec.name
            assert descriptor.read_only == spec.read_only, spec.name
            assert descriptor.description == spec.description, spec.name
            assert not descriptor.dynamic_typing, spec.name
    finally:
        node.destroy_node()


def test_overrides_of_the_right_type_are_taken_and_validated(context):
    node = _node(context, "posture_controller",
                 [("kp", 500.0), ("cpu_affinity", [1]), ("trajectory.setpoint", [0.1, 0.2, 0.3])])
    try:
        values = declare(node, "posture_controller")
        assert values["kp"] == 500.0 and values["cpu_affinity"] == [1]
        assert values["trajectory.setpoint"] == [0.1, 0.2, 0.3]
        assert "trajectory.waypoints" not in values            # optional, not given
    finally:
        node.destroy_node()


@pytest.mark.parametrize("name, value, reason, accepted", [
    ("kp", 500, "wrong type", "a finite number > 0 (type double)"),        # int for a double
    ("kp", -1.0, "must be a finite number > 0, got -1.0", "(type double)"),
    ("cpu_affinity", [0, -1], "must hold numbers >= 0", "integer_array"),
    ("speed_governor", "fast", "must be one of off, iso_ts_15066, got 'fast'", "one of off"),
    ("trajectory.amplitudes", [0.1], "has 1 value, expected 3", "3 finite numbers"),
])
def test_a_bad_override_is_one_startup_error_naming_it(context, name, value, reason, accepted):
    node = _node(context, "posture_controller", [(name, value)])
    try:
        with pytest.raises(StartupError) as info:
            declare(node, "posture_controller")
    finally:
        node.destroy_node()
    line = info.value.line("posture_controller")
    assert line.startswith(f"posture_controller: error: parameter {name}: "), line
    assert reason in info.value.reason and accepted in info.value.accepted, line
    assert "\n" not in line


def test_an_override_of_an_unknown_name_is_warned_not_silently_dropped(context, capfd):
    node = _node(context, "posture_controller", [("kpp", 500.0), ("kp", 300.0)])
    try:
        values = declare(node, "posture_controller")
    finally:
        node.destroy_node()
    assert values["kp"] == 300.0 and "kpp" not in values
    err = capfd.readouterr().err
    assert "ignored: kpp: not parameters of posture_controller" in err, err


def test_the_wrong_type_reason_is_the_schemas_own(context):
    node = _node(context, "sim_arm", [("rate", 1000)])
    try:
        with pytest.raises(StartupError) as info:
            declare(node, "sim_arm")
    finally:
        node.destroy_node()
    assert info.value.reason == "wrong type: must be a number of type double (write 1000.0, " \
                                "not 1000), got 1000", info.value.reason
