"""The governor's two rules for the strict bound on fast arms (governor.py, "The strict cap" and
"A rising σ"; docs/speed-governor.md), checked by simulating the governor's own followers
against a pair whose approach speeds change as a fast arm's do:

- the strict cap: with the path at rest (σ = 0, or a = 0 after the lap) a self-motion whose
  b grows faster than s can fall (b ×16 in 0.1 s: the Panda's minimize_effective_mass after
  the lap) keeps the commanded σa + s·b within V at every cycle; without the cap (the
  follower's s alone) it does not;
- a rising σ: a pair whose a turns from receding to approaching at a rate per PATH time
  (the hand sliding past a face) while σ rises (a neighbour released it) keeps σa ≤ V within
  the tolerance when a's rate is looked ahead over path_look_ahead; with the plain
  margin_time it does not (1.2·V).
Each property is the inequality itself, evaluated on the simulated σ, s and a, b."""

import math

import numpy as np
import pytest

from lwa4_posture_control.core.safety.contact import Contact
from lwa4_posture_control.core.safety.follower import ACCELERATION_LIMIT, entry_time
from lwa4_posture_control.core.safety.governor import (BOUND_TOLERANCE, GovernorSettings,
                                                       SpeedGovernor, path_look_ahead,
                                                       strict_scale, C_ACTIVE, C_DISTANCE,
                                                       C_PATH_SPEED, C_PERMISSIBLE_SPEED,
                                                       C_SELF_MOTION_SPEED, COLUMNS)
from lwa4_posture_control.core.safety.person import PERSON_FRESH
from lwa4_posture_control.core.safety.self_motion_budget import capped_scale

DT = 1e-3
V_MAX = 0.2                       # m/s, a face's permissible speed of the order the suites see
SETTINGS = GovernorSettings(mode="iso_ts_15066")
V = SETTINGS.safety_factor * V_MAX


class _Pair:
    """The ``Contact`` fields the governor reads (distance, v_max)."""

    def __init__(self, distance=0.2, permissible_speed=V_MAX):
        self.distance, self.permissible_speed = distance, permissible_speed


def _rates(history, key, a, b):
    """ȧ, ḃ [m/s²] over the last cycle, as governed_cycle measures them (0 for a new pair)."""
    before = history.get(key)
    history[key] = (a, b)
    return (0.0, 0.0) if before is None else ((a - before[0]) / DT, (b - before[1]) / DT)


def test_the_capped_scale_is_the_largest_within_what_the_path_leaves():
    rng = np.random.default_rng(5)
    grid = np.linspace(0.0, 1.0, 20001)
    for scale, budget, path_part, b in zip(rng.uniform(0, 1, 300), rng.uniform(0.01, 1, 300),
                                           rng.uniform(-0.5, 1.0, 300), rng.uniform(-1, 3, 300)):
        capped = capped_scale(scale, budget, path_part, b)
        feasible = grid[(grid <= scale) & (max(path_part, 0.0) + grid * b <= budget + 1e-12)]
        want = scale if b <= 0.0 else (feasible.max() if feasible.size else 0.0)   # b ≤ 0: no cap
        assert capped == pytest.approx(want, abs=1e-4)


def _self_motion_run(cap: bool, path_scaling: float, a: float):
    """s and the commanded σa + s·b of a pair whose b grows from 0.06 to 0.98 m/s in 0.1 s (the
    Panda's after the lap), the path held at σ = ``path_scaling`` with approach a [m/s]."""
    governor = SpeedGovernor(SETTINGS)
    governor.path.value = path_scaling
    history, predicted = {}, []
    for k in range(300):
        b = 0.06 + 0.92 * min(max((k - 100) / 100.0, 0.0), 1.0)
        constraint = (_Pair(), a, b, *_rates(history, 0, a, b))
        if not cap:                                   # the follower's s alone, as before
            s = governor.self_motion.value
            governor.self_motion.step(governor.targets(PERSON_FRESH, [constraint], DT)[1], DT)
            governor.path.value = path_scaling
        else:
            state = governor.update(DT, 0.0, PERSON_FRESH, [constraint])
            s = state.self_motion_scale
            governor.path.value, governor.path.rate = path_scaling, 0.0
        predicted.append(path_scaling * a + s * b)
    return np.array(predicted)


@pytest.mark.parametrize("path_scaling, a", [(0.0, 0.0), (0.0, -0.2), (0.4, 0.1)])
def test_the_strict_cap_keeps_the_commanded_approach_within_v_with_the_path_at_rest(path_scaling, a):
    capped, follower_only = (_self_motion_run(cap, path_scaling, a) for cap in (True, False))
    assert follower_only.max() > 1.05 * V         # the case fails without the cap
    assert capped.max() <= V * (1.0 + 1e-12)
    assert capped.max() == pytest.approx(V, rel=1e-9)      # while it binds, s = s_N, not 0


def test_strict_scale_takes_every_row_within_its_acting_distance():
    rows = np.zeros((3, COLUMNS))
    for i, (d, a, b) in enumerate(((0.2, 0.1, 0.5), (0.25, 0.0, 2.0), (2.0, 0.0, 5.0))):
        rows[i, [C_ACTIVE, C_DISTANCE, C_PERMISSIBLE_SPEED, C_PATH_SPEED, C_SELF_MOTION_SPEED]] = (
            1.0, d, V_MAX, a, b)
    margin = entry_time() + DT
    sigma = 0.5
    want = min(1.0, (V - sigma * 0.1) / 0.5, V / 2.0)      # the third row is 2 m away: not within
    assert strict_scale(rows, SETTINGS.safety_factor, SETTINGS.pfl_distance, 1.0, sigma, margin) == \
        pytest.approx(want, rel=1e-12)


def _rising_run(look_ahead: bool):
    """The max of σa/V while σ rises: a neighbour that recedes releases σ* from 0.55 to 0.95
    over 40 ms (its constraint V/a_2 rising), while the closest pair's a turns from receding
    (−0.6 m/s) to approaching at 9 m/s² per path time, as the Panda's hand sliding past the
    face (a(τ) = −0.6 + 9τ); V = 0.16 m/s."""
    governor = SpeedGovernor(SETTINGS)
    governor.path.value, governor.path.rate = 0.55, 4.0
    history, tau, worst = {}, 0.0, 0.0
    for k in range(400):
        a = -0.6 + 9.0 * tau
        released = 0.55 + 0.4 * min(k * DT / 0.04, 1.0)
        worst = max(worst, governor.path.value * a / V)
        rate_a, rate_b = _rates(history, 0, a, 0.0)
        if not look_ahead:      # the margin of a σ at rest: rates looked ahead over margin_time
            margin = entry_time() + DT
            rate_a *= margin / path_look_ahead(margin, governor.path.value, governor.path.rate,
                                               ACCELERATION_LIMIT)
        sigma_before = governor.path.value
        governor.update(DT, tau, PERSON_FRESH, [(_Pair(), a, 0.0, rate_a, rate_b),
                                                (_Pair(0.25), V / released, 0.0, 0.0, 0.0)])
        tau += 0.5 * (sigma_before + governor.path.value) * DT
    return worst


def test_a_rising_sigma_looks_ahead_long_enough_for_a_turning_pair():
    assert _rising_run(look_ahead=False) > 1.0 + BOUND_TOLERANCE     # the case fails without it
    assert _rising_run(look_ahead=True) <= 1.0 + BOUND_TOLERANCE


def test_the_look_ahead_of_a_rising_sigma():
    margin = entry_time() + DT
    assert path_look_ahead(margin, 0.7, 0.0, ACCELERATION_LIMIT) == margin
    assert path_look_ahead(margin, 0.7, -3.0, ACCELERATION_LIMIT) == margin
    rate = 8.0
    highest = min(0.7 + rate ** 2 / (2 * ACCELERATION_LIMIT), 1.0)
    assert path_look_ahead(margin, 0.7, rate, ACCELERATION_LIMIT) == pytest.approx(
        (margin + rate / ACCELERATION_LIMIT) * highest / 0.7, rel=1e-12)
    assert math.isfinite(path_look_ahead(margin, 1e-9, 10.0, ACCELERATION_LIMIT))   # ratio ≤ 2
