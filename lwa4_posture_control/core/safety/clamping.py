"""Quasi-static (clamping) contact in ISO/TS 15066 units (docs/clamping.md): the largest force
the arm can press with at a contact point under its joint effort limits, to compare with the
body region's quasi-static limit F_s.

A computed-torque arm that is blocked raises its torques until they saturate, so the force a
clamped body part can receive at the contact point p_c along u_c is

    F_clamp = max F ≥ 0  s.t.  |g_i(q) + w_i F| ≤ τ_max,i  for every joint i,   w = J_cᵀu_c [m]

(static equilibrium τ = g(q) + J_cᵀ(F u_c): the person pushes back with −F u_c). Each joint
with |w_i| > MIN_LEVER confines F to an interval, lo_i ≤ F ≤ hi_i with

    hi_i = (τ_max,i − sign(w_i)·g_i)/|w_i|,   lo_i = (−τ_max,i − sign(w_i)·g_i)/|w_i|   [N]

and a joint with w_i ≈ 0 needs |g_i| ≤ τ_max,i whatever F. So F_clamp = min_i hi_i whenever
max(0, max_i lo_i) ≤ min_i hi_i: with gravity within the limits (lo_i ≤ 0) this is the closed
form min_i (τ_max,i − sign(w_i)·g_i)/|w_i|.

Edge cases, each stated here and tested against the LP (test/core/safety/test_clamping.py):
    - gravity alone beyond a limit that a push along u_c relieves (lo_i > 0: the arm leans on
      the person): the LP is feasible and F_clamp is its maximum as above — the person then
      carries at least max_i lo_i, and the figure does not understate what a clamped body part
      can receive;
    - no static equilibrium at any F ≥ 0 (gravity beyond a limit of a joint that the contact
      cannot relieve, or the intervals do not meet): the LP is infeasible and F_clamp = 0 —
      the arm cannot be held still in that posture, so there is no quasi-static (clamping)
      contact to speak of; its drives saturate and it moves, which the transient figures
      (v_c, m_R, F) describe;
    - no joint carries the force (|w_i| ≤ MIN_LEVER for all i: u_c along the structure's
      bearings): the effort limits do not bound it, F_clamp = ∞.

Assumptions: quasi-static (q̇ = q̈ = 0; no friction, no gear back-drive torque), the model's
(URDF) effort limits as the drives' torque limits, a point contact at p_c with the force along
u_c, the arm's own mass only (no payload). An estimate in simulation, not a certified safety
function.

Public API: ``clamping_force(w, gravity, effort)`` (the compiled kernel, floats in, a float
out; the contact kernel calls it), ``clamping_force_at(model, q, jacobian, direction)``
(validated inputs, g(q) from Pinocchio, the model's effort limits).
"""

from __future__ import annotations

import math

import numpy as np

from ...errors import InvalidInput
from ..numerics.jit import jit
from ..robot.model import as_vector

#: |w_i| [m] at or below which joint i does not carry a force along u_c
MIN_LEVER = 1e-9
#: summaries print an F_clamp above this many times the region's F_s as "unbounded": where the
#: lever w = J_cᵀu_c nearly vanishes (far from the person, u_c along the structure) the effort
#: limits bound the figure only at 10³–10⁶ N, which says no more than "the drives do not limit
#: it" and would only make the column unreadable; the value stays in the logs and metrics
UNBOUNDED_FACTOR = 10.0


@jit
def clamping_force(w, gravity, effort):
    """F_clamp [N] for lever arms w = J_cᵀu_c (n,) [m], gravity torques g(q) (n,) [N·m] and
    effort limits τ_max (n,) [N·m]: the maximum of the LP in the module docstring; 0 when it
    is infeasible, ∞ when no joint carries the force."""
    low, high = 0.0, math.inf
    for i in range(w.shape[0]):
        lever = w[i]
        if lever > MIN_LEVER:
            high = min(high, (effort[i] - gravity[i]) / lever)
            low = max(low, (-effort[i] - gravity[i]) / lever)
        elif lever < -MIN_LEVER:
            high = min(high, (effort[i] + gravity[i]) / -lever)
            low = max(low, (gravity[i] - effort[i]) / -lever)
        elif abs(gravity[i]) > effort[i]:
            return 0.0
    return high if low <= high else 0.0


def clamping_force_at(model, q, jacobian, direction) -> float:
    """F_clamp [N] at joint positions q [rad] for the contact point's translational Jacobian
    (3×n, base frame) [m/rad] and the unit direction u_c toward the person (3,), with g(q)
    from Pinocchio and the model's effort limits [N·m]."""
    q = as_vector(q, model.n, "q")
    jacobian = np.asarray(jacobian, dtype=float)
    if jacobian.shape != (3, model.n) or not np.isfinite(jacobian).all():
        raise InvalidInput(f"the contact Jacobian must be finite 3×{model.n}, got shape {jacobian.shape}")
    u = as_vector(direction, 3, "direction")
    norm = float(np.linalg.norm(u))
    if not norm > 0.0:
        raise InvalidInput("the contact direction must be non-zero")
    w = np.ascontiguousarray(jacobian.T @ (u / norm))
    return float(clamping_force(w, model.gravity_torque(q), np.ascontiguousarray(model.limits.effort)))
