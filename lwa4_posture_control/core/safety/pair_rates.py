"""The measured rates of a pair's approach speeds, for the speed governor's look-ahead
(governor.py, "Looking ahead"; docs/speed-governor.md). Not a certified safety function.

A pair (arm link, body point) keeps its row of the governor's ``ConstraintTable`` from cycle
to cycle; its path approach a and self-motion approach b [m/s] of the last cycle give the
rates ȧ = (a − a_before)/age, ḃ likewise [m/s²] (``previous_row``), and the approach speed
the pair may reach while σ falls to its target is v + T·max(v̇, 0) (``ahead_speed``).
"""

from __future__ import annotations

from ..numerics.jit import jit


@jit
def ahead_speed(speed, rate, margin_time):
    """v + margin_time·max(v̇, 0) [m/s]: the approach speed (a or b) a pair may reach while σ
    falls to its target (governor.py, "Looking ahead"), v̇ [m/s²] its measured rate."""
    return speed + margin_time * (rate if rate > 0.0 else 0.0)


@jit
def previous_row(key, keys, ages):
    """The youngest row of the last cycle's ``keys`` that holds the pair ``key`` (its a and b
    computed ``ages`` [s] ago), or -1: the rates ȧ = (a − a_before)/age, ḃ likewise, are 0 for
    a pair new to the table (no look-ahead, as without it)."""
    best = -1
    for j in range(keys.shape[0]):
        if keys[j] == key and ages[j] > 0.0 and (best < 0 or ages[j] < ages[best]):
            best = j
    return best
