"""nodes/serialized.py in-process (no DDS): the patched templates serialize exactly as rclpy
would, and the raw readers return what rclpy's deserialization returns (or None, for the
caller's normal path)."""

import numpy as np
import pytest

pytest.importorskip("rclpy")

from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402

from lwa4_posture_control.nodes import serialized  # noqa: E402
from lwa4_posture_control.interface import command_state_stamp  # noqa: E402
from lwa4_posture_control.nodes.stamps import state_stamp_label  # noqa: E402
from lwa4_posture_control.nodes.posture_controller import DIAGNOSTIC_NAMES, FRAME  # noqa: E402

JOINTS = [f"arm_{i}_joint" for i in range(1, 8)]


def test_templates_equal_the_normal_serialization():
    """The controller's five per-cycle messages and sim_arm's JointState and Clock: the
    patched bytes deserialize to the content written, for several stamps."""
    from geometry_msgs.msg import PointStamped, Vector3Stamped
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState

    rng = np.random.default_rng(5)
    point, vector, diag = PointStamped(), Vector3Stamped(), JointState()
    diag.name = list(DIAGNOSTIC_NAMES)
    for msg in (point, vector, diag):
        msg.header.frame_id = FRAME
    cases = [(point, serialized.fill_point, 3, lambda m: [m.point.x, m.point.y, m.point.z]),
             (vector, serialized.fill_vector, 3, lambda m: [m.vector.x, m.vector.y, m.vector.z]),
             (diag, serialized.fill_position, len(DIAGNOSTIC_NAMES), lambda m: list(m.position))]
    for msg, fill, count, read in cases:
        raw = serialized.SerializedMessage(msg, fill, count)
        assert raw.raw, (type(msg), raw.fallback_reason)
        for sec in (0, 7, 2_000_000_000):
            values = rng.normal(size=count) * 1e3
            raw.values[:] = values
            raw.set_stamp(sec, 999_999_999)
            out = deserialize_message(raw.payload(), type(msg))
            assert (out.header.stamp.sec, out.header.stamp.nanosec) == (sec, 999_999_999)
            assert out.header.frame_id == FRAME
            assert read(out) == values.tolist()
    assert list(deserialize_message(raw.payload(), JointState).name) == list(DIAGNOSTIC_NAMES)

    state = JointState(name=JOINTS)
    raw = serialized.SerializedMessage(state, serialized.fill_joint_state, (7, 7, 7))
    assert raw.raw and raw.values is None and len(raw.runs) == 3
    for sec in (0, 41, 2_000_000_000):
        runs = [rng.normal(size=7) for _ in range(3)]
        for view, values in zip(raw.runs, runs):
            view[:] = values
        raw.set_stamp(sec, 5)
        out = deserialize_message(raw.payload(), JointState)
        assert (out.header.stamp.sec, out.header.stamp.nanosec, list(out.name)) == (sec, 5, JOINTS)
        assert [list(out.position), list(out.velocity), list(out.effort)] == [r.tolist() for r in runs]

    clock = serialized.SerializedMessage(Clock(), lambda m, runs: None, (), stamp_of=lambda m: m.clock)
    assert clock.raw
    clock.set_stamp(12, 345)
    out = deserialize_message(clock.payload(), Clock)
    assert (out.clock.sec, out.clock.nanosec) == (12, 345)


def test_command_template_carries_the_state_stamp_label():
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension
    rng = np.random.default_rng(6)
    command = Float64MultiArray()
    command.layout.dim = [MultiArrayDimension(label="", size=7, stride=7)]
    for ns in (0, 999_000_000, 12_345_000_000, 1_234_567_891_000_000_000):
        label = state_stamp_label(ns)
        raw = serialized.SerializedMessage(command, serialized.fill_data, 7, stamp_of=None,
                                           text=serialized.set_label, text_length=len(label))
        assert raw.raw
        raw.set_text(label.encode())
        tau = rng.normal(size=7)
        raw.values[:] = tau
        data = raw.payload()
        out = deserialize_message(data, Float64MultiArray)
        assert command_state_stamp(out) == ns
        assert (out.layout.dim[0].size, out.layout.dim[0].stride, out.layout.data_offset) == (7, 7, 0)
        assert list(out.data) == tau.tolist()
        labels, values = serialized.parse_command(data)     # and sim_arm reads it back
        assert labels == [label] and values.tolist() == tau.tolist()


def test_template_without_a_usable_layout_falls_back_to_the_message():
    from geometry_msgs.msg import PointStamped
    fallback = serialized.SerializedMessage(PointStamped(), lambda m, v: None, 3)
    assert not fallback.raw
    fallback.values[:] = [1.0, 2.0, 3.0]
    fallback.set_stamp(3, 4)
    msg = fallback.payload()
    assert isinstance(msg, PointStamped) and msg.header.stamp.sec == 3


def test_parse_joint_state_equals_rclpy_deserialization():
    """The same stamp, names, position and velocity as rclpy's deserialization, or None
    (-> the node deserializes) for whatever it cannot read."""
    from sensor_msgs.msg import JointState
    parse = serialized.parse_joint_state
    rng = np.random.default_rng(11)
    cache = {}
    for _ in range(200):
        n = int(rng.integers(1, 10))
        msg = JointState()
        msg.header.stamp.sec, msg.header.stamp.nanosec = int(rng.integers(0, 2**31)), int(rng.integers(0, 10**9))
        msg.header.frame_id = "f" * int(rng.integers(0, 6))
        msg.name = ["j" * int(rng.integers(1, 9)) + str(i) for i in range(n)]
        msg.position = rng.normal(size=n).tolist()
        msg.velocity = rng.normal(size=n).tolist()
        msg.effort = rng.normal(size=int(rng.integers(0, 2)) * n).tolist()
        parsed = parse(serialize_message(msg), cache)
        assert parsed is not None, msg
        sec, nanosec, names, position, velocity = parsed
        assert (sec, nanosec) == (msg.header.stamp.sec, msg.header.stamp.nanosec)
        assert names == list(msg.name)
        assert position.tolist() == list(msg.position) and velocity.tolist() == list(msg.velocity)
    assert len(cache) <= serialized.NAMES_CACHE_SIZE
    again = parse(serialize_message(msg), cache)
    assert again[2] is names                       # decoded once per set of names
    odd = [JointState(name=["a", "b"], position=[1.0, 2.0], velocity=[]),
           JointState(name=["a"], position=[], velocity=[]), JointState()]
    for msg in odd:
        assert parse(serialize_message(msg), cache) is None
    data = serialize_message(JointState(name=JOINTS, position=[0.1] * 7, velocity=[0.0] * 7))
    for cut in (0, 3, 17, 40, len(data) - 9):
        assert parse(data[:cut], cache) is None
        # ... also right after the same names were read whole (the previous-names fast path)
        assert parse(data, cache)[2] == JOINTS
        assert parse(data[:cut], cache) is None
    # the fast path for repeated names: a renamed joint of the same length, other positions
    renamed = [*JOINTS[:-1], JOINTS[-1][:-1] + "X"]
    for names, position in ((JOINTS, 0.1), (renamed, 0.2), (JOINTS, 0.3), (JOINTS, 0.4)):
        got = parse(serialize_message(JointState(name=names, position=[position] * 7,
                                                 velocity=[0.0] * 7)), cache)
        assert got[2] == names and got[3].tolist() == [position] * 7
    assert parse(serialize_message(JointState(name=JOINTS, position=[0.1] * 6,
                                              velocity=[0.0] * 7)), cache) is None
    assert parse(b"\x00\x01\x00\x00" + b"\xff" * 60, cache) is None


def test_parse_command_equals_rclpy_deserialization():
    """Random layouts (0–3 dimensions, any labels, data offset) and sizes, including the
    malformed commands sim_arm must reject (wrong length, NaN): the same labels and data as
    rclpy; truncated bytes -> None."""
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension
    rng = np.random.default_rng(12)
    for _ in range(200):
        msg = Float64MultiArray()
        msg.layout.dim = [MultiArrayDimension(label="l" * int(rng.integers(0, 30)),
                                              size=int(rng.integers(0, 9)), stride=int(rng.integers(0, 9)))
                          for _ in range(int(rng.integers(0, 4)))]
        msg.layout.data_offset = int(rng.integers(0, 3))
        values = rng.normal(size=int(rng.integers(0, 10)))
        if values.size and rng.random() < 0.2:
            values[0] = np.nan
        msg.data = values.tolist()
        data = serialize_message(msg)
        labels, parsed = serialized.parse_command(data)
        assert labels == [d.label for d in msg.layout.dim]
        np.testing.assert_array_equal(parsed, np.asarray(msg.data))
        for cut in (0, 5, len(data) // 2, len(data) - 1):
            assert serialized.parse_command(data[:cut]) is None


def test_template_bytes_after_the_last_field_are_zero():
    """rclpy's serialize_message returns a few bytes beyond the CDR data, left as the
    allocator had them; the template zeroes them. The CDR size of this JointState, counted by
    hand: encapsulation 4, stamp 8, frame_id 4 + 2 ("x\\0") + 2 padding, name: count 4, one
    string 4 + 2 + 2 padding, position: count 4, 4 padding to align the double, 8, velocity
    and effort counts 4 + 4 = 52 bytes."""
    from sensor_msgs.msg import JointState
    msg = JointState(name=["a"])
    msg.header.frame_id = "x"
    raw = serialized.SerializedMessage(msg, serialized.fill_position, 1)
    assert raw.raw, raw.fallback_reason
    raw.values[:] = [1.0]
    payload = raw.payload()
    assert len(payload) >= 52
    assert payload[52:] == bytes(len(payload) - 52)
    assert list(deserialize_message(payload, JointState).position) == [1.0]


def test_person_readers_equal_rclpy_deserialization():
    """parse_point_stamped / parse_pose_array against rclpy's deserialization of the same
    bytes (frames of several lengths, 0–15 poses); other layouts give None (the caller's
    normal path)."""
    from geometry_msgs.msg import Point, Pose, PoseArray, PointStamped, Quaternion
    rng = np.random.default_rng(11)
    for frame in ("", "a", "arm_base_link", "map_frame"):
        point = PointStamped()
        point.header.frame_id = frame
        point.header.stamp.sec, point.header.stamp.nanosec = 12, 345
        point.point = Point(**dict(zip("xyz", rng.normal(size=3).tolist())))
        data = serialize_message(point)
        expected = deserialize_message(data, PointStamped)
        assert serialized.parse_point_stamped(data) == (
            expected.header.frame_id, (expected.point.x, expected.point.y, expected.point.z))
        for count in (0, 1, 4, 15):
            poses = PoseArray()
            poses.header.frame_id = frame
            poses.poses = [Pose(position=Point(**dict(zip("xyz", rng.normal(size=3).tolist()))),
                                orientation=Quaternion(**dict(zip("xyzw", rng.normal(size=4).tolist()))))
                           for _ in range(count)]
            data = serialize_message(poses)
            expected = deserialize_message(data, PoseArray)
            got_frame, got = serialized.parse_pose_array(data)
            assert got_frame == expected.header.frame_id
            assert got.shape == (count, 3)
            assert got.tolist() == [[p.position.x, p.position.y, p.position.z]
                                    for p in expected.poses]
    assert serialized.parse_pose_array(serialize_message(point)) is None   # too short for its count
    assert serialized.parse_point_stamped(b"\x01\x00\x00\x00" + bytes(40)) is None  # big endian
    assert serialized.parse_point_stamped(serialize_message(point)[:30]) is None    # truncated


def test_publish_call_is_the_serialized_publish_only_for_a_serialized_template():
    """``publish_call``: the handle's ``publish_raw`` for a patched template (it gets the
    template's bytes unchanged), ``Publisher.publish`` for a fallback one (a message object)."""
    from std_msgs.msg import Float64

    sent = []

    class Handle:
        def publish_raw(self, data):
            sent.append(("raw", data))

    class Publisher:
        handle = Handle()

        def publish(self, msg):
            sent.append(("publish", msg))

    template = serialized.SerializedMessage(Float64(), lambda m, v: setattr(m, "data", v[0]), 1,
                                            stamp_of=None)
    assert template.raw
    template.values[0] = 2.5
    serialized.publish_call(Publisher(), template)(template.payload())
    assert sent[-1][0] == "raw"
    assert deserialize_message(sent[-1][1], Float64).data == 2.5
    template.raw = False       # as after a failed layout check: the message object path
    serialized.publish_call(Publisher(), template)(template.payload())
    assert sent[-1][0] == "publish" and isinstance(sent[-1][1], Float64)
