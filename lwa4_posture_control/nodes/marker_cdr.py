"""visualization_msgs/MarkerArray in serialized form (CDR, little endian) straight from plain
marker specs: what the controller's markers cost without rclpy's message objects.

rclpy builds a Python object per Marker, Point and ColorRGBA (each setter checks its value),
then converts every one of them into its C struct to serialize it: about as much CPU as one
control cycle for the controller's nine markers, in the gap after a control callback. Here a
round is written field by field with ``struct`` into one buffer, the points as one numpy
block, and published as bytes (``Publisher.publish`` takes serialized messages as they are).

The layout is the ROS 2 Jazzy ``visualization_msgs/msg/Marker`` (header, ns, id, type,
action, pose, scale, color, lifetime, frame_locked, points, colors, texture_resource,
texture, uv_coordinates, text, mesh_resource, mesh_file, mesh_use_embedded_materials), in
XCDR1 (plain CDR): each primitive aligned to its size relative to the payload after the
4-byte encapsulation header, strings as uint32 length with the NUL and the bytes, sequences
as a uint32 count and the elements. Fields the controller never sets (lifetime, colors,
texture, uv coordinates, mesh) are written as their defaults. test/nodes/test_marker_cdr.py
reads the bytes back with rclpy's deserializer and compares every field with the same
markers built as rclpy objects.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np

ENCAPSULATION = b"\x00\x01\x00\x00"      # CDR, little endian
_I32x3 = struct.Struct("<iii")
_STAMP = struct.Struct("<iI")
_U32 = struct.Struct("<I")
_POSE_SCALE = struct.Struct("<10d")      # position, orientation (x, y, z, w), scale
_COLOR = struct.Struct("<4f")
IDENTITY = (0.0, 0.0, 0.0, 1.0)


@dataclass
class MarkerSpec:
    """One Marker as plain values (units of visualization_msgs: m, RGBA in [0, 1])."""

    ns: str
    id: int
    type: int
    action: int
    color: tuple                      # r, g, b, a
    scale: tuple = (0.0, 0.0, 0.0)
    position: tuple = (0.0, 0.0, 0.0)
    orientation: tuple = IDENTITY     # x, y, z, w
    points: np.ndarray | None = None  # N×3 [m]
    text: str = ""


class _Writer:
    """A CDR buffer: alignment relative to the payload after the encapsulation header."""

    __slots__ = ("buf",)

    def __init__(self):
        self.buf = bytearray(ENCAPSULATION)

    def align(self, size: int) -> None:
        pad = -(len(self.buf) - len(ENCAPSULATION)) % size
        if pad:
            self.buf += bytes(pad)

    def pack(self, fmt: struct.Struct, size: int, *values) -> None:
        self.align(size)
        self.buf += fmt.pack(*values)

    def string(self, text: str) -> None:
        data = text.encode()
        self.pack(_U32, 4, len(data) + 1)
        self.buf += data + b"\x00"

    def empty_sequence(self) -> None:
        self.pack(_U32, 4, 0)


def _pad(buf: bytearray, size: int) -> None:
    """Align ``buf`` to ``size`` bytes of the payload (after the encapsulation header)."""
    pad = -(len(buf) - len(ENCAPSULATION)) % size
    if pad:
        buf += bytes(pad)


def _string(buf: bytearray, text: str) -> None:
    data = text.encode()
    _pad(buf, 4)
    buf += _U32.pack(len(data) + 1)
    buf += data
    buf.append(0)


def _tail(text: str) -> bytes:
    """Everything after a marker's points, from a 4-byte aligned offset (where the points
    end): colors, texture_resource, texture, uv_coordinates, text, mesh_resource, mesh_file,
    mesh_use_embedded_materials; the same bytes at any offset that is a multiple of 4."""
    w = _Writer()
    w.empty_sequence()                       # colors
    w.string("")                             # texture_resource
    w.pack(_STAMP, 4, 0, 0)                  # texture: header (stamp, frame), format, data
    w.string("")
    w.string("")
    w.empty_sequence()
    w.empty_sequence()                       # uv_coordinates
    w.string(text)
    w.string("")                             # mesh_resource
    w.string("")                             # mesh_file: filename, data
    w.empty_sequence()
    w.buf.append(0)                          # mesh_use_embedded_materials
    return bytes(w.buf[len(ENCAPSULATION):])


_EMPTY_TAIL = _tail("")
_LIFETIME_LOCKED = bytes(9)                  # lifetime 0 s 0 ns (forever), frame_locked false


def serialize_marker_array(markers, frame: str, stamp: tuple) -> bytes:
    """The serialized MarkerArray of ``markers`` (``MarkerSpec``), every header in ``frame``
    with ``stamp`` = (sec, nanosec)."""
    buf = bytearray(ENCAPSULATION)
    buf += _U32.pack(len(markers))
    stamp_bytes = _STAMP.pack(*stamp)
    for m in markers:
        _pad(buf, 4)
        buf += stamp_bytes
        _string(buf, frame)
        _string(buf, m.ns)
        _pad(buf, 4)
        buf += _I32x3.pack(m.id, m.type, m.action)
        _pad(buf, 8)
        buf += _POSE_SCALE.pack(*m.position, *m.orientation, *m.scale)
        buf += _COLOR.pack(*m.color)            # 8-aligned + 80: 4-aligned
        buf += _LIFETIME_LOCKED
        points = m.points
        count = 0 if points is None else len(points)
        _pad(buf, 4)
        buf += _U32.pack(count)
        if count:
            _pad(buf, 8)
            buf += np.ascontiguousarray(points, dtype="<f8").reshape(-1, 3).tobytes()
        buf += _tail(m.text) if m.text else _EMPTY_TAIL   # from a 4-byte aligned offset
    return bytes(buf)
