"""The auxiliary topics' phases (nodes/auxiliary_phase.py), counted over simulated cycles."""

import math

import pytest

from lwa4_posture_control.interface import auxiliary_slot
from lwa4_posture_control.nodes.auxiliary_phase import AuxiliaryPhases

MS = 1_000_000


def run(rate: float, cycles: int, step_ms: int = 1, count: int = 4, start_ms: int = 0):
    """Publish per cycle (stamps step_ms apart): {cycle: [topics]} and the phases."""
    phases = AuxiliaryPhases(round(1e9 / rate) if rate > 0 else 0, count)
    return {k: phases.due((start_ms + k * step_ms) * MS) for k in range(cycles)}, phases


@pytest.mark.parametrize("rate", [100.0, 30.0, 250.0, 33.0])
def test_each_topic_at_the_rate_and_no_two_in_one_cycle(rate):
    cycles = 3000
    published, phases = run(rate, cycles, start_ms=17)
    for i in range(4):
        n = sum(i in topics for topics in published.values())
        assert abs(n - cycles * rate / 1000) <= 1, (i, n)
        assert n == phases.published[i]
    assert published[0] == [0, 1, 2, 3]          # the first state starts every topic
    assert all(len(topics) <= 1 for k, topics in published.items() if k > 0)


def test_topic_i_carries_the_first_state_of_its_slot_shifted_by_i_quarters():
    """An independent check of the rule: a state publishes topic i exactly when its stamp
    minus i/4 of the period is in another period slot than the previous state's."""
    period_ms = 10
    published, _ = run(100.0, 200, start_ms=3)
    for k in range(1, 200):
        for i in range(4):
            shift = i * period_ms / 4
            before = math.floor((3 + k - 1 - shift) / period_ms)
            now = math.floor((3 + k - shift) / period_ms)
            assert (i in published[k]) == (now != before), (k, i)
    # topic 0 keeps the unshifted slots of interface.auxiliary_slot
    slots = [auxiliary_slot((3 + k) * MS, period_ms * MS) for k in range(200)]
    assert [k for k in range(1, 200) if 0 in published[k]] == \
        [k for k in range(1, 200) if slots[k] != slots[k - 1]]


def test_skipped_states_never_give_a_topic_two_messages_in_a_slot():
    """States 3 ms apart (the controller answered only the newest): each topic still at most
    one message per (shifted) slot and one per slot it reaches."""
    published, phases = run(100.0, 1000, step_ms=3)
    for i, offset in enumerate(phases.offsets):
        slots = [auxiliary_slot(k * 3 * MS - offset, phases.period_ns)
                 for k, topics in published.items() if i in topics]
        assert len(slots) == len(set(slots))
        reached = {auxiliary_slot(k * 3 * MS - offset, phases.period_ns) for k in published}
        assert len(slots) == len(reached)


def test_rate_zero_publishes_every_topic_every_cycle():
    published, phases = run(0.0, 50)
    assert all(topics == [0, 1, 2, 3] for topics in published.values())
    assert phases.published == [50] * 4
