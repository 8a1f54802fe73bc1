"""Per-cycle messages in serialized (CDR) form: fixed-layout templates patched in place, and
direct readers of the two messages the 1 kHz loop receives.

At 1 kHz in Python the message conversions cost more than the control maths: rclpy converts a
JointState into its C struct and serializes it, and takes and converts one back, field by
field. The loop's messages have a fixed layout (names, frame and sizes never change), so

- ``SerializedMessage`` keeps one serialized copy and patches the stamp, the float64 values
  and an optional fixed-length string in place; ``Publisher.publish(bytes)`` sends it
  without a conversion;
- ``parse_joint_state`` and ``parse_command`` read a serialized JointState / Float64MultiArray
  taken with ``raw=True`` into numpy views, ``parse_point_stamped`` and ``parse_pose_array``
  the person's PointStamped / PoseArray (the controller's 30 Hz inputs: rclpy builds a Python
  object per Pose, Point and Quaternion); anything unusual returns None and the caller
  deserializes the normal way, so the checks downstream see the same message either way.

Both sides are checked against rclpy's own (de)serialization in test/nodes (field for field)
and fall back to the plain message path for anything that does not check out (another rmw,
big-endian CDR).
"""

from __future__ import annotations

import struct

import numpy as np
from rclpy.serialization import deserialize_message, serialize_message

_U32 = struct.Struct("<I")
_STAMP = struct.Struct("<iI")
_POINT = struct.Struct("<3d")
NAMES_CACHE_SIZE = 8


def header_stamp(msg):
    """The ``header.stamp`` of a stamped message (``SerializedMessage``'s default)."""
    return msg.header.stamp


class SerializedMessage:
    """A fixed-layout message kept serialized (CDR), its changing fields patched in place.

    Only messages whose strings and sequence lengths never change qualify; what changes per
    cycle is the stamp (``stamp_of(msg)``, a builtin_interfaces/Time field; None: no stamp),
    one or more runs of float64 (``counts``: an int for one run, exposed as ``values``, or a
    tuple of ints, exposed as ``runs``; numpy views into the buffer: write into them) and,
    optionally, one string of fixed length (``set_text``).

    ``fill(msg, values)`` writes the doubles into a message object (for several runs
    ``values`` is a list of sequences, one per run) and ``text(msg, s)`` the string. The byte
    offsets are found once by serializing sentinel values, and the patched buffer is checked
    against ``serialize_message`` of the same content, field by field (CDR padding bytes need
    not be zero). If anything does not check out (another rmw, big-endian CDR, a sentinel
    found twice) the object silently works on the message instead (``fallback_reason`` says
    why): ``payload()`` then fills and returns the message, so callers need no second path.
    """

    _SEC, _NANOSEC = 0x2468ACE1, 0x13579BDF

    def __init__(self, msg, fill, counts, stamp_of=header_stamp, text=None,
                 text_length: int = 0):
        self._msg, self._fill, self._text = msg, fill, text
        self._single = isinstance(counts, int)
        self._counts = (counts,) if self._single else tuple(int(c) for c in counts)
        self._stamp_of = stamp_of
        self._stamp = (0, 0)
        self._text_value = b""
        self.raw = False
        self.fallback_reason = ""
        try:
            self._locate(text_length)
        except (ValueError, TypeError, struct.error) as exc:
            self.raw = False
            self.fallback_reason = f"{type(exc).__name__}: {exc}"
        if not self.raw:
            self._set_runs([np.zeros(c) for c in self._counts])

    def _set_runs(self, runs) -> None:
        self.runs = runs
        self.values = runs[0] if self._single else None

    def _fill_runs(self, runs) -> None:
        self._fill(self._msg, runs[0] if self._single else runs)

    def _sentinel_message(self, runs, sec, nanosec, label: bytes):
        if self._stamp_of is not None:
            stamp = self._stamp_of(self._msg)
            stamp.sec, stamp.nanosec = sec, nanosec
        if self._text is not None:
            self._text(self._msg, label.decode())
        self._fill_runs(runs)
        return serialize_message(self._msg)

    def _locate(self, text_length: int) -> None:
        sentinels, at = [], 3
        for count in self._counts:
            sentinels.append([-1.234567891234e-250 * (at + i) for i in range(count)])
            at += count
        label = bytes(ord("A") + i % 26 for i in range(text_length))
        data = self._sentinel_message(sentinels, self._SEC, self._NANOSEC, label)
        if data[:2] != b"\x00\x01":          # CDR little endian
            self.fallback_reason = "not little-endian CDR"
            return

        def unique(pattern: bytes) -> int:
            at = data.find(pattern)
            if not pattern or at < 0 or data.find(pattern, at + 1) >= 0:
                raise ValueError("sentinel not unique")
            return at

        self._stamp_at = (unique(struct.pack("<iI", self._SEC, self._NANOSEC))
                          if self._stamp_of is not None else -1)
        offsets = [unique(struct.pack(f"<{len(run)}d", *run)) for run in sentinels if run]
        self._text_at = unique(label) if self._text is not None else -1
        self._buffer = bytearray(data)
        self._clear_tail()
        views = iter(np.frombuffer(self._buffer, dtype="<f8", count=c, offset=o)
                     for c, o in zip([c for c in self._counts if c], offsets))
        self._set_runs([next(views) if c else np.zeros(0) for c in self._counts])
        # check: patched bytes == the normal serialization of the same content
        probe = [[0.5 + i + 100 * r for i in range(c)] for r, c in enumerate(self._counts)]
        probe_label = bytes(ord("a") + (i * 7) % 26 for i in range(text_length))
        expected = self._sentinel_message(probe, 7, 123456789, probe_label)
        self.raw = True
        for run, values in zip(self.runs, probe):
            run[:] = values
        if self._stamp_of is not None:
            self.set_stamp(7, 123456789)
        if self._text is not None:
            self.set_text(probe_label)
        # Field-wise, not byte-wise: CDR padding bytes need not be zero.
        if deserialize_message(bytes(self._buffer), type(self._msg)) != \
                deserialize_message(expected, type(self._msg)):
            self.raw = False
            self.fallback_reason = "patched bytes differ from the normal serialization"

    def _clear_tail(self) -> None:
        """Zero the bytes after the message's last field. rclpy's ``serialize_message``
        returns a buffer up to 8 bytes longer than the CDR data, and those bytes are whatever
        the allocator left there; readers ignore them, but a template sent at 1 kHz should
        not carry stray process memory. Found by bisection: the smallest L such that the
        buffer with bytes L… zeroed still deserializes to the same message (never a shorter
        buffer: a truncated one makes the type support print errors on stderr)."""
        kind, data = type(self._msg), bytes(self._buffer)
        expected = deserialize_message(data, kind)

        def same(length: int) -> bool:
            try:
                return deserialize_message(data[:length] + bytes(len(data) - length),
                                           kind) == expected
            except Exception:   # a zeroed field the type support refuses
                return False

        low, high = 0, len(data)                    # same(high) holds
        while high - low > 1:
            middle = (low + high) // 2
            if same(middle):
                high = middle
            else:
                low = middle
        self._buffer[high:] = bytes(len(data) - high)

    def set_stamp(self, sec: int, nanosec: int) -> None:
        if self.raw:
            _STAMP.pack_into(self._buffer, self._stamp_at, sec, nanosec)
        else:
            self._stamp = (sec, nanosec)

    def set_text(self, text: bytes) -> None:
        """The string field (same length as at construction)."""
        if self.raw:
            self._buffer[self._text_at:self._text_at + len(text)] = text
        else:
            self._text_value = text

    def payload(self):
        """What to publish: the serialized bytes, or the filled message (fallback)."""
        if self.raw:
            return bytes(self._buffer)
        msg = self._msg
        if self._stamp_of is not None:
            stamp = self._stamp_of(msg)
            stamp.sec, stamp.nanosec = self._stamp
        if self._text is not None:
            self._text(msg, self._text_value.decode())
        self._fill_runs(self.runs)
        return msg


def publish_call(publisher, message: SerializedMessage):
    """The call that publishes ``message.payload()`` on ``publisher``: the rmw's serialized
    publish itself (``handle.publish_raw``) when the template is serialized (rclpy's
    ``Publisher.publish`` adds a handle guard and two type checks per call: at 1 kHz they
    add up), else ``Publisher.publish`` (the fallback path: a message object)."""
    raw = getattr(publisher.handle, "publish_raw", None) if message.raw else None
    return raw if raw is not None else publisher.publish


# --- fill functions of the templates (the fallback path and the offset search) -------------

def fill_point(msg, v) -> None:
    msg.point.x, msg.point.y, msg.point.z = float(v[0]), float(v[1]), float(v[2])


def fill_vector(msg, v) -> None:
    msg.vector.x, msg.vector.y, msg.vector.z = float(v[0]), float(v[1]), float(v[2])


def fill_position(msg, v) -> None:
    msg.position = [float(x) for x in v]


def fill_joint_state(msg, runs) -> None:
    """position, velocity, effort of a JointState from three runs."""
    msg.position, msg.velocity, msg.effort = ([float(x) for x in run] for run in runs)


def fill_data(msg, v) -> None:
    msg.data = [float(x) for x in v]


def set_label(msg, label: str) -> None:
    """The label of a Float64MultiArray's first layout dimension (the ``state_stamp:`` label)."""
    msg.layout.dim[0].label = label


# --- readers ---------------------------------------------------------------------------------

def parse_joint_state(data: bytes, names_cache: dict):
    """(sec, nanosec, names, position, velocity) of a serialized sensor_msgs/JointState, or
    None if it is not plain little-endian CDR with ``len(names)`` positions and velocities
    (the caller then deserializes it the normal way, which also covers malformed messages).

    Taking the message raw and reading it here spares rclpy's deserialization into Python
    objects (names, three arrays) in every cycle. The names are decoded once per
    distinct byte pattern (``names_cache``: bytes -> list, the same list object each time) and
    not even walked when they are the previous message's (``names_cache[None]``); position and
    velocity are read-only numpy views into ``data``.
    """
    try:
        return _parse_joint_state(data, names_cache)
    except (struct.error, ValueError):   # truncated lengths, names that are not UTF-8
        return None


def _align(pos: int, size: int) -> int:
    """``pos`` aligned to ``size`` relative to the CDR body (which starts at byte 4)."""
    return ((pos - 4 + size - 1) & ~(size - 1)) + 4


def _doubles(data: bytes, pos: int, end: int):
    """(numpy view of a sequence<float64> whose length word is at ``pos``, position after it)."""
    size = _U32.unpack_from(data, pos)[0]
    pos = _align(pos + 4, 8)
    if pos + 8 * size > end:
        raise ValueError("truncated")
    return np.frombuffer(data, dtype="<f8", count=size, offset=pos), pos + 8 * size


def _parse_joint_state(data: bytes, names_cache: dict):
    end = len(data)
    if end < 20 or data[0] != 0 or data[1] != 1:
        return None
    sec, nanosec = _STAMP.unpack_from(data, 4)
    names_start = pos = (16 + _U32.unpack_from(data, 12)[0] + 3) & ~3   # after frame_id
    count = _U32.unpack_from(data, pos)[0]
    last = names_cache.get(None)          # (start, end, bytes, names) of the previous message
    if last is not None and last[0] == names_start and data[names_start:last[1]] == last[2]:
        names, pos = last[3], last[1]     # the same names as last time: no walk through them
    else:
        names, pos = _names(data, names_start, count, end, names_cache)
        if names is None:
            return None
    arrays = []
    for _ in range(2):                                # position, velocity
        pos = (pos + 3) & ~3
        if pos + 4 > end or _U32.unpack_from(data, pos)[0] != count or count == 0:
            return None
        values, pos = _doubles(data, pos, end)
        arrays.append(values)
    return sec, nanosec, names, arrays[0], arrays[1]


def _names(data: bytes, names_start: int, count: int, end: int, names_cache: dict):
    """(names, position after them) of the sequence<string> at ``names_start``, decoded once
    per distinct byte pattern; (None, 0) if truncated. Remembers them as the previous names
    (``names_cache[None]``)."""
    pos = names_start + 4
    for _ in range(count):
        pos = (pos + 3) & ~3
        if pos + 4 > end:
            return None, 0
        pos += 4 + _U32.unpack_from(data, pos)[0]
    if pos > end:
        return None, 0
    key = data[names_start:pos]
    names = names_cache.get(key)
    if names is None:
        names, at = [], names_start + 4
        for _ in range(count):
            at = (at + 3) & ~3
            length = _U32.unpack_from(data, at)[0]
            names.append(data[at + 4:at + 3 + length].decode())   # length counts the NUL
            at += 4 + length
        if len(names_cache) >= NAMES_CACHE_SIZE:
            names_cache.clear()
        names_cache[key] = names
    names_cache[None] = (names_start, pos, key, names)
    return names, pos


def parse_command(data: bytes):
    """(labels, values) of a serialized std_msgs/Float64MultiArray: the labels of its layout
    dimensions (str) and ``data`` as a read-only numpy view; None if it is not plain
    little-endian CDR (the caller then deserializes it the normal way)."""
    try:
        end = len(data)
        if end < 16 or data[0] != 0 or data[1] != 1:
            return None
        dims = _U32.unpack_from(data, 4)[0]
        pos, labels = 8, []
        for _ in range(dims):
            pos = _align(pos, 4)
            length = _U32.unpack_from(data, pos)[0]
            if length == 0 or pos + 4 + length > end:
                return None
            labels.append(data[pos + 4:pos + 3 + length].decode())   # length counts the NUL
            pos = _align(pos + 4 + length, 4) + 8                    # size, stride
        pos = _align(pos, 4) + 4                                     # data_offset
        if pos + 4 > end:
            return None
        values, pos = _doubles(data, pos, end)
        return (labels, values) if pos == end else None
    except (struct.error, ValueError):
        return None


def parse_point_stamped(data: bytes):
    """(frame_id, (x, y, z)) of a serialized geometry_msgs/PointStamped, or None if it is not
    plain little-endian CDR of exactly that layout (the caller then deserializes it)."""
    try:
        frame, pos, end = _header_frame(data)
        pos = _align(pos, 8)
        if pos + 24 > end:          # (trailing bytes beyond the point are ignored)
            return None
        return frame, _POINT.unpack_from(data, pos)
    except (struct.error, ValueError):
        return None


def parse_pose_array(data: bytes):
    """(frame_id, positions N×3) of a serialized geometry_msgs/PoseArray (orientations
    skipped), or None if it is not plain little-endian CDR of exactly that layout (the caller
    then deserializes it). The positions are a new array (the message buffer is not kept)."""
    try:
        frame, pos, end = _header_frame(data)
        pos = _align(pos, 4)
        count = _U32.unpack_from(data, pos)[0]
        if count == 0:                    # (no alignment padding before no element)
            return frame, np.empty((0, 3))
        pos = _align(pos + 4, 8)
        if pos + 56 * count > end:       # a Pose is 7 float64: position, orientation
            return None
        poses = np.frombuffer(data, dtype="<f8", count=7 * count, offset=pos).reshape(count, 7)
        return frame, poses[:, :3].copy()
    except (struct.error, ValueError):
        return None


def _header_frame(data: bytes):
    """(frame_id, position after it, end) of a message that starts with a std_msgs/Header."""
    end = len(data)
    if end < 16 or data[0] != 0 or data[1] != 1:
        raise ValueError("not little-endian CDR")
    length = _U32.unpack_from(data, 12)[0]          # frame_id, counting its NUL
    if length == 0 or 16 + length > end:
        raise ValueError("truncated")
    return data[16:15 + length].decode(), 16 + length, end
