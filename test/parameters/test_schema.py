"""The parameter schemas (config/<node>.parameters.yaml): format, typing rule, validators,
and agreement with the code that uses the values. ROS-free."""

import math

import pytest
import yaml

from lwa4_posture_control import resources
from lwa4_posture_control.parameters import ParameterError, node_schema, parse_schema
from lwa4_posture_control.parameters.docs import NODES

# generate_parameter_library's leaf keys, types and built-in validators (its README)
GPL_KEYS = {"type", "default_value", "description", "read_only", "validation",
            "additional_constraints"}
GPL_TYPES = {"bool", "int", "double", "string", "bool_array", "int_array", "double_array",
             "string_array"}
GPL_VALIDATORS = {"bounds<>", "lt<>", "gt<>", "lt_eq<>", "gt_eq<>", "one_of<>", "fixed_size<>",
                  "size_gt<>", "size_lt<>", "not_empty<>", "unique<>", "subset_of<>",
                  "element_bounds<>", "lower_element_bounds<>", "upper_element_bounds<>"}


def _raw_leaves(node):
    """{dotted name: leaf mapping} straight from the YAML file (not through the parser)."""
    doc = yaml.safe_load(resources.config_path(f"{node}.parameters.yaml").read_text())
    assert list(doc) == [node]
    leaves = {}

    def walk(tree, prefix):
        for key, value in tree.items():
            if isinstance(value.get("type"), str):
                leaves[prefix + key] = value
            else:
                walk(value, prefix + key + ".")
    walk(doc[node], "")
    return leaves


@pytest.mark.parametrize("node", NODES)
def test_each_schema_uses_only_the_library_format(node):
    leaves = _raw_leaves(node)
    assert leaves and list(leaves) == list(node_schema(node).parameters)
    for name, leaf in leaves.items():
        assert set(leaf) <= GPL_KEYS, name
        assert leaf["type"] in GPL_TYPES, name
        assert set(leaf.get("validation") or {}) <= GPL_VALIDATORS, name
        assert leaf.get("description"), f"{name} has no description"
        assert "read_only" in leaf, f"{name}: read_only must be explicit"


def _expected_ok(leaf, value) -> bool:
    """Whether ``value`` passes the leaf's numeric validators, computed from the YAML text."""
    rules = {k.removesuffix("<>"): (v if isinstance(v, list) else [v])
             for k, v in (leaf.get("validation") or {}).items()}
    values = value if isinstance(value, list) else [value]
    checks = {"gt": lambda x, a: x > a, "gt_eq": lambda x, a: x >= a,
              "lt": lambda x, a: x < a, "lt_eq": lambda x, a: x <= a,
              "lower_element_bounds": lambda x, a: x >= a,
              "upper_element_bounds": lambda x, a: x <= a}
    for name, args in rules.items():
        if name in ("bounds", "element_bounds"):
            if not all(args[0] <= x <= args[1] for x in values):
                return False
        elif name in checks and not all(checks[name](x, args[0]) for x in values):
            return False
    return True


NUMERIC_PROBES = (-1e6, -100, -1.5, -1, -0.5, 0, 1e-9, 0.5, 1, 1.5, 50, 99, 100, 65535, 65536, 1e6)


@pytest.mark.parametrize("node", NODES)
def test_numeric_validators_agree_with_the_yaml_bounds(node):
    schema = node_schema(node)
    checked = 0
    for name, leaf in _raw_leaves(node).items():
        spec = schema[name]
        if spec.type not in ("int", "double", "int_array", "double_array"):
            continue
        cast = int if spec.type.startswith("int") else float
        for probe in NUMERIC_PROBES:
            if cast is int and probe != int(probe):
                continue
            value = cast(probe)
            if spec.type.endswith("_array"):
                size = spec.rules.get("fixed_size", (len(spec.default or [0]),))[0]
                value = [value] * size
            expected = _expected_ok(leaf, value)
            try:
                spec.check(value)
                accepted = True
            except ParameterError as exc:
                accepted = False
                assert exc.parameter == name and str(exc).startswith(f"parameter {name} ")
            assert accepted == expected, (name, value)
            checked += 1
    assert checked


@pytest.mark.parametrize("node", NODES)
def test_the_typing_rule_is_fixed_types(node):
    wrong = {"bool": [1, "true", 1.0], "int": [1.0, True, "1"], "double": [1, True, "1.0"],
             "string": [1, True, ["a"]], "double_array": [[1, 2], 1.0, ["a"]],
             "int_array": [[1.0], 1, [True]], "string_array": [["a", 1], "a"],
             "bool_array": [[1]]}
    for spec in node_schema(node).parameters.values():
        for value in wrong[spec.type]:
            with pytest.raises(ParameterError, match=f"parameter {spec.name} must ") as info:
                spec.check(value)
            assert f"(type {spec.ros_type})" in info.value.accepted
        if spec.type == "double":
            with pytest.raises(ParameterError, match=r"write 3\.0, not 3"):
                spec.check(3)
            for bad in (math.nan, math.inf):
                with pytest.raises(ParameterError, match="finite"):
                    spec.check(bad)


def test_one_of_lists_are_the_codes_registries():
    from lwa4_posture_control.core.control.config import OBJECTIVE_POINTS
    from lwa4_posture_control.core.control.controller import COMPENSATIONS
    from lwa4_posture_control.core.control.objectives import OBJECTIVES
    from lwa4_posture_control.core.control.trajectory import TRAJECTORY_TYPES
    from lwa4_posture_control.core.safety.governor import GOVERNORS
    controller = node_schema("posture_controller")
    for name, registry in (("objective", OBJECTIVES), ("compensation", COMPENSATIONS),
                           ("objective_point", OBJECTIVE_POINTS), ("speed_governor", GOVERNORS),
                           ("trajectory.type", TRAJECTORY_TYPES)):
        assert controller[name].rules["one_of"][0] == list(registry), name


def test_defaults_agree_with_the_code_they_stand_for():
    from lwa4_posture_control.core.offline.experiment import PAPER_Q0
    from lwa4_posture_control.core.robot.model import ArmModel
    from lwa4_posture_control.interface import ROSOUT_TOPIC, SYSTEM_TOPICS
    assert node_schema("sim_arm")["initial_positions"].default == list(PAPER_Q0)
    assert node_schema("recorder")["topics"].default == list(SYSTEM_TOPICS)
    assert node_schema("foxglove_server")["topics"].default == [
        t for t in SYSTEM_TOPICS if t != ROSOUT_TOPIC]
    model = ArmModel()
    for node in ("sim_arm", "posture_controller"):
        assert node_schema(node)["joints"].default == list(model.joint_names)
    # human_publisher approaches "the tip at the rest posture q0" (to the mm it is written in)
    tip = model.tip_position(PAPER_Q0)
    approach = node_schema("human_publisher")["approach_point"].default
    assert max(abs(a - b) for a, b in zip(approach, tip)) < 1e-3


# the same setting on several nodes (rate, mode, topics are different things per node)
SHARED = ("joints", "robot", "robot_description_file", "cpu_dma_latency", "realtime_priority",
          "cpu_affinity")


def test_a_setting_shared_by_nodes_is_typed_and_checked_alike():
    for name in SHARED:
        specs = [node_schema(n)[name] for n in NODES if name in node_schema(n)]
        assert len(specs) >= 2, name
        assert len({(s.type, repr(dict(s.rules)), s.read_only) for s in specs}) == 1, name
        if name != "realtime_priority":   # the recorder's is below the loops' (docs/realtime.md)
            assert len({repr(s.default) for s in specs}) == 1, name


@pytest.mark.parametrize("leaf, message", [
    ({"type": "float"}, "unknown type"),
    ({"type": "double", "unit": "m"}, "unknown key 'unit'"),
    ({"type": "double", "validation": {"positive<>": []}}, "unknown validator"),
    ({"type": "double", "validation": {"bounds<>": [0, 1], "gt<>": [0]}}, "cannot be combined"),
    ({"type": "double", "default_value": -1.0, "validation": {"gt<>": [0.0]}}, "must be a finite number > 0"),
    ({"type": "double", "default_value": 1}, "type double"),
])
def test_malformed_schemas_are_refused(leaf, message):
    with pytest.raises(ValueError, match=message):
        parse_schema({"node": {"p": leaf}})


def test_validate_fills_defaults_keeps_unknown_names_and_leaves_optionals_unset():
    schema = node_schema("posture_controller")
    values = schema.validate({"kp": 10.0, "trajectory.radius": 1.0})
    assert values["kp"] == 10.0 and values["kv"] == schema["kv"].default
    assert values["trajectory.radius"] == 1.0        # the caller judges unknown names
    assert "trajectory.setpoint" not in values and schema["trajectory.setpoint"].optional
    assert schema.validate({"trajectory.setpoint": [0.1, 0.2, 0.3]})["trajectory.setpoint"] == [0.1, 0.2, 0.3]
    with pytest.raises(ParameterError, match="parameter trajectory.setpoint has 2 values, expected 3"):
        schema.validate({"trajectory.setpoint": [0.1, 0.2]})


def test_the_core_classes_defaults_are_the_schemas():
    """The core's own keyword defaults (for callers without parameters) agree with the node's."""
    import inspect
    from lwa4_posture_control.core.control.trajectory import make_trajectory
    from lwa4_posture_control.core.safety.governor import GovernorSettings
    controller = node_schema("posture_controller")
    assert GovernorSettings() == GovernorSettings(*(controller[n].default for n in (
        "speed_governor", "safety_factor", "pfl_distance", "stale_scaling")))
    signature = inspect.signature(make_trajectory).parameters
    assert list(signature["amplitudes"].default) == controller["trajectory.amplitudes"].default
    assert signature["duration"].default == controller["trajectory.duration"].default
