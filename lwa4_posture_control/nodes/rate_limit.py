"""At most ``rate`` messages per second on one stream, decided on the stream's own timestamps
(ROS-free): what foxglove_server forwards to its WebSocket clients per channel.

The time axis is cut into slots of ``1/rate`` s (``slot = t_ns // period_ns``, the same rule
as the controller's thinned topics, ``interface.auxiliary_slot``) and a message is let through
only if it falls into a later slot than the last one let through. So over any span of T s the
stream carries at most ``ceil(T·rate) + 1`` messages (the slots it touches), whatever the arrival jitter,
and a stream slower than ``rate`` passes whole (but for two arrivals in one slot). ``due(now)``
tells, before anything is taken or copied, whether to look at the stream now: once per slot
that a message stamped ``now`` could pass in (a message that arrives after the look waits in
the middleware for the next slot's, or is replaced there by a newer one). ``rate`` 0: every
message passes and the stream is always due.

``offset_ns`` shifts the slots (``slot = (t_ns - offset_ns) // period_ns``): streams with
different offsets are due at different times of the period, so a reader of many streams
(foxglove_server) takes them spread over the period rather than all in one burst.
"""

from __future__ import annotations

NS_PER_S = 1_000_000_000


class SlotRateLimit:
    """One message per slot of ``1/rate`` s of a clock in ns (``rate`` [Hz]; 0 = no limit)."""

    __slots__ = ("period_ns", "offset_ns", "last_slot", "looked_slot")

    def __init__(self, rate: float, offset_ns: int = 0):
        if not rate >= 0.0:
            raise ValueError(f"rate must be >= 0 Hz (0 = every message), got {rate!r}")
        self.period_ns = int(round(NS_PER_S / rate)) if rate > 0.0 else 0
        self.offset_ns = int(offset_ns)
        self.last_slot: int | None = None     # the slot of the last message let through
        self.looked_slot: int | None = None   # the slot of the last True of ``due``

    def due(self, now_ns: int) -> bool:
        """True at most once per slot, and only in a slot a message could still pass in (a
        cheap check before a take; ``now_ns`` on the clock of ``admit``'s stamps)."""
        if self.period_ns == 0:
            return True
        slot = (now_ns - self.offset_ns) // self.period_ns
        if (self.last_slot is not None and slot <= self.last_slot) or \
                (self.looked_slot is not None and slot <= self.looked_slot):
            return False
        self.looked_slot = slot
        return True

    def admit(self, t_ns: int) -> bool:
        """Let a message stamped ``t_ns`` through (True) or drop it (False)."""
        if self.period_ns == 0:
            return True
        slot = (t_ns - self.offset_ns) // self.period_ns
        if self.last_slot is not None and slot <= self.last_slot:
            return False
        self.last_slot = slot
        return True
