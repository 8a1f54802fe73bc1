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
                                                       scaled_reference, stop_time,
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
    accelerations = np.diff(np.concatenate(([0.0], rates))) / DT
    # |σ̈| ≤ J, except on the cycle that lands on the target or on a bound 0/1 after a target
    # jump too late to brake for (≤ 2J there, module docstring)
    over = np.abs(accelerations) > ACCELERATION_LIMIT * (1 + 1e-9)
    assert np.abs(accelerations).max() <= 2 * ACCELERATION_LIMIT
    landed = (values == np.clip(targets, 0, 1)) | (values == 0.0) | (values == 1.0)
    assert np.all(landed[over]) and np.all(rates[over] == 0.0) and over.mean() < 0.01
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


class _Contact:
    def __init__(self, distance, permissible_speed):
        self.distance, self.permissible_speed = distance, permissible_speed


def test_targets_follow_the_rules_of_the_module_docstring():
    governor = SpeedGovernor(GovernorSettings("iso_ts_15066", 0.8, 0.3, 0.25))
    near = _Contact(0.1, 0.2)                                  # budget V = 0.16 m/s

    def targets(status, a=0.0, b=0.0, contact=near):
        return governor.targets(status, [] if contact is None else [(contact, a, b)])

    assert targets(PERSON_NONE, contact=None)[:3] == (1.0, 1.0, NO_PERSON)
    assert targets(PERSON_FRESH, 1.0, 1.0, _Contact(0.31, 0.2))[:3] == (1.0, 1.0, FAR)
    assert targets(PERSON_FRESH, contact=None)[:3] == (1.0, 1.0, FAR)
    sigma, s, reason, budget = targets(PERSON_FRESH, 0.32)
    assert (sigma, s, reason) == (pytest.approx(0.5), 1.0, LIMITED) and budget == pytest.approx(0.16)
    # a receding path is not limited; a receding self-motion is not credited to the path
    assert targets(PERSON_FRESH, -0.5)[0] == 1.0
    assert targets(PERSON_FRESH, 0.32, -0.1)[0] == pytest.approx(0.5)
    # an approaching self-motion takes its share; beyond the budget it is scaled itself
    assert targets(PERSON_FRESH, 0.32, 0.08)[0] == pytest.approx(0.25)
    sigma, s, _, _ = targets(PERSON_FRESH, 0.32, 0.32)
    assert s == pytest.approx(0.5) and sigma == 0.0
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
                                                               (far, 10.0, 0.0)])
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
