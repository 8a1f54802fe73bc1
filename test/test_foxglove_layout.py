"""config/foxglove_layout.json against the system's real names: every topic it shows is one of
``interface.SYSTEM_TOPICS``; every plotted field path exists in that topic's ROS 2 Jazzy message
type (walked through rosbags' typestore, index by index); a named vector (diagnostics,
contact) is read at the index of its name in ``interface.DIAGNOSTIC_NAMES`` / ``CONTACT_NAMES``
(the series label starts with that name); the plots the issue asks for are there; every panel
the mosaic names is configured and every configured panel is shown; all series use the
receive time, so live runs and bags plot on one time axis."""

import json
import re

import pytest

from lwa4_posture_control import interface, resources
from lwa4_posture_control.analysis.bag import typestore

NAMED_VECTORS = {interface.DIAGNOSTICS_TOPIC: interface.DIAGNOSTIC_NAMES,
                 interface.CONTACT_TOPIC: interface.CONTACT_NAMES}
# (topic, field name) of every plot the live view must have (issue 11)
REQUIRED = {(interface.DIAGNOSTICS_TOPIC, "force_measure"),              # uᵀJJᵀu
            (interface.DIAGNOSTICS_TOPIC, "force_transmission_ratio"),   # φ
            (interface.DIAGNOSTICS_TOPIC, "tip_error_norm"),
            (interface.CONTACT_TOPIC, "distance"),
            (interface.CONTACT_TOPIC, "approach_speed"),                 # v_c
            (interface.CONTACT_TOPIC, "permissible_speed"),              # v_max
            (interface.SPEED_SCALING_TOPIC, "data")}
TOKEN = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)(?:\[(\d+)\])?$")


@pytest.fixture(scope="module")
def config():
    return json.loads(resources.config_path("foxglove_layout.json").read_text())


def _panels(config, kind):
    return {pid: cfg for pid, cfg in config["configById"].items() if pid.split("!")[0] == kind}


def _mosaic_ids(node, config):
    """Panel ids shown by a mosaic node (and by the tabs of Tab panels it shows)."""
    if isinstance(node, str):
        ids = {node}
        for tab in config["configById"].get(node, {}).get("tabs", []) if node.startswith("Tab!") \
                else []:
            ids |= _mosaic_ids(tab["layout"], config)
        return ids
    return _mosaic_ids(node["first"], config) | _mosaic_ids(node["second"], config)


def split_path(path: str):
    """(topic, [(field, index or None), ...]) of a message path, the topic being the longest
    system topic it starts with."""
    topics = [t for t in interface.SYSTEM_TOPICS if path == t or path.startswith(t + ".")]
    assert topics, f"{path}: not a topic of interface.SYSTEM_TOPICS"
    topic = max(topics, key=len)
    tokens = [t for t in path[len(topic):].split(".") if t]
    fields = []
    for token in tokens:
        match = TOKEN.match(token)
        assert match, f"{path}: unsupported path element {token!r}"
        fields.append((match.group(1), None if match.group(2) is None else int(match.group(2))))
    return topic, fields


def resolve(msgtype: str, fields, path: str) -> str:
    """Walk ``fields`` through the typestore from ``msgtype``; returns the leaf's base type."""
    from rosbags.interfaces import Nodetype
    store = typestore()
    node = (Nodetype.NAME, msgtype)
    for name, index in fields:
        assert node[0] == Nodetype.NAME, f"{path}: {name} below a non-message field"
        members = dict(store.fielddefs[node[1]][1])
        assert name in members, f"{path}: {node[1]} has no field {name!r} ({sorted(members)})"
        node = members[name]
        if index is not None:
            assert node[0] in (Nodetype.SEQUENCE, Nodetype.ARRAY), f"{path}: {name} is no array"
            if node[0] == Nodetype.ARRAY:
                assert index < node[1][1], f"{path}: index {index} beyond {name}[{node[1][1]}]"
            node = node[1][0]
    assert node[0] == Nodetype.BASE, f"{path}: does not end at a number or string"
    return node[1][0]


def test_every_plotted_path_exists_and_named_vectors_use_the_index_of_their_name(config):
    found = set()
    for pid, panel in _panels(config, "Plot").items():
        assert panel["paths"], pid
        for series in panel["paths"]:
            topic, fields = split_path(series["value"])
            leaf = resolve(interface.SYSTEM_TOPICS[topic], fields, series["value"])
            assert leaf in ("float64", "float32", "int32", "uint32"), (series["value"], leaf)
            if topic in NAMED_VECTORS:
                assert len(fields) == 1 and fields[0][0] == "position" \
                    and fields[0][1] is not None, f"{series['value']}: read position[i]"
                index = fields[0][1]
                names = NAMED_VECTORS[topic]
                assert index < len(names), f"{series['value']}: no name at {index}"
                label_name = series["label"].split(":")[0]
                assert label_name in names, f"{pid}: label {series['label']!r} names no field"
                assert index == names.index(label_name), \
                    f"{series['value']}: {label_name} is position[{names.index(label_name)}]"
                found.add((topic, label_name))
            else:
                found.add((topic, fields[-1][0]))
    assert REQUIRED <= found, f"plots missing: {sorted(REQUIRED - found)}"


def test_one_time_axis_for_live_runs_and_bags(config):
    methods = {s.get("timestampMethod") for p in _panels(config, "Plot").values()
               for s in p["paths"]}
    assert methods == {"receiveTime"}, methods


def test_three_d_panel_shows_markers_person_and_urdf_in_the_base_frame(config):
    (panel,) = _panels(config, "3D").values()
    assert panel["followTf"] == "arm_base_link"
    assert interface.MARKERS_TOPIC in panel["topics"]
    for topic in panel["topics"]:
        assert interface.SYSTEM_TOPICS[topic] in ("visualization_msgs/msg/MarkerArray",
                                               "geometry_msgs/msg/PoseArray"), topic
    urdf = [layer for layer in panel["layers"].values() if layer["layerId"] == "foxglove.Urdf"]
    assert len(urdf) == 1 and urdf[0]["sourceType"] == "topic"
    assert urdf[0]["topic"] == interface.ROBOT_DESCRIPTION_TOPIC
    assert interface.SYSTEM_TOPICS[interface.ROBOT_DESCRIPTION_TOPIC] == "std_msgs/msg/String"
    # the link frames the server publishes (and robot_state_publisher would) reach that frame
    from lwa4_posture_control.core.robot.link_frames import LinkFrames
    frames = LinkFrames.from_urdf()
    assert "arm_base_link" in {t.child for t in frames.transforms([0.0] * 7)}


def test_tables_show_the_named_vectors(config):
    tables = _panels(config, "Table")
    assert {p["topicPath"] for p in tables.values()} == set(NAMED_VECTORS)


def test_every_panel_is_shown_and_every_shown_panel_is_configured(config):
    shown = _mosaic_ids(config["layout"], config)
    assert shown == set(config["configById"]), (
        f"configured but not shown: {sorted(set(config['configById']) - shown)}; "
        f"shown but not configured: {sorted(shown - set(config['configById']))}")


def test_the_checks_catch_a_wrong_index_and_a_wrong_field():
    """The path walk above fails where it must (so the layout test can fail)."""
    topic, fields = split_path("/posture_controller/diagnostics.position[1]")
    assert topic == interface.DIAGNOSTICS_TOPIC and fields == [("position", 1)]
    with pytest.raises(AssertionError):
        resolve("sensor_msgs/msg/JointState", [("positions", 1)], "bad field")
    with pytest.raises(AssertionError):
        resolve("std_msgs/msg/Float64", [("data", 0)], "index on a scalar")
    with pytest.raises(AssertionError):
        split_path("/posture_controller/diagnostic.position[1]")
    assert interface.DIAGNOSTIC_NAMES.index("force_measure") != \
        interface.DIAGNOSTIC_NAMES.index("force_transmission_ratio")
