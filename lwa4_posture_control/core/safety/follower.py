"""The speed scalings' follower (speed_governor's σ and the self-motion's s, ``governor.py``):
a scale in [0, 1] that follows its target with bounded rate and acceleration, and the time
and distance a stop takes. Not a certified safety function.

Bounded σ̇ and σ̈ (no torque jumps). σ and s follow their targets as a second-order system
with |σ̇| ≤ A = ``RATE_LIMIT`` [1/s] and |σ̈| ≤ J = ``ACCELERATION_LIMIT`` [1/s²]
(``ScaleFollower``): the commanded rate is sign(e)·min(A, √(2J|e|), |e|/dt), e = σ* − σ, the
largest rate from which σ can still stop at σ* with σ̈ = ∓J; σ̇ moves toward it by at most
J·dt per cycle, except on the cycle that lands on σ* (at the rate that ends the cycle there,
at most 2J·dt from the last) and the one after it (or on 1 or 0 after a target jump too late
to brake for). σ̇ is always the true rate: σ moves by σ̇·dt per cycle, landings included, so a
target that moves slowly is followed at its own rate, not in steps at a reported σ̇ = 0.

One curve. At cycle k the governor commands the σ_k planned at cycle k − 1 and the rate σ̇_k
it chooses now for the cycle ahead: σ(t) = σ_k + σ̇_k (t − t_k) until t_{k+1}, and
τ_{k+1} = τ_k + (σ_k + σ_{k+1}) dt/2 (``advance``: ∫σ dt, exact for σ linear over the cycle).
Then x_d = x(τ_k), ẋ_d = σ_k x′ and ẍ_d = σ_k² x″ + σ̇_k x′ are the value and the (right)
derivatives of the one curve x(τ(t)), and the reference's acceleration within a cycle changes
only by the path's own terms: eq. (2)'s feed-forward is exact whatever σ does, and the tip
error is that of the ungoverned path (test/core/safety/test_governor_closed_loop.py). A σ̇
applied one cycle late, or reported as 0 while σ moves, leaves up to J·dt·|x′| (or σ̇·|x′|)
out of ẍ_d, which a K_p of 400/s² turns into tip errors of 0.03–0.09 mm. ẍ_d changes per
cycle by at most 2J·dt·|x′| plus the path's own terms: the torque of eq. (2) has no steps
from the governor. (With a period that differs from the last, σ reaches the planned σ_{k+1}
all the same, never beyond it.) A target that falls at a rate r is followed r²/(2J) behind
at most (0.0003 at r = 0.4/s), within ``BOUND_TOLERANCE``.

Stopping distance (why A and J, and what ``pfl_distance`` must cover). From rest at σ = 1 the
fastest stop with these bounds is: σ̈ = −J for A/J, σ̇ = −A, then σ̈ = +J for A/J, taking

    T_stop(Δσ) = Δσ/A + A/J   (Δσ ≥ A²/J; else 2√(Δσ/J)),   T_stop(1) = 0.14 s here.

The profile is point-symmetric, so ∫σ dt over the stop is T_stop/2: a contact point that
approaches the person at v₁ [m/s] at full path speed closes at most

    d_stop = v₁ · (T_stop(1)/2 + dt)        (``stopping_distance``; dt: one control cycle)

before σ reaches 0 — and less before it reaches σ* > 0. The arm can slow in time before the
person is reached if pfl_distance ≥ d_stop: the default 0.3 m covers v₁ ≤ 4 m/s, far more
than this arm's links reach within their joint speed limits (the tip ~0.1–0.45 m/s,
docs/speed-governor.md). Inside the zone the bound v_pred ≤ V holds from T_stop after the person came
within pfl_distance (or first appeared there) on, up to the controller's tracking of the
commanded velocity. A and J: A = 10/s lets a scaling change of 0.25 settle in 0.065 s;
J = 250/s² keeps the change of σ̇x′ per 1 ms cycle at 0.25·|x′| (0.06 m/s² at this arm's
tip speeds; measured in the closed loop: ≤ 0.075 N·m of torque change per cycle, against
0.006 N·m without the governor, test/core/safety/test_governor_closed_loop.py).
"""

from __future__ import annotations

import math
from functools import lru_cache

from ..numerics.jit import jit

RATE_LIMIT = 10.0            # A: |σ̇|, |ṡ| ≤ A [1/s]
ACCELERATION_LIMIT = 250.0   # J: |σ̈|, |s̈| ≤ J [1/s²]


def stop_time(change: float = 1.0, rate_limit: float = RATE_LIMIT,
              acceleration_limit: float = ACCELERATION_LIMIT) -> float:
    """T_stop [s]: the fastest change of σ by ``change`` from rest to rest with |σ̇| ≤ A,
    |σ̈| ≤ J (module docstring)."""
    change = abs(float(change))
    if change >= rate_limit ** 2 / acceleration_limit:
        return change / rate_limit + rate_limit / acceleration_limit
    return 2.0 * math.sqrt(change / acceleration_limit)


def stopping_distance(approach_speed: float, period: float = 1e-3) -> float:
    """d_stop [m] closed by a contact point approaching at ``approach_speed`` [m/s] at full
    path speed while σ falls from 1 to 0, plus one control ``period`` [s] of reaction."""
    return float(approach_speed) * (0.5 * stop_time(1.0) + period)


@lru_cache(maxsize=16)   # a constant of the governor's settings, asked for every governed cycle
def entry_time(rate_limit: float = RATE_LIMIT, acceleration_limit: float = ACCELERATION_LIMIT) -> float:
    """The longest path time ∫σ dt [s] that σ takes to fall from 1 to any σ* = 1 − Δ with the
    follower's bounds: max over Δ ∈ [0, 1] of T_stop(Δ)·(1 − Δ/2) (the fall is point
    symmetric, so σ averages 1 − Δ/2 over it). A contact point approaching at v₁ [m/s] at full
    path speed closes at most v₁·(entry_time + dt) before σ is at σ*: the governor acts that
    much before ``pfl_distance`` (``governor.py``, "Acting before the zone"). 0.072 s with the
    defaults (at Δ = 1 − A²/(2J) = 0.8; a full stop: T_stop(1)/2 = 0.070 s)."""
    corner = rate_limit ** 2 / acceleration_limit      # Δ below it: no cruise at A
    candidates = [1.0, min(corner, 1.0), 1.0 - 0.5 * corner, 2.0 / 3.0]

    def passed(change):       # ∫σ dt of the fall by ``change``
        return stop_time(change, rate_limit, acceleration_limit) * (1.0 - 0.5 * change)

    return max(passed(c) for c in candidates if 0.0 <= c <= 1.0)


# Python's min(a, b) and max(a, b) (the first argument unless the second is strictly smaller /
# larger), so that the kernels below give the plain-Python results bit for bit
@jit
def _smaller(a, b):
    return b if b < a else a


@jit
def _larger(a, b):
    return b if b > a else a


@jit
def follow(value, rate, target, dt, rate_limit, acceleration_limit):
    """(value after dt [s], the rate [1/s] over those dt: value + rate·dt) of a scale in [0, 1]
    toward ``target`` (clipped to [0, 1]) with |rate| ≤ A = ``rate_limit`` and |acceleration|
    ≤ J = ``acceleration_limit`` (2J on landing; module docstring; ``ScaleFollower`` keeps the
    state)."""
    target = _smaller(_larger(target, 0.0), 1.0)
    error = target - value
    if dt <= 0.0 or (error == 0.0 and rate == 0.0):
        return value, rate
    step = acceleration_limit * dt
    # the discrete form of √(2J|e|): the largest rate that still stops at the target when it
    # falls by J·dt per cycle
    braking = step * (math.sqrt(0.25 + 2.0 * abs(error) / (step * dt)) - 0.5)
    wanted = math.copysign(_smaller(_smaller(rate_limit, braking), abs(error) / dt), error)
    new_rate = rate + _smaller(_larger(wanted - rate, -step), step)
    landing = error / dt                   # the rate that ends this cycle on the target
    if error > 0.0:                        # would this cycle's rate carry it past the target?
        passes = new_rate > landing
    elif error < 0.0:
        passes = new_rate < landing
    else:
        passes = new_rate != 0.0
    if passes and abs(landing - rate) <= 2.0 * step:
        return target, landing             # lands on the target, at the rate that gets it there
    new_value = value + new_rate * dt      # semi-implicit Euler, as ``braking`` assumes
    if not 0.0 < new_value < 1.0:          # only after a target jump too close to brake for
        new_value = _smaller(_larger(new_value, 0.0), 1.0)
        return new_value, (new_value - value) / dt
    return new_value, new_rate


@jit
def path_look_ahead(margin_time, sigma, sigma_rate, acceleration_limit):
    """The time [s] over which the governor looks a pair's path approach a ahead by its rate ȧ
    (governor.py, "A rising σ"): margin_time [s] while σ rests or falls; while σ rises at
    σ̇ > 0 [1/s] it must first stop rising (σ̇/J more) and reaches σ̂ = min(1, σ + σ̇²/(2J)),
    and a path-driven ȧ grows with σ: (margin_time + σ̇/J)·σ̂/σ, the ratio at most 2."""
    if sigma_rate <= 0.0 or sigma <= 0.0:
        return margin_time
    highest = _smaller(sigma + sigma_rate * sigma_rate / (2.0 * acceleration_limit), 1.0)
    return (margin_time + sigma_rate / acceleration_limit) * _smaller(highest / sigma, 2.0)


class ScaleFollower:
    """A scale in [0, 1] following its target with |rate| ≤ A and |acceleration| ≤ J. After
    ``step``: ``value`` is the one planned for the next cycle, ``rate`` the rate to it."""

    __slots__ = ("value", "rate", "rate_limit", "acceleration_limit")

    def __init__(self, value: float = 1.0, rate_limit: float = RATE_LIMIT,
                 acceleration_limit: float = ACCELERATION_LIMIT):
        self.value, self.rate = float(value), 0.0
        self.rate_limit, self.acceleration_limit = float(rate_limit), float(acceleration_limit)

    def step(self, target: float, dt: float) -> float:
        """Advance by dt [s] toward ``target`` (clipped to [0, 1]); returns the new value."""
        self.value, self.rate = follow(float(self.value), float(self.rate), float(target),
                                       float(dt), self.rate_limit, self.acceleration_limit)
        return self.value
