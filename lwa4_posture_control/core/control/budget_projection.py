"""The self-motion's approach budget, pair by pair: the closest g to the objective's that keeps
every pair's approach within its own budget (ISO/TS 15066 power and force limiting,
self_motion_budget.py). Not a certified safety function.

At pairs i with w_i = J_iᵀu_i [m/rad], the null-space projector N and the allowed approach
c_i = β·max(V_i − max(a_i, 0), 0) [m/s] (``self_motion_budget.self_motion_budget``), the
self-motion N g approaches pair i at b_i = w_iᵀN g. A uniform scale s·g with s·b_i ≤ c_i
stops the whole self-motion as soon as one pair has no budget left (c_i = 0 where the path
alone uses V_i) and b_i > 0, even if the rest of g moves away from every body point. Instead:

    g' = g − Σ_i λ_i N w_i,   λ = argmin ‖N(g' − g)‖²  s.t.  w_iᵀN g' ≤ c_i,  λ_i ≥ 0

the Euclidean projection of the self-motion N g onto the polyhedron of admissible self-motions
(it contains 0, since c_i ≥ 0). It removes only the components that approach a pair beyond its
budget, so g' is still a descent direction of the objective: with g = −k∇f,
∇fᵀN g' = −⟨N g, N g'⟩/k ≤ −‖N g'‖²/k (the projection onto a convex set containing 0).

Solved by Hildreth's method (coordinate ascent on the dual: one constraint at a time, λ_i ≥ 0
kept), at most ``PROJECTION_SWEEPS`` sweeps; what remains of a violation after them is removed by the
uniform scale of ``self_motion_budget.budgeted_scale`` on g', so the budget holds exactly
whatever the number of sweeps. test/core/control/test_budget_projection.py checks g' against
an independent solution of the same quadratic program (scipy's SLSQP).

The governor's V_i. Within the controller-aware prediction's distance the governor's budget is
safety_factor·v_max/κ (κ ≥ 1, controlled_contact.py), not the ISO one: a self-motion given the
ISO budget where the path nearly uses the governor's would have the governor scale it to rest
(its own uniform rule). ``controlled_budgets`` divides V_i by κ of each body point's closest
approaching pair (the pair the governor's row of that body point holds), for every approaching
pair of that body point within the distance: one κ per body point, not per pair (neighbouring
links toward one body point have nearly the same κ, and a κ costs a few µs).
"""

from __future__ import annotations

import math

import numpy as np

from ..numerics.jit import jit
from ..numerics.small_linalg import dot, mat_vec
from ..safety.controlled_contact import controlled_factor
from ..safety.self_motion_budget import budgeted_scale, self_motion_budget

PROJECTION_SWEEPS = 100   # at most, Hildreth sweeps over the pairs (it stops once a sweep moves nothing)


@jit
def project_into_budget(directions, budgets, path_speeds, N, g, share, sweeps, out, budgeted=None):
    """g' of the module docstring into ``out`` (n) [rad/s] for pairs with w_i (rows of
    ``directions``, k×n [m/rad]), V_i (``budgets`` [m/s]), a_i (``path_speeds`` [m/s], the
    path's approach at full speed), the null-space projector N (n×n), the objective's g
    [rad/s] and the share β, over the pairs with ``budgeted[i]`` (all without it); returns the
    uniform scale that was left to apply after ``sweeps`` sweeps (1 when the projection alone
    met every budget)."""
    k, n = directions.shape
    normals = np.empty((k, n))             # N w_i
    squares = np.empty(k)                  # ‖N w_i‖² = w_iᵀN w_i
    allowed = np.empty(k)
    duals = np.zeros(k)
    moved = np.empty(n)                    # N g'
    mat_vec(N, g, moved)
    for j in range(n):
        out[j] = g[j]
    for i in range(k):
        if budgeted is not None and not budgeted[i]:
            squares[i] = 0.0               # left out: never moved, never scaled for
            continue
        mat_vec(N, directions[i], normals[i])
        squares[i] = dot(directions[i], normals[i])
        allowed[i] = self_motion_budget(budgets[i], path_speeds[i], share)
    for _ in range(sweeps):
        largest = 0.0                      # the largest change of an approach b_i in this sweep
        for i in range(k):
            if not squares[i] > 1e-12:     # a pair the self-motion cannot move
                continue
            step = (dot(directions[i], moved) - allowed[i]) / squares[i]
            if step < -duals[i]:
                step = -duals[i]
            if step == 0.0:
                continue
            duals[i] += step
            largest = max(largest, abs(step) * squares[i])
            for j in range(n):
                moved[j] -= step * normals[i, j]
                out[j] -= step * normals[i, j]
        if largest <= 1e-14:               # m/s: converged
            break
    scale = 1.0
    for i in range(k):
        if budgeted is None or budgeted[i]:
            scale = min(scale, budgeted_scale(budgets[i], path_speeds[i], dot(directions[i], moved), share))
    if scale < 1.0:
        for j in range(n):
            out[j] *= scale
    return scale


@jit
def controlled_budgets(J, M_inv, points, jacobians, centres, params, bodies, distances,
                       path_speeds, budgets, gains, within):
    """V_i/κ_b in ``budgets`` (in place, k pairs) for the pairs with a_i > 0 and d_i ≤ ``within``
    [m], κ_b = max(1, κ) at the closest such pair of the pair's body point ``bodies[i]`` (module
    docstring); J: the tip Jacobian, M⁻¹, the pairs' points, Jacobians (k×3×n) and the body
    points' centres in one frame; params: ``pfl_speed.NearPairs.params`` (m_H [kg] in column
    2, k [N/m] in 3); gains: K_p, K_v, K_N."""
    k = points.shape[0]
    count = 0
    for i in range(k):
        count = max(count, bodies[i] + 1)
    closest = np.full(count, -1)
    for i in range(k):
        if path_speeds[i] > 0.0 and distances[i] <= within:
            b = bodies[i]
            if closest[b] < 0 or distances[i] < distances[closest[b]]:
                closest[b] = i
    factors = np.ones(count)
    unit = np.empty(3)
    for b in range(count):
        i = closest[b]
        if i < 0:
            continue
        gap = 0.0
        for c in range(3):
            unit[c] = centres[i, c] - points[i, c]
            gap += unit[c] * unit[c]
        gap = math.sqrt(gap)
        for c in range(3):
            unit[c] /= gap
        factors[b] = controlled_factor(J, jacobians[i], unit, M_inv, params[i, 2], params[i, 3],
                                       gains[0], gains[1], gains[2])
    for i in range(k):
        if path_speeds[i] > 0.0 and distances[i] <= within:
            budgets[i] /= factors[bodies[i]]
