"""The self-motion's approach budget: the one rule by which every objective's self-motion
shares the permissible approach speed with the path (ISO/TS 15066 power and force limiting,
docs/speed-governor.md). Not a certified safety function.

At a pair with the budget V = safety_factor·v_max [m/s], the path's approach a = u_cᵀJ_cJ⁺x′
at full path speed and the self-motion's b = u_cᵀJ_cN g [m/s], the self-motion may use only a
share of what the path leaves at full speed:

    s·b ≤ β·max(V − max(a, 0), 0),   β = ``BUDGET_SHARE``

and the largest such s ∈ [0, 1] is its scale (``budgeted_scale``; 1 for b ≤ 0: a receding
self-motion needs no budget). The path has priority: with s at this scale the governor's
σ* = (V − s·b)/a is 1 wherever a ≤ V, and where the path alone exceeds V (a > V) the
self-motion stops. A receding path (a < 0) is not credited to the self-motion: σ may be low
for another pair, and then the path recedes slower than a says.

The strict cap. s follows its target s* with bounded rates (follower.py), so when b grows
faster than s can fall (a self-motion that speeds up toward the person while the path is at
rest, σ = 0 or after the lap), s·b may exceed V although s* did not. So the scale applied in
a cycle is also at most the largest s_N with σ·max(a, 0) + s_N·b ≤ V at every pair within its
acting distance (``capped_scale``; σ the path scaling commanded in that cycle): the commanded
approach speed then stays within V whatever s's follower does, also with the path at rest.

Used by the speed governor for the self-motion scale s* of every constraint row, whatever the
objective (governor.py ``constraint_targets``); ``maximize_pfl_speed`` keeps each pair within
its own budget before the governor sees g* (budget_projection.py). Before, the governor's s* was
min(1, V/b): the self-motion of ``minimize_effective_mass`` could take the whole budget, σ*
fell to 0 and the path stopped while the self-motion drove the arm on toward the person.
"""

from __future__ import annotations

import numpy as np

from ..numerics.jit import jit
from ..numerics.small_linalg import mat_vec
from ..robot.limits import speed_scale

BUDGET_SHARE = 0.5   # β: the self-motion's share of what the path leaves of V at full speed


@jit
def self_motion_budget(budget, path_speed, share):
    """β·max(V − max(a, 0), 0) [m/s]: what the self-motion may use of the budget V [m/s] at a
    pair the path approaches at a [m/s] at full speed (module docstring)."""
    left = budget - (path_speed if path_speed > 0.0 else 0.0)
    return share * left if left > 0.0 else 0.0


@jit
def budgeted_scale(budget, path_speed, self_motion_speed, share):
    """The largest s ∈ [0, 1] with s·b ≤ ``self_motion_budget`` for the self-motion's approach
    b [m/s] (1 for b ≤ 0)."""
    if self_motion_speed <= 0.0:
        return 1.0
    allowed = self_motion_budget(budget, path_speed, share)
    return allowed / self_motion_speed if allowed < self_motion_speed else 1.0


@jit
def capped_scale(scale, budget, path_part, self_motion_speed):
    """min(s, s_N) with s_N the largest scale in [0, 1] for which σ·max(a, 0) + s_N·b ≤ V
    (module docstring, "The strict cap"): ``path_part`` = σ·a [m/s] the path's commanded
    approach, b [m/s] the self-motion's at scale 1, V = ``budget`` [m/s]; s unchanged for b ≤ 0."""
    if self_motion_speed <= 0.0:
        return scale
    left = budget - (path_part if path_part > 0.0 else 0.0)
    if left <= 0.0:
        return 0.0
    allowed = left / self_motion_speed
    return allowed if allowed < scale else scale


@jit
def self_motion_speed_scale(J_pinv, N, sigma, x_prime, g, velocity_limit, fraction):
    """s_q: the largest s ∈ [0, 1] at which σJ⁺x′ + s·N g [rad/s] stays within
    fraction·q̇_max [rad/s] per joint (``limits.speed_scale``, as the controller scales N g;
    J⁺ and N damped as there): the governor's s is at most s_q (governor.py, "The joint
    speeds"), so limits.py need not cut N g from one cycle to the next; 1 with ``fraction`` 0."""
    n = g.shape[0]
    task, null = np.empty(n), np.empty(n)
    mat_vec(J_pinv, x_prime, task)
    for i in range(n):
        task[i] *= sigma
    mat_vec(N, g, null)
    return speed_scale(task, null, velocity_limit, fraction)[0]
