"""nodes/rate_limit.py: one message per 1/rate slot of the stream's own clock, so any span of
T s carries at most ceil(T·rate) + 1 messages whatever the jitter; a slower stream passes
whole but for two arrivals in one slot; ``due`` never lets a take through that ``admit`` would
drop; rate 0 passes everything. Checked against arrival sequences with random jitter."""

import math

import numpy as np
import pytest

from lwa4_posture_control.nodes.rate_limit import NS_PER_S, SlotRateLimit


def arrivals(rate_hz: float, seconds: float, jitter_s: float, seed: int) -> np.ndarray:
    """Arrival times [ns] of a stream at ``rate_hz`` with uniform jitter, sorted."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, seconds, 1.0 / rate_hz) + rng.uniform(0.0, jitter_s, int(seconds * rate_hz))
    return np.sort((1.3 + t) * NS_PER_S).astype(np.int64)   # an offset: slots are absolute


def served(limit: SlotRateLimit, times) -> list[int]:
    return [int(t) for t in times if limit.admit(int(t))]


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("rate", [30.0, 60.0, 7.0])
def test_any_span_carries_at_most_its_share_of_a_1khz_stream(rate, seed):
    times = arrivals(1000.0, 3.0, 0.004, seed)
    out = served(SlotRateLimit(rate), times)
    assert len(out) >= math.floor(3.0 * rate) - 1            # every slot the stream touched
    out_s = np.array(out) / NS_PER_S
    for i in range(len(out)):                                 # every window between two served
        for j in range(i + 1, min(len(out), i + 40)):
            assert j - i + 1 <= math.ceil((out_s[j] - out_s[i]) * rate) + 1, (i, j)
    # the first message of each slot is the one served (what DDS had newest at a poll aside)
    period = round(NS_PER_S / rate)
    first_of_slot = {}
    for t in times:
        first_of_slot.setdefault(int(t) // period, int(t))
    assert out == sorted(first_of_slot.values())


def test_a_stream_slower_than_the_limit_passes_but_for_two_arrivals_in_one_slot():
    times = arrivals(20.0, 5.0, 0.03, seed=3)                 # 20 Hz with up to 30 ms jitter
    out = served(SlotRateLimit(30.0), times)
    period = round(NS_PER_S / 30.0)
    assert len(out) == len({int(t) // period for t in times}) > 0.8 * len(times)


def test_due_once_per_slot_and_never_for_a_take_admit_would_drop():
    limit = SlotRateLimit(30.0)
    period = limit.period_ns
    assert limit.due(5 * period + 1) and limit.admit(5 * period + 1)
    for now in (5 * period + 2, 6 * period - 1):              # same slot: not due, dropped
        assert not limit.due(now) and not limit.admit(now)
    assert limit.due(6 * period) and limit.admit(6 * period + 7)
    assert not limit.admit(6 * period - 3)                    # an older arrival: dropped
    # a look that found nothing: not again in that slot; the next slot's look takes what
    # arrived meanwhile (stamped in the earlier slot: it passes, nothing was served there)
    assert limit.due(8 * period + 5) and not limit.due(8 * period + 9)
    assert limit.due(9 * period) and limit.admit(8 * period + 20)
    assert not limit.due(9 * period + 3)


def test_rate_zero_passes_every_message_and_a_negative_rate_is_refused():
    limit = SlotRateLimit(0.0)
    times = arrivals(1000.0, 1.0, 0.002, seed=0)
    assert served(limit, times) == [int(t) for t in times] and limit.due(0)
    for bad in (-1.0, float("nan")):
        with pytest.raises(ValueError, match="rate"):
            SlotRateLimit(bad)


@pytest.mark.parametrize("offset_s", [0.004, 0.0125, 1 / 60])
def test_an_offset_shifts_the_slots_and_keeps_the_rate(offset_s):
    times = arrivals(1000.0, 3.0, 0.004, 7)
    offset = round(offset_s * NS_PER_S)
    out = served(SlotRateLimit(30.0, offset), times)
    period = round(NS_PER_S / 30.0)
    first_of_slot = {}
    for t in times:
        first_of_slot.setdefault((int(t) - offset) // period, int(t))
    assert out == sorted(first_of_slot.values())
    assert abs(len(out) - 3.0 * 30.0) <= 2


def test_foxglove_phases_spread_the_channels_over_the_polls():
    """foxglove_server's layout: channels i on phase (i mod PHASES)/PHASES of the slot and
    POLLS_PER_SLOT polls per slot. Over 3 s of polls at any poll phase, each poll after the
    first finds at most one phase group due (not all channels at once) and each channel is due
    once per slot."""
    from lwa4_posture_control.nodes.foxglove_server import PHASES, POLLS_PER_SLOT, phase_offset
    rate, channels = 30.0, 17
    period = round(NS_PER_S / rate)
    for poll_phase in (0.01, 0.37, 0.8):
        limits = [SlotRateLimit(rate, phase_offset(rate, (i % PHASES) / PHASES))
                  for i in range(channels)]
        polls = [round((k + poll_phase) * period / POLLS_PER_SLOT) + 1_300_000_000
                 for k in range(int(3.0 * rate * POLLS_PER_SLOT))]
        due = [[i for i, limit in enumerate(limits) if limit.due(t)] for t in polls]
        groups = [{i % PHASES for i in d} for d in due]
        assert len(groups[0]) == PHASES       # the first poll starts every channel
        assert max(len(g) for g in groups[1:]) == 1, poll_phase
        assert max(len(d) for d in due[1:]) == math.ceil(channels / PHASES)
        for i in range(channels):
            n = sum(i in d for d in due)
            assert abs(n - 3.0 * rate) <= 1, (i, n)
