"""QoS profiles of the system's topics (docs/design.md "Interface contract")."""

from __future__ import annotations

STREAM_DEPTH = 1000   # 1 s at 1 kHz: a starved reliable reader (the recorder) can still catch up


def stream_qos(depth: int = STREAM_DEPTH):
    """Reliable, volatile, keep-last ``depth`` (/joint_states, commands, diagnostics)."""
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE)


def latched_qos():
    """Reliable, transient-local, depth 1 (/robot_description): late subscribers get it."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)
