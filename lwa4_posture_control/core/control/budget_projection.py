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
"""

from __future__ import annotations

from ..numerics.jit import jit
from ..numerics.small_linalg import dot, mat_vec
from ..safety.self_motion_budget import budgeted_scale, self_motion_budget

import numpy as np

PROJECTION_SWEEPS = 100   # at most, Hildreth sweeps over the pairs (it stops once a sweep moves nothing)


@jit
def project_into_budget(directions, budgets, path_speeds, N, g, share, sweeps, out):
    """g' of the module docstring into ``out`` (n) [rad/s] for pairs with w_i (rows of
    ``directions``, k×n [m/rad]), V_i (``budgets`` [m/s]), a_i (``path_speeds`` [m/s], the
    path's approach at full speed), the null-space projector N (n×n), the objective's g
    [rad/s] and the share β; returns the uniform scale that was left to apply after
    ``sweeps`` sweeps (1 when the projection alone met every budget)."""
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
        scale = min(scale, budgeted_scale(budgets[i], path_speeds[i], dot(directions[i], moved), share))
    if scale < 1.0:
        for j in range(n):
            out[j] *= scale
    return scale
