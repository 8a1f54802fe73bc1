"""Which of the controller's auxiliary topics a cycle publishes (ROS-free): each topic at
``auxiliary_rate``, each on its own phase of the period, so that no two share a cycle.

Topic i of n carries the first answered state of each slot of the state stamps shifted by
i/n of the period: ``interface.auxiliary_slot(stamp - offset_i, period)`` with
``offset_i = i·period // n``. Topic 0 keeps the unshifted slots. Each message carries the
state of the cycle that publishes it. The rate of each topic is unchanged; only the cycle
within the period differs from topic to topic. So the DDS writes of one cycle (a write per
reader each) are spread over n cycles of the period instead of landing in one. With states
1 ms apart and a period of at least n ms (auxiliary_rate <= 250 Hz for the four topics)
no cycle publishes two topics. A period of 0 (``auxiliary_rate`` 0) publishes every topic
every cycle.
"""

from __future__ import annotations

from ..interface import auxiliary_slot


class AuxiliaryPhases:
    """The last slot of each of ``count`` topics on a period of ``period_ns`` [ns]."""

    __slots__ = ("period_ns", "offsets", "slots", "published")

    def __init__(self, period_ns: int, count: int):
        self.period_ns = int(period_ns)
        self.offsets = tuple(i * self.period_ns // count for i in range(count))
        self.slots: list = [None] * count     # auxiliary_slot of each topic's last message
        self.published = [0] * count          # messages on each topic so far (the exit line)

    def due(self, stamp_ns: int) -> list[int]:
        """The topics (indices) this state's cycle publishes; counts them as published."""
        due = []
        for i, offset in enumerate(self.offsets):
            slot = auxiliary_slot(stamp_ns - offset, self.period_ns)
            if slot != self.slots[i]:
                self.slots[i] = slot
                self.published[i] += 1
                due.append(i)
        return due
