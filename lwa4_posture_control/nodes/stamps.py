"""builtin_interfaces/Time stamps as integer nanoseconds, and the command's state-stamp label
(``state_stamp:<sec>.<nanosec:09d>``, ``interface.state_stamp_label``)."""

from __future__ import annotations

from ..interface import state_stamp_label as _ns_label

_NS = 1_000_000_000


def stamp_to_nanoseconds(stamp) -> int:
    """builtin_interfaces/Time -> integer nanoseconds."""
    return stamp.sec * _NS + stamp.nanosec


def stamp_to_seconds(stamp) -> float:
    """builtin_interfaces/Time -> seconds, as ``ns / 1e9`` (one rounding), so a stamp of
    k·10⁶ ns gives exactly the double ``k / 1000.0`` the offline runner uses."""
    return (stamp.sec * _NS + stamp.nanosec) / 1e9


def seconds_to_nanoseconds(t: float) -> int:
    """Seconds -> nearest integer nanoseconds."""
    return int(round(t * 1e9))


def nanoseconds_to_stamp(ns: int, stamp=None):
    """Integer nanoseconds -> builtin_interfaces/Time (filled into ``stamp`` if given)."""
    if stamp is None:
        from builtin_interfaces.msg import Time
        stamp = Time()
    stamp.sec, stamp.nanosec = divmod(int(ns), _NS)
    return stamp


def state_stamp_label(stamp) -> str:
    """``state_stamp:<sec>.<nanosec:09d>`` for a Time message or integer nanoseconds."""
    return _ns_label(stamp if isinstance(stamp, int) else stamp_to_nanoseconds(stamp))


def label_command(msg, stamp, n: int | None = None):
    """Mark Float64MultiArray ``msg`` as the answer to the state stamped ``stamp`` (Time or
    ns): ``layout.dim = [MultiArrayDimension(label, size=n, stride=n)]``, ``data_offset = 0``.
    ``n`` defaults to ``len(msg.data)``. Returns ``msg``."""
    from std_msgs.msg import MultiArrayDimension
    size = len(msg.data) if n is None else int(n)
    msg.layout.dim = [MultiArrayDimension(label=state_stamp_label(stamp), size=size, stride=size)]
    msg.layout.data_offset = 0
    return msg
