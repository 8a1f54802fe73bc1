"""The speed governor's mathematics (core/safety/governor.py), each against an independent computation:
the follower's bounds and stopping time by simulation, the approach speeds by numpy's
pseudo-inverse, the scaled reference by finite differences of x_d(τ(t))."""

import math

import numpy as np
import pytest

from lwa4_posture_control.core.control.config import ControllerConfig
from lwa4_posture_control.core.safety.governor import (ACCELERATION_LIMIT, FAR, LIMITED,
                                                       NO_PERSON, RATE_LIMIT, STALE,
                                                       GovernorSettings, ScaleFollower,
                                                       SpeedGovernor, approach_speeds,
                                                       entry_time, scaled_reference, stop_time,
                                                       stopping_distance)
from lwa4_posture_control.core.safety.person import (NO_PERSON as PERSON_NONE, PERSON_FRESH,
                                                     PERSON_STALE)
from lwa4_posture_control.core.control.trajectory import ClosedCurve
from lwa4_posture_control.errors import InvalidInput

DT = 1e-3


def _follow(follower, targets):
    values, rates = [], []
    for target in targets:
        follower.step(target, DT)
        values.append(follower.value)
        rates.append(follower.rate)
    return np.array(values), np.array(rates)


def test_follower_keeps_its_rate_and_acceleration_bounds_and_reaches_the_target():
    rng = np.random.default_rng(1)
    targets = np.repeat(rng.uniform(-0.2, 1.2, 40), 500)     # jumps, some outside [0, 1]
    values, rates = _follow(ScaleFollower(), targets)
    assert values.min() >= 0.0 and values.max() <= 1.0
    assert np.abs(rates).max() <= RATE_LIMIT + 1e-12
    # the rate is the true one: σ moves by σ̇·dt each cycle, landings included (a rate of 0
    # while σ moves would drop σ̇x′ from the reference's acceleration)
    assert np.allclose(np.diff(np.concatenate(([1.0], values))), rates * DT, rtol=0, atol=1e-15)
    accelerations = np.diff(np.concatenate(([0.0], rates))) / DT
    # |σ̈| ≤ J, except on the two cycles of a landing on the target, or on a bound 0/1 after a
    # target jump too late to brake for (module docstring)
    over = np.abs(accelerations) > ACCELERATION_LIMIT * (1 + 1e-9)
    assert np.abs(accelerations).max() <= 2 * ACCELERATION_LIMIT * (1 + 1e-9)
    clipped = np.clip(targets, 0, 1)
    landed = (values == clipped) | (values == 0.0) | (values == 1.0)
    just_landed = landed | np.concatenate(([False], landed[:-1]))
    assert np.all(just_landed[over]) and over.mean() < 0.01
    ends = np.flatnonzero(np.diff(targets) != 0)              # the sample before each jump
    settled = np.abs(values[ends] - np.clip(targets[ends], 0, 1))
    assert settled.max() < 1e-9                               # 0.5 s > stop_time(1) = 0.35 s


def test_stop_time_and_stopping_distance_match_a_simulated_stop():
    follower = ScaleFollower(1.0)
    values, _ = _follow(follower, np.zeros(2000))
    reached = int(np.argmax(values <= 1e-6)) + 1
    assert reached * DT == pytest.approx(stop_time(1.0), abs=3 * DT)
    # distance closed at 1 m/s approach speed while σ falls: ∫σ dt (σ = 1 for the first cycle)
    closed = DT * (1.0 + values[:reached].sum())
    assert closed == pytest.approx(stopping_distance(1.0, DT), abs=2 * DT)
    for change in (0.05, 0.75):                                # short (no cruise) and long stops
        values, _ = _follow(ScaleFollower(1.0), np.full(2000, 1.0 - change))
        reached = int(np.argmax(values <= 1.0 - change + 1e-6)) + 1
        assert reached * DT == pytest.approx(stop_time(change), abs=3 * DT)


def test_entry_time_is_the_longest_fall_to_a_target_by_simulation():
    """entry_time: the most ∫σ dt that σ takes to fall from 1 to any σ* (``acting_distance``'s
    margin), against the follower simulated for falls to 200 targets."""
    longest = 0.0
    for target in np.linspace(0.0, 0.995, 200):
        values, _ = _follow(ScaleFollower(1.0), np.full(400, target))
        reached = int(np.argmax(values <= target + 1e-12)) + 1
        longest = max(longest, DT * (1.0 + values[:reached - 1].sum()))   # σ = 1 the first cycle
    assert entry_time() == pytest.approx(longest, abs=2 * DT)
    assert entry_time() >= longest - DT and entry_time() > 0.5 * stop_time(1.0)


def test_approach_speeds_agree_with_numpys_pseudo_inverse(model, q0):
    rng = np.random.default_rng(2)
    for _ in range(5):
        state = model.state(q0 + rng.normal(scale=0.2, size=7), np.zeros(7))
        J = np.array(state.J)
        J_c, u_c = rng.normal(size=(3, 7)), rng.normal(size=3)
        x_prime, g = rng.normal(size=3), rng.normal(size=7)
        a, b = approach_speeds(J, 0.0, 0.0, J_c, u_c, x_prime, g)
        w = J_c.T @ u_c
        J_pinv = np.linalg.pinv(J)
        assert a == pytest.approx(w @ J_pinv @ x_prime, rel=1e-9, abs=1e-12)
        assert b == pytest.approx(w @ (np.eye(7) - J_pinv @ J) @ g, rel=1e-9, abs=1e-12)


def test_scaled_reference_is_the_time_derivative_of_the_path_sampled_at_tau():
    curve = ClosedCurve(np.zeros(3), (0.08, 0.08, -0.04), 10.0)

    def sigma(t):
        return 0.6 + 0.3 * math.sin(3.0 * t)

    def tau(t):   # ∫σ dt in closed form
        return 0.6 * t + 0.1 * (1.0 - math.cos(3.0 * t))

    h = 1e-5
    for t in (1.0, 3.3, 6.1):
        x, x1, x2 = curve.sample(tau(t))
        sigma_rate = 0.9 * math.cos(3.0 * t)
        _, xd, xdd = scaled_reference(sigma(t), sigma_rate, x, x1, x2)
        plus, minus = curve.sample(tau(t + h))[0], curve.sample(tau(t - h))[0]
        assert np.allclose(xd, (plus - minus) / (2 * h), atol=1e-8)
        assert np.allclose(xdd, (plus - 2 * x + minus) / h ** 2, atol=1e-4)


def test_a_followed_target_moving_slowly_is_followed_at_its_own_rate():
    """A target that moves less than J·dt² per cycle: σ follows it with σ̇ equal to its rate
    (the follower must not land on it with σ̇ = 0 every cycle, σ moving all the same)."""
    t = np.arange(4000) * DT
    targets = 0.7 + 0.02 * t                                   # 0.02 /s
    values, rates = _follow(ScaleFollower(0.7), targets)
    assert np.allclose(rates[100:], 0.02, rtol=1e-9)
    assert np.all(values[100:] <= targets[100:] + 1e-15)


def _governed_reference(curve, targets, start):
    """Per cycle of ``SpeedGovernor.update`` following ``targets``, τ = ``start`` [s] + the
    governed path time from ``advance`` as the session takes it: τ, x_d, ẋ_d, ẍ_d, σ, σ̇, and the reference's jerk bound in the cycle,
    d³x_d/dt³ = σ³x‴ + 3σσ̇x″ (σ̈ = 0 within a cycle), with x‴ by central differences of x″."""
    governor = SpeedGovernor(GovernorSettings("iso_ts_15066"))
    contact, h = _Contact(0.1, 1.0), 1e-5
    rows = []
    for k, target in enumerate(targets):
        governor.advance(k * DT)
        tau = start + k * DT - governor.lag
        x, x1, x2 = curve.sample(tau)
        x3 = (curve.sample(tau + h)[2] - curve.sample(tau - h)[2]) / (2 * h)
        a = 0.8 * contact.permissible_speed / target if target < 1.0 else 0.0   # σ* = target
        cycle = governor.update(DT, tau, PERSON_FRESH, [(contact, a, 0.0)])
        sigma, sigma_rate = cycle.speed_scaling, cycle.speed_scaling_rate
        _, xd, xdd = scaled_reference(sigma, sigma_rate, x, x1, x2)
        jerk = sigma ** 3 * np.abs(x3).max() + 3 * sigma * abs(sigma_rate) * np.abs(x2).max()
        rows.append((tau, x, xd, xdd, sigma, sigma_rate, jerk))
    return [np.array(column) for column in zip(*rows)]


def test_the_governed_reference_is_one_curve_with_the_derivatives_it_commands():
    """Braking hard (σ* 1 → 0.3), then a slowly rising target: x_d, ẋ_d, ẍ_d of every cycle
    are the value and derivatives of one curve x(τ(t)), σ linear in t within each cycle at the
    commanded σ̇, τ = ∫σ dt. Checked by finite differences over each cycle as a 1 kHz loop
    applies them (ẍ_d held over the cycle): what is left is the curve's own jerk term, ≤ jerk
    ·dt²/2 in ẋ_d and jerk·dt³/6 in x_d — not the up to J·dt²·|x′| (≈ 6e-5 m/s here) that a
    σ̇ lagging by one cycle, or reported as 0 while σ moves, leaves in ẋ_d per cycle."""
    curve = ClosedCurve(np.zeros(3), (0.04, 0.2, -0.02), 10.0)   # the wide lap, from mid-lap
    t = np.arange(3000) * DT
    targets = np.where(t < 0.8, 1.0, np.where(t < 1.6, 0.3, 0.3 + 0.05 * (t - 1.6)))
    tau, x, xd, xdd, sigma, sigma_rate, jerk = _governed_reference(curve, targets, 3.0)
    assert sigma.min() < 0.31 and np.abs(sigma_rate).max() == pytest.approx(RATE_LIMIT)
    assert np.all(sigma_rate[t > 1.8] > 0.0)                 # following the rising target
    assert np.allclose(np.diff(tau), 0.5 * (sigma[:-1] + sigma[1:]) * DT, rtol=0, atol=1e-12)
    assert np.allclose(np.diff(sigma), sigma_rate[:-1] * DT, rtol=0, atol=1e-15)
    position = np.abs(x[1:] - x[:-1] - xd[:-1] * DT - 0.5 * xdd[:-1] * DT ** 2).max(axis=1)
    velocity = np.abs(xd[1:] - xd[:-1] - xdd[:-1] * DT).max(axis=1)
    bound = 1.05 * np.maximum(jerk[:-1], jerk[1:])           # the jerk over the cycle
    assert np.all(position <= bound * DT ** 3 / 6 + 1e-15)
    assert np.all(velocity <= bound * DT ** 2 / 2 + 1e-15)
    assert np.abs(xd).max() * ACCELERATION_LIMIT * DT ** 2 > 5 * velocity.max()


class _Contact:
    def __init__(self, distance, permissible_speed):
        self.distance, self.permissible_speed = distance, permissible_speed


def test_targets_follow_the_rules_of_the_module_docstring():
    governor = SpeedGovernor(GovernorSettings("iso_ts_15066", 0.8, 0.3, 0.25))
    near = _Contact(0.1, 0.2)                                  # budget V = 0.16 m/s

    def targets(status, a=0.0, b=0.0, contact=near):
        return governor.targets(status, [] if contact is None else [(contact, a, b)])

    assert targets(PERSON_NONE, contact=None)[:3] == (1.0, 1.0, NO_PERSON)
    # beyond pfl_distance a pair binds within its acting distance, 0.3 m + v₁·(entry_time + dt)
    margin_time = entry_time() + 1e-3
    assert margin_time == pytest.approx(0.073)
    assert targets(PERSON_FRESH, 0.1, 0.0, _Contact(0.3 + 0.1 * margin_time + 1e-6, 0.2))[:3] == (1.0, 1.0, FAR)
    # it binds before the zone; the reason (and V) say where it is: beyond pfl_distance
    sigma, s, reason, budget = targets(PERSON_FRESH, 0.32, 0.0, _Contact(0.3 + 0.32 * margin_time - 1e-6, 0.2))
    assert (sigma, s, reason) == (pytest.approx(0.5), 1.0, FAR) and math.isnan(budget)
    assert targets(PERSON_FRESH, contact=None)[:3] == (1.0, 1.0, FAR)
    sigma, s, reason, budget = targets(PERSON_FRESH, 0.32)
    assert (sigma, s, reason) == (pytest.approx(0.5), 1.0, LIMITED) and budget == pytest.approx(0.16)
    # a receding path is not limited; a receding self-motion is not credited to the path
    assert targets(PERSON_FRESH, -0.5)[0] == 1.0
    assert targets(PERSON_FRESH, 0.32, -0.1)[0] == pytest.approx(0.5)
    # an approaching self-motion is charged at the scale it has (s = 1 here) ...
    assert targets(PERSON_FRESH, 0.32, 0.08)[0] == pytest.approx(0.25)
    # ... and gets half of what the path leaves of V at full speed: none where a > V
    sigma, s, _, _ = targets(PERSON_FRESH, 0.32, 0.32)
    assert s == 0.0 and sigma == 0.0
    sigma, s, _, _ = targets(PERSON_FRESH, 0.08, 0.32)      # 0.5·(0.16 − 0.08)/0.32
    assert s == pytest.approx(0.125) and sigma == 0.0       # s is still 1: charged at 1
    governor.self_motion.value = 0.125
    assert targets(PERSON_FRESH, 0.08, 0.32)[:2] == (1.0, pytest.approx(0.125))   # the path first
    # a receding path is not credited to the self-motion: 0.5·0.16/0.32
    assert targets(PERSON_FRESH, -0.2, 0.32)[1] == pytest.approx(0.25)
    governor.self_motion.value = 1.0
    # stale: stale_scaling, but never more than what was held when the input went stale
    assert targets(PERSON_STALE, contact=None)[:3] == (0.25, 0.25, STALE)
    governor.path.value = 0.1
    targets(PERSON_FRESH, 0.32)                                # fresh again: forget the ceiling
    assert targets(PERSON_STALE, contact=None)[0] == pytest.approx(0.1)


def test_targets_are_the_smallest_over_the_constraints_near_the_person():
    governor = SpeedGovernor(GovernorSettings("iso_ts_15066", 0.8, 0.3, 0.25))
    closest, neighbour, far = _Contact(0.10, 0.2), _Contact(0.12, 0.1), _Contact(0.5, 0.01)
    sigma, _, reason, budget = governor.targets(PERSON_FRESH, [(closest, 0.32, 0.0),
                                                               (neighbour, 0.32, 0.0),
                                                               (far, 2.0, 0.0)])
    # the neighbour binds (0.08/0.32); the far pair is ignored; V reported is the closest pair's
    assert sigma == pytest.approx(0.25) and reason == LIMITED and budget == pytest.approx(0.16)


def test_path_time_integrates_sigma():
    governor = SpeedGovernor(GovernorSettings("iso_ts_15066"))
    governor.path.value = 0.5
    for k in range(1001):
        governor.advance(k * DT)
    assert governor.lag == pytest.approx(0.5, abs=1e-12)       # 1 s at σ = 0.5: τ lags 0.5 s


@pytest.mark.parametrize("changes, message", [
    ({"speed_governor": "fast"}, "speed_governor must be one of off, iso_ts_15066"),
    ({"safety_factor": 0.0}, "safety_factor must be a finite number in (0, 1]"),
    ({"safety_factor": 1.2}, "safety_factor"),
    ({"pfl_distance": -0.1}, "pfl_distance must be a finite number >= 0"),
    ({"pfl_distance": float("inf")}, "pfl_distance"),
    ({"stale_scaling": 1.5}, "stale_scaling must be a finite number in [0, 1]"),
    ({"stale_scaling": "slow"}, "stale_scaling must be a number"),
])
def test_invalid_settings_are_refused_with_the_parameter_named(changes, message):
    with pytest.raises(InvalidInput, match=message.replace("(", r"\(").replace(")", r"\)")
                       .replace("[", r"\[").replace("]", r"\]")):
        ControllerConfig.from_parameters(changes)


def test_packaged_defaults_keep_the_governor_off():
    config = ControllerConfig.from_parameters({})
    assert config.governor == GovernorSettings()
    assert config.speed_governor == "off" and not config.governor.active
