"""At most ``rate`` messages per second on one stream, decided on the stream's own timestamps
(ROS-free): what foxglove_server forwards to its WebSocket clients per channel.

The time axis is cut into slots of ``1/rate`` s (``slot = t_ns // period_ns``, the same rule
as the controller's thinned topics, ``interface.auxiliary_slot``) and a message is let through
only if it falls into a later slot than the last one let through. So over any span of T s the
stream carries at most ``ceil(T·rate) + 1`` messages (the slots it touches), whatever the arrival jitter,
and a stream slower than ``rate`` passes whole (but for two arrivals in one slot). ``due(now)``
tells, before anything is taken or copied, whether a message stamped ``now`` could pass:
the caller skips the take while it could not. ``rate`` 0: every message passes.
"""

from __future__ import annotations

NS_PER_S = 1_000_000_000


class SlotRateLimit:
    """One message per slot of ``1/rate`` s of a clock in ns (``rate`` [Hz]; 0 = no limit)."""

    __slots__ = ("period_ns", "last_slot")

    def __init__(self, rate: float):
        if not rate >= 0.0:
            raise ValueError(f"rate must be >= 0 Hz (0 = every message), got {rate!r}")
        self.period_ns = int(round(NS_PER_S / rate)) if rate > 0.0 else 0
        self.last_slot: int | None = None

    def due(self, now_ns: int) -> bool:
        """Whether a message stamped ``now_ns`` would pass (a cheap check before a take)."""
        return (self.period_ns == 0 or self.last_slot is None
                or now_ns // self.period_ns > self.last_slot)

    def admit(self, t_ns: int) -> bool:
        """Let a message stamped ``t_ns`` through (True) or drop it (False)."""
        if self.period_ns == 0:
            return True
        slot = t_ns // self.period_ns
        if self.last_slot is not None and slot <= self.last_slot:
            return False
        self.last_slot = slot
        return True
