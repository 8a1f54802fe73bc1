"""The self-motion's approach budget (core/safety/self_motion_budget.py): s·b within the share of
what the path leaves of V, the largest such s, and what the governor's targets make of it
(the path keeps full speed where a ≤ V once s is at its target), checked against a direct
search over s and against the prediction σa + s·b."""

import numpy as np
import pytest

from lwa4_posture_control.core.safety.governor import (C_ACTIVE, C_DISTANCE, C_PATH_SPEED,
                                                       C_PERMISSIBLE_SPEED, C_SELF_MOTION_SPEED,
                                                       COLUMNS, constraint_targets)
from lwa4_posture_control.core.safety.self_motion_budget import (BUDGET_SHARE, budgeted_scale,
                                                                 self_motion_budget,
                                                                 self_motion_speed_scale)


def _cases(count=400, seed=3):
    rng = np.random.default_rng(seed)
    return zip(rng.uniform(0.01, 1.0, count), rng.uniform(-1.5, 1.5, count),
               rng.uniform(-1.0, 2.0, count))


def test_the_scale_is_the_largest_within_the_budget():
    grid = np.linspace(0.0, 1.0, 100001)
    for budget, a, b in _cases():
        s = budgeted_scale(budget, a, b, BUDGET_SHARE)
        allowed = BUDGET_SHARE * max(budget - max(a, 0.0), 0.0)   # written out, not the kernel's
        assert self_motion_budget(budget, a, BUDGET_SHARE) == pytest.approx(allowed, abs=1e-15)
        feasible = grid[grid * b <= allowed + 1e-12]                # direct search over s
        assert 0.0 <= s <= 1.0
        assert s * b <= allowed + 1e-12
        assert s == pytest.approx(feasible.max(), abs=2e-5)


def test_with_s_at_its_target_the_path_keeps_full_speed_where_it_alone_is_within_v():
    for budget, a, b in _cases():
        rows = np.zeros((1, COLUMNS))
        rows[0, [C_ACTIVE, C_DISTANCE, C_PERMISSIBLE_SPEED, C_PATH_SPEED, C_SELF_MOTION_SPEED]] = (
            1.0, 0.1, budget / 0.8, a, b)
        _, s_target = constraint_targets(rows, 0.8, 0.3, 1.0, 0.0, 1.0, 0.0, 250.0)
        sigma, s_again = constraint_targets(rows, 0.8, 0.3, s_target, 0.0, 1.0, 0.0, 250.0)
        assert s_again == s_target
        if a <= budget:
            assert sigma == 1.0
        # the prediction σa + s·b (a receding self-motion not credited) stays within V
        assert sigma * a + s_target * max(b, 0.0) <= budget * (1.0 + 1e-12)


def test_the_joint_speed_scale_is_the_largest_within_the_joint_limits():
    """s_q (governor, "The joint speeds") against a direct search over s of
    |σJ⁺x′ + s·N g| ≤ f·q̇_max per joint, J⁺ and N from numpy (undamped, J well conditioned)."""
    rng = np.random.default_rng(5)
    grid = np.linspace(0.0, 1.0, 20001)
    capped = 0
    for _ in range(200):
        J = rng.normal(size=(3, 7))
        J_pinv = np.linalg.pinv(J)
        N = np.eye(7) - J_pinv @ J
        sigma, x_prime, g = rng.uniform(0, 1), rng.normal(scale=0.2, size=3), rng.normal(scale=2.0, size=7)
        limit, fraction = rng.uniform(1.0, 3.0, size=7), 0.9
        s_q = self_motion_speed_scale(J_pinv, N, sigma, x_prime, g, limit, fraction)
        speeds = np.abs(sigma * J_pinv @ x_prime + grid[:, None] * (N @ g)[None, :])
        within = np.all(speeds <= fraction * limit + 1e-12, axis=1)
        if not within[0]:                      # the path alone beyond the limits: s stops
            assert s_q == 0.0
            continue
        largest = grid[np.argmin(within)] if not within.all() else 1.0   # first s outside
        assert largest - 1e-4 <= s_q <= largest + 1e-12
        capped += s_q < 1.0
    assert capped > 50
    assert self_motion_speed_scale(J_pinv, N, 1.0, x_prime, 100 * g, limit, 0.0) == 1.0   # off
