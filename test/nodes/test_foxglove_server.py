"""foxglove_server over DDS, watched by a real WebSocket client (``websockets``, the SDK's
subprotocol ``foxglove.sdk.v1``), everything on 127.0.0.1 with a port the test picks.

sim_arm (realtime, 200 Hz) + posture_controller + foxglove_server: the client gets serverInfo
without capabilities (read-only) and the channels with the ros2msg schemas the recorder writes
into its bags; the /joint_states and /posture_controller/markers messages it receives, decoded
with rosbags' CDR deserializer, equal the ones a DDS probe saw with the same stamp; the stream
is thinned to max_rate; /robot_description reaches a client that subscribes late; the link
frames on /tf (protobuf FrameTransforms) are the URDF's at the joint state of their stamp. Rude
clients (abrupt disconnect, garbage, a publish attempt, an unknown channel) cost one log line
each and the server serves on; the server has no ROS publisher a client could reach. A port in
use: one line, exit 2. The default address is 127.0.0.1 (checked in /proc/net/tcp).
``lwa4 demo --live`` prints the address and the layout, streams, and leaves nothing running
after Ctrl-C."""

import asyncio
import base64
import json
import re
import signal
import sys
import time
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from foxglove_client import SUBPROTOCOL, Client, free_port  # noqa: E402
from ros_helpers import (RosProbe, domain_id, executable, log_records, node_lines,  # noqa: E402
                         processes_with_env, signal_group, start_command, start_node,
                         stop_process, wait_until, STARTUP_WAIT)

pytest.importorskip("rclpy")
pytest.importorskip("foxglove")
websockets = pytest.importorskip("websockets")

from lwa4_posture_control.analysis.bag import message_definition, typestore  # noqa: E402
from lwa4_posture_control.interface import ROSOUT_TOPIC, SYSTEM_TOPICS  # noqa: E402

RATE = 200.0            # sim_arm's control rate [Hz]: light enough for the probe on 2 cores
MAX_RATE = 50.0         # the server's thinning [Hz]: a quarter of the published rate
TIMEOUT = 30.0          # s, every wait on the system


def listening_addresses(port: int) -> set[str]:
    """Local IPv4 addresses (hex, /proc/net/tcp order) with a LISTEN socket on ``port``."""
    found = set()
    for line in Path("/proc/net/tcp").read_text().splitlines()[1:]:
        local, state = line.split()[1], line.split()[3]
        address, _, hex_port = local.partition(":")
        if int(hex_port, 16) == port and state == "0A":
            found.add(address)
    return found


def run(coroutine, bound: float = 3 * TIMEOUT):
    return asyncio.run(asyncio.wait_for(coroutine, bound))


def collect(port: int, wanted: dict[str, int], timeout: float = TIMEOUT) -> Client:
    """Connect, subscribe to each topic of ``wanted`` (topic -> count), receive until each has
    its count of messages (subscription ids 1, 2, ... in ``wanted``'s order), close."""
    ids = {topic: i for i, topic in enumerate(wanted, 1)}

    async def scenario():
        client = await Client.connect(port)
        await client.subscribe(ids)
        await client.until(lambda: all(client.count(ids[t]) >= n for t, n in wanted.items()),
                           ", ".join(f"{n} messages on {t}" for t, n in wanted.items()), timeout)
        await client.ws.close()
        return client
    return run(scenario(), timeout + 2 * TIMEOUT)


# --------------------------------------------------------------------------- the system

@pytest.fixture(scope="module")
def system(tmp_path_factory):
    """sim_arm (realtime) + posture_controller + foxglove_server, and a DDS probe."""
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String
    from visualization_msgs.msg import MarkerArray
    from rclpy.qos import DurabilityPolicy, QoSProfile
    logs = tmp_path_factory.mktemp("foxglove")
    port = free_port()
    with RosProbe(name="foxglove_probe") as probe:
        states = probe.subscribe("/joint_states", JointState)
        markers = probe.subscribe("/posture_controller/markers", MarkerArray)
        description = probe.subscribe("/robot_description", String,
                                      QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        server = start_node("foxglove_server", {"port": port, "max_rate": MAX_RATE},
                            domain=domain_id(), log_dir=logs)
        controller = start_node("posture_controller", domain=domain_id(), log_dir=logs)
        # state 0 waits for the controller's and the probe's subscriptions: the probe sees all
        sim = start_node("sim_arm", {"mode": "realtime", "rate": RATE, "command_timeout": 5.0,
                                     "wait_for_subscribers": 2},
                         domain=domain_id(), log_dir=logs)
        nodes = [server, controller, sim]
        try:
            wait_until(lambda: "serving" in server.stderr or server.poll() is not None,
                       TIMEOUT, "foxglove_server's 'serving' line")
            assert server.poll() is None, server.output()
            yield {"port": port, "probe": probe, "states": states, "markers": markers,
                   "description": description, "server": server, "nodes": nodes, "logs": logs}
        finally:
            for node in reversed(nodes):
                stop_process(node)


def _stamp(msg):
    """(sec, nanosec) of a stamped message, or of a MarkerArray's first marker."""
    header = msg.markers[0].header if hasattr(msg, "markers") else msg.header
    return header.stamp.sec, header.stamp.nanosec


def _by_stamp(messages):
    return {_stamp(m): m for m in list(messages)}


def _seen_by_probe(collector, stamps, what):
    """The probe's messages by stamp, once it has every one of ``stamps`` (a loaded machine
    delivers to the in-test probe later than to the server; bounded wait)."""
    stamps = set(stamps)
    try:
        wait_until(lambda: stamps <= set(_by_stamp(collector.messages)), TIMEOUT, what)
    except AssertionError:
        pass    # the caller's per-message assertion names the missing stamp
    return _by_stamp(collector.messages)


def _assert_same(ros, bag, path="msg"):
    """A rosbags message equals an rclpy message, field by field (recursively)."""
    if hasattr(ros, "get_fields_and_field_types"):
        for name in ros.get_fields_and_field_types():
            _assert_same(getattr(ros, name), getattr(bag, name), f"{path}.{name}")
    elif isinstance(ros, (str, bytes, bool, int, float)):
        assert ros == bag, f"{path}: {ros!r} != {bag!r}"
    elif len(ros) and hasattr(ros[0], "get_fields_and_field_types"):
        assert len(ros) == len(bag), f"{path}: {len(ros)} != {len(bag)} elements"
        for i, (a, b) in enumerate(zip(ros, bag)):
            _assert_same(a, b, f"{path}[{i}]")
    else:   # numeric arrays (array.array / numpy) and lists of strings
        assert list(np.asarray(ros).tolist()) == list(np.asarray(bag).tolist()), path


# --------------------------------------------------------------------------- tests

def test_channels_carry_the_bags_ros2msg_schemas_and_no_capability(system):
    async def scenario():
        client = await Client.connect(system["port"])
        served = [t for t in SYSTEM_TOPICS if t != ROSOUT_TOPIC]
        await client.until(lambda: client.server_info is not None
                           and all(t in client.channels for t in served), "every system topic")
        await client.ws.close()
        return client
    client = run(scenario())
    assert client.ws.subprotocol == SUBPROTOCOL
    assert client.server_info["capabilities"] == [], "the server must be read-only"
    assert ROSOUT_TOPIC not in client.channels
    for topic in (t for t in SYSTEM_TOPICS if t != ROSOUT_TOPIC):
        channel = client.channels[topic]
        assert channel["encoding"] == "cdr"
        assert channel["schemaEncoding"] == "ros2msg"
        assert channel["schemaName"] == SYSTEM_TOPICS[topic]
        assert channel["schema"] == message_definition(SYSTEM_TOPICS[topic])
    assert client.channels["/tf"]["schemaName"] == "foxglove.FrameTransforms"


def test_schema_text_is_what_the_recorder_writes_into_the_bag(tmp_path):
    """message_definition is the text BagWriter puts into the MCAP (read back with mcap)."""
    from mcap.reader import make_reader
    from lwa4_posture_control.analysis.bag import BagWriter
    with BagWriter(tmp_path / "bag") as writer:
        for topic, msgtype in SYSTEM_TOPICS.items():
            writer.add_topic(topic, msgtype)
    with next((tmp_path / "bag").glob("*.mcap")).open("rb") as stream:
        schemas = make_reader(stream).get_summary().schemas.values()
    written = {s.name: s.data.decode() for s in schemas}
    assert set(written) == set(SYSTEM_TOPICS.values())
    for name, text in written.items():
        assert text == message_definition(name), name


def test_streamed_messages_equal_what_dds_carried(system):
    """≥ 100 joint states and ≥ 40 marker arrays decoded with rosbags equal the probe's."""
    store = typestore()
    # The gate holds state 0 until sim_arm has matched the probe's reader, but discovery is
    # not symmetric: on a loaded machine the probe's side matched sim_arm's writer ~2 s
    # later and never received the first states (a clean-tree suite run failed so). The
    # client subscribes once the probe receives both topics, so all it gets is comparable.
    system["states"].wait_for(1, TIMEOUT, "joint states at the probe")
    system["markers"].wait_for(1, TIMEOUT, "marker arrays at the probe")
    client = collect(system["port"], {"/joint_states": 100, "/posture_controller/markers": 40})
    decoded_states = [store.deserialize_cdr(d, "sensor_msgs/msg/JointState")
                      for d in client.payloads(1)]
    decoded_markers = [store.deserialize_cdr(d, "visualization_msgs/msg/MarkerArray")
                       for d in client.payloads(2)]
    states = _seen_by_probe(system["states"], map(_stamp, decoded_states), "the probe's states")
    markers = _seen_by_probe(system["markers"], map(_stamp, decoded_markers),
                             "the probe's markers")
    assert len(decoded_states) >= 100 and len(decoded_markers) >= 40
    for decoded, seen, what in ((decoded_states, states, "joint state"),
                                (decoded_markers, markers, "marker array")):
        for msg in decoded:
            assert _stamp(msg) in seen, f"{what} stamped {_stamp(msg)} not seen by the probe"
            _assert_same(seen[_stamp(msg)], msg, what)
    # thinned: newest first, in order, far fewer than DDS carried over the same span (the
    # server takes one per 1/MAX_RATE s of the RATE published: no wall time asserted here)
    served = [_stamp(m) for m in decoded_states]
    assert served == sorted(set(served))
    carried = [k for k in states if served[0] <= k <= served[-1]]
    assert len(served) < 0.8 * len(carried), (len(served), len(carried))


def test_late_client_gets_the_latched_description_and_link_frames_of_the_urdf(system):
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
    from lwa4_posture_control.core.robot.link_frames import LinkFrames
    system["description"].wait_for(1, TIMEOUT, "/robot_description on the probe")
    urdf = system["description"].messages[-1].data
    client = collect(system["port"], {"/robot_description": 1, "/tf": 20})
    description = typestore().deserialize_cdr(client.payloads(1)[0], "std_msgs/msg/String")
    assert description.data == urdf
    channel = client.channels["/tf"]
    assert channel["encoding"] == "protobuf"
    files = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(channel["schema"]))
    pool = descriptor_pool.DescriptorPool()
    for proto in files.file:
        pool.Add(proto)
    FrameTransforms = message_factory.GetMessageClass(
        pool.FindMessageTypeByName("foxglove.FrameTransforms"))
    frames = LinkFrames.from_urdf_text(urdf)
    messages = [FrameTransforms.FromString(data) for data in client.payloads(2)]
    states = _seen_by_probe(system["states"], [(m.transforms[0].timestamp.seconds,
                                                m.transforms[0].timestamp.nanos)
                                               for m in messages], "the probe's states")
    checked = 0
    for message in messages:
        first = message.transforms[0].timestamp
        state = states.get((first.seconds, first.nanos))
        assert state is not None, f"link frames stamped {first} match no joint state"
        expected = frames.transforms(frames.positions(state.name, state.position))
        assert [(t.parent_frame_id, t.child_frame_id) for t in message.transforms] == \
            [(e.parent, e.child) for e in expected]
        for got, want in zip(message.transforms, expected):
            assert (got.timestamp.seconds, got.timestamp.nanos) == (first.seconds, first.nanos)
            np.testing.assert_allclose([got.translation.x, got.translation.y, got.translation.z],
                                       want.translation, atol=1e-12)
            np.testing.assert_allclose([got.rotation.x, got.rotation.y, got.rotation.z,
                                        got.rotation.w], want.rotation, atol=1e-12)
        checked += 1
    assert checked >= 20
    assert {"arm_base_link", "arm_ee_link"} <= {t.child_frame_id for t in message.transforms}


def test_rude_clients_cost_one_line_each_and_nothing_reaches_ros(system):
    server = system["server"]

    async def scenario():
        # 1. subscribes, receives, then drops the TCP connection without a close frame
        rude = await Client.connect(system["port"])
        await rude.subscribe({"/joint_states": 1})
        await rude.until(lambda: rude.count(1) >= 5, "5 joint states on the rude client")
        rude.ws.transport.abort()
        # 2. garbage, a publish attempt and a subscription to a channel that does not exist
        noisy = await Client.connect(system["port"])
        await noisy.until(lambda: "/joint_states" in noisy.channels, "the channels")
        await noisy.ws.send("{not json")
        await noisy.ws.send(b"\x42garbage")
        await noisy.ws.send(json.dumps({"op": "advertise", "channels": [
            {"id": 1, "topic": "/effort_controller/commands", "encoding": "cdr",
             "schemaName": "std_msgs/msg/Float64MultiArray", "schema": ""}]}))
        await noisy.ws.send(b"\x01\x01\x00\x00\x00" + b"\x00" * 16)   # data on that channel
        await noisy.ws.send(json.dumps({"op": "subscribe",
                                        "subscriptions": [{"id": 3, "channelId": 999999}]}))
        await noisy.until(lambda: len(noisy.statuses) >= 5, "5 error statuses")
        # 3. the server still serves a polite client
        polite = await Client.connect(system["port"])
        await polite.subscribe({"/joint_states": 1})
        await polite.until(lambda: polite.count(1) >= 10, "10 joint states after the rude ones")
        await noisy.ws.close()
        await polite.ws.close()
        return noisy
    noisy = run(scenario())
    assert server.poll() is None, server.output()
    text = " ".join(s["message"] for s in noisy.statuses)
    assert "clientPublish" in text and "999999" in text, noisy.statuses
    wait_until(lambda: "999999" in server.stderr, 5.0, "the unknown channel's log line")
    records = [r for r in log_records(server.stderr) if r[1] == "foxglove_server"]
    assert sum("999999" in m for _, _, m in records) == 1, server.stderr
    assert any(level == "WARN" and "invalid message" in m.lower() for level, _, m in records), \
        server.stderr
    assert "Traceback" not in server.stderr
    # nothing a client sends reaches ROS: the server publishes only the node's own topics
    node = system["probe"].node
    published = {name for n in ("foxglove_server", "_foxglove_server_data")
                 for name, _ in node.get_publisher_names_and_types_by_node(n, "/")}
    assert published <= {"/rosout", "/parameter_events"}, published
    assert node.count_publishers("/effort_controller/commands") == 1   # the controller only


def test_binds_localhost_by_default_and_a_port_in_use_is_one_line_exit_2(system, tmp_path):
    assert listening_addresses(system["port"]) == {"0100007F"}, \
        "the default address must be 127.0.0.1"
    second = start_node("foxglove_server", {"port": system["port"]}, domain=domain_id(),
                        log_dir=tmp_path)
    try:
        code = second.wait(TIMEOUT)
    finally:
        stop_process(second)
    lines = [line for line in second.stderr.splitlines() if "error" in line]
    assert code == 2, second.output()
    assert len(lines) == 1 and "parameter port" in lines[0] and "in use" in lines[0], \
        second.output()
    assert "Traceback" not in second.stderr
    assert system["server"].poll() is None          # the first server is unaffected


def test_demo_live_prints_the_address_streams_and_leaves_nothing_after_ctrl_c(tmp_path):
    port, marker = free_port(), f"live-{time.monotonic_ns()}"
    # started with SIGINT ignored, as a non-interactive shell starts a background command
    # (`lwa4 demo --live &` in a script, a CI job): Ctrl-C must stop it all the same
    argv = [executable("lwa4"), "demo", "--live", "--port", str(port), "--out", str(tmp_path / "live")]
    demo = start_command(["sh", "-c", "trap '' INT; exec \"$@\"", "sh", *argv], "lwa4_live",
                         domain=domain_id() + 1, env={"LWA4_TEST_MARKER": marker},
                         log_dir=tmp_path)
    try:
        wait_until(lambda: "layout:" in demo.stdout or demo.poll() is not None, 3 * TIMEOUT,
                   "lwa4 demo --live's address and layout lines")
        assert demo.poll() is None, demo.output()
        assert f"open ws://127.0.0.1:{port} in the Foxglove app" in demo.stdout, demo.output()
        layout_path = re.search(r"layout: (\S+)", demo.stdout).group(1)
        assert Path(layout_path).name == "foxglove_layout.json" and Path(layout_path).is_file()
        # the address is printed before the nodes behind it have started (kernels, gates):
        # the first messages come within a node's start-up bound, not the system's TIMEOUT
        client = collect(port, {"/joint_states": 20, "/posture_controller/diagnostics": 20},
                         STARTUP_WAIT)
        stamps = [typestore().deserialize_cdr(d, "sensor_msgs/msg/JointState").header.stamp
                  for d in client.payloads(1)]
        assert stamps[-1].sec * 10**9 + stamps[-1].nanosec > stamps[0].sec * 10**9 + stamps[0].nanosec
        signal_group(demo, signal.SIGINT)                   # Ctrl-C
        assert demo.wait(3 * TIMEOUT) == 0, demo.output()
    finally:
        stop_process(demo)
    assert "Traceback" not in demo.stderr, demo.output()
    assert processes_with_env("LWA4_TEST_MARKER", marker) == [], "processes left running"


@pytest.mark.parametrize("params, parameter", [({"max_rate": -1.0}, "max_rate"),
                                               ({"address": "not-an-address"}, "address"),
                                               ({"port": 70000}, "port")])
def test_bad_parameter_is_one_line_and_exit_2(tmp_path, params, parameter):
    node = start_node("foxglove_server", {"port": free_port(), **params}, domain=domain_id(),
                      log_dir=tmp_path)
    try:
        code = node.wait(TIMEOUT)
    finally:
        stop_process(node)
    lines = node_lines(node.stderr)   # Fast DDS may add its own (ros_helpers)
    assert code == 2 and len(lines) == 1, node.output()
    assert lines[0].startswith(f"foxglove_server: error: parameter {parameter}:"), node.output()
