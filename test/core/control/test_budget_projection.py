"""The per-pair self-motion budget (core/control/budget_projection.py) against an independent
solution of the same quadratic program (scipy's SLSQP), and its properties: every pair within
its budget, a descent direction of the objective, and motion kept where a uniform scale stops."""

import numpy as np
import pytest
from scipy.optimize import minimize

from lwa4_posture_control.core.control.budget_projection import (PROJECTION_SWEEPS, controlled_budgets,
                                                                 project_into_budget)
from lwa4_posture_control.core.safety.controlled_contact import controlled_factor
from lwa4_posture_control.core.safety.self_motion_budget import BUDGET_SHARE, budgeted_scale


def _problem(rng, n=7, k=4):
    """(w_i rows, V_i, a_i, N, g): a rank-3 task's null-space projector, pairs some of which
    the path leaves no budget (a_i > V_i)."""
    J = rng.normal(size=(3, n))
    N = np.eye(n) - np.linalg.pinv(J) @ J
    directions = rng.normal(size=(k, n))
    budgets = rng.uniform(0.2, 1.0, size=k)
    path_speeds = budgets * rng.uniform(-0.5, 1.5, size=k)
    return directions, budgets, path_speeds, N, rng.normal(scale=2.0, size=n)


def _allowed(budgets, path_speeds):
    return BUDGET_SHARE * np.maximum(budgets - np.maximum(path_speeds, 0.0), 0.0)


@pytest.mark.parametrize("seed", range(6))
def test_projection_equals_an_independent_quadratic_program(seed):
    directions, budgets, path_speeds, N, g = _problem(np.random.default_rng(seed))
    out = np.empty_like(g)
    project_into_budget(directions, budgets, path_speeds, N, g, BUDGET_SHARE, PROJECTION_SWEEPS, out)
    allowed = _allowed(budgets, path_speeds)
    # min ‖N(g' − g)‖² over g' = g + N z (what N g' can be) s.t. w_iᵀN g' ≤ c_i
    solution = minimize(lambda z: float((N @ z) @ (N @ z)), np.zeros(g.size),
                        jac=lambda z: 2.0 * N @ (N @ z), method="SLSQP",
                        constraints=[{"type": "ineq", "fun": lambda z: allowed - directions @ (N @ (g + N @ z)),
                                      "jac": lambda z: -directions @ N @ N}],
                        options={"ftol": 1e-14, "maxiter": 500})
    assert solution.success, solution.message
    np.testing.assert_allclose(N @ out, N @ (g + N @ solution.x), atol=1e-6)


@pytest.mark.parametrize("seed", range(6))
def test_within_every_budget_and_a_descent_direction(seed):
    directions, budgets, path_speeds, N, g = _problem(np.random.default_rng(10 + seed))
    for sweeps in (1, PROJECTION_SWEEPS):          # the uniform scale finishes what sweeps leave
        out = np.empty_like(g)
        project_into_budget(directions, budgets, path_speeds, N, g, BUDGET_SHARE, sweeps, out)
        b = directions @ (N @ out)
        assert np.all(b <= _allowed(budgets, path_speeds) + 1e-12)
    # g = −k∇f: f's rate ∇fᵀN g' = −⟨N g, N g'⟩/k ≤ −‖N g'‖²/k (projection onto a convex set ∋ 0)
    assert (N @ g) @ (N @ out) >= (N @ out) @ (N @ out) - 1e-9


def test_keeps_the_motion_away_from_a_pair_without_budget():
    """One pair the path alone holds at its budget (a ≥ V): the uniform scale stops the whole
    self-motion as soon as it approaches that pair at all; the projection removes only the
    approach and keeps the rest."""
    rng = np.random.default_rng(3)
    directions, budgets, path_speeds, N, g = _problem(rng, k=1)
    path_speeds[:] = budgets * 1.2
    if directions[0] @ N @ g <= 0.0:
        g = -g                                       # the objective's g approaches the pair
    assert budgeted_scale(budgets[0], path_speeds[0], directions[0] @ N @ g, BUDGET_SHARE) == 0.0
    out = np.empty_like(g)
    scale = project_into_budget(directions, budgets, path_speeds, N, g, BUDGET_SHARE,
                                PROJECTION_SWEEPS, out)
    assert scale == 1.0                              # one constraint: exact in one sweep
    assert directions[0] @ N @ out == pytest.approx(0.0, abs=1e-12)
    assert np.linalg.norm(N @ out) > 0.1 * np.linalg.norm(N @ g)   # motion kept
    # what is left is N g less its component along N w
    normal = N @ directions[0]
    np.testing.assert_allclose(N @ out, N @ g - (normal @ g) / (normal @ normal) * normal, atol=1e-12)


def test_no_pairs_and_receding_motion_are_left_alone():
    rng = np.random.default_rng(4)
    directions, budgets, path_speeds, N, g = _problem(rng)
    out = np.empty_like(g)
    assert project_into_budget(directions[:0], budgets[:0], path_speeds[:0], N, g, BUDGET_SHARE,
                               PROJECTION_SWEEPS, out) == 1.0
    np.testing.assert_array_equal(out, g)
    receding = -np.sign(directions @ N @ g)[:, None] * directions   # every b_i < 0
    project_into_budget(receding, budgets, path_speeds, N, g, BUDGET_SHARE, PROJECTION_SWEEPS, out)
    np.testing.assert_array_equal(out, g)


def test_governor_budgets_divide_by_the_controlled_factor_of_each_body_points_closest_pair(model, q0):
    """``controlled_budgets``: V_i/κ_b for the approaching pairs within the distance, κ_b the
    controller-aware factor (controlled_contact.controlled_factor) at the closest approaching
    pair of body point b; every other V_i unchanged."""
    rng = np.random.default_rng(8)
    state = model.state(q0, np.zeros(model.n))
    k, n = 6, model.n
    points = state.x + rng.normal(scale=0.05, size=(k, 3))
    jacobians = np.array([state.J + rng.normal(scale=0.05, size=(3, n)) for _ in range(k)])
    centres = points + rng.normal(scale=0.2, size=(k, 3))
    params = np.tile([0.08, 65.0, 4.4, 75e3], (k, 1))
    bodies = np.array([0, 0, 0, 1, 1, 1])
    distances = np.array([0.10, 0.05, 0.20, 0.15, 0.08, 0.40])
    path_speeds = np.array([0.1, -0.1, 0.2, 0.1, 0.3, 0.2])   # pair 1 recedes, pair 5 is beyond
    budgets = rng.uniform(0.2, 0.4, size=k)
    gains = np.array([400.0, 40.0, 50.0])
    out = budgets.copy()
    controlled_budgets(np.ascontiguousarray(state.J), np.ascontiguousarray(state.M_inv), points,
                       jacobians, centres, params, bodies, distances, path_speeds, out, gains, 0.3)

    def factor(i):
        u = (centres[i] - points[i]) / np.linalg.norm(centres[i] - points[i])
        return controlled_factor(state.J, jacobians[i], u, state.M_inv, 4.4, 75e3, *gains)

    kappa = {0: factor(0), 1: factor(4)}            # the closest approaching pair of each body point
    assert kappa[0] > 1.0 and kappa[1] > 1.0, "the scene must have a controlled factor"
    expected = budgets.copy()
    for i in (0, 2, 3, 4):
        expected[i] /= kappa[bodies[i]]
    np.testing.assert_allclose(out, expected, rtol=1e-12)
