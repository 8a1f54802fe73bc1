"""nodes/marker_cdr.py against rclpy: the bytes read back by rclpy's deserializer give every
field of the same markers built as rclpy objects, and have rclpy's own length."""

import numpy as np
import pytest

from lwa4_posture_control.nodes.marker_cdr import MarkerSpec, serialize_marker_array


def _as_rclpy(specs, frame, stamp):
    from geometry_msgs.msg import Point
    from std_msgs.msg import ColorRGBA
    from visualization_msgs.msg import Marker, MarkerArray
    markers = []
    for s in specs:
        m = Marker(ns=s.ns, id=s.id, type=s.type, action=s.action, text=s.text)
        m.header.frame_id = frame
        m.header.stamp.sec, m.header.stamp.nanosec = stamp
        m.color = ColorRGBA(r=s.color[0], g=s.color[1], b=s.color[2], a=s.color[3])
        m.scale.x, m.scale.y, m.scale.z = s.scale
        m.pose.position.x, m.pose.position.y, m.pose.position.z = s.position
        (m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z,
         m.pose.orientation.w) = s.orientation
        if s.points is not None:
            m.points = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in s.points]
        markers.append(m)
    return MarkerArray(markers=markers)


def _specs(rng, sizes, texts):
    specs = []
    for i, (n, text) in enumerate(zip(sizes, texts)):
        color = tuple(float(np.float32(c)) for c in rng.random(4))   # float32 on the wire
        q = rng.normal(size=4)
        specs.append(MarkerSpec(
            ns=f"ns{'x' * i}", id=i, type=int(rng.integers(0, 12)), action=i % 3, color=color,
            scale=tuple(rng.random(3)), position=tuple(rng.normal(size=3)),
            orientation=tuple(q / np.linalg.norm(q)),
            points=None if n is None else rng.normal(size=(n, 3)), text=text))
    return specs


@pytest.mark.parametrize("frame", ["arm_base_link", "base", "a_frame_of_odd_length"])
def test_the_bytes_read_back_as_the_rclpy_markers(frame):
    from rclpy.serialization import deserialize_message, serialize_message
    from visualization_msgs.msg import MarkerArray
    rng = np.random.default_rng(len(frame))
    # point counts and strings of every length mod 8, so each alignment case occurs
    specs = _specs(rng, [8, 8, None, 2, 200, 0, 2, None, 4, 1, 3],
                   ["", "", "", "", "", "", "face 0.25 m/s", "", "x", "yz", "abc"])
    stamp = (12, 345_678_901)
    data = serialize_marker_array(specs, frame, stamp)
    expected = _as_rclpy(specs, frame, stamp)
    assert len(data) == len(serialize_message(expected))
    assert deserialize_message(data, MarkerArray) == expected


def test_an_empty_array():
    from rclpy.serialization import deserialize_message, serialize_message
    from visualization_msgs.msg import MarkerArray
    data = serialize_marker_array([], "arm_base_link", (0, 0))
    assert data == serialize_message(MarkerArray())
    assert deserialize_message(data, MarkerArray) == MarkerArray()
