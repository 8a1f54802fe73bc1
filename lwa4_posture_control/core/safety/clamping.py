"""Quasi-static (clamping) contact in ISO/TS 15066 units (DESIGN.md "What the posture buys, in
ISO units"): the largest force the arm can press with at a contact point under its joint
effort limits, to compare with the body region's quasi-static limit F_s.

A computed-torque arm that is blocked raises its torques until they saturate, so the force a
clamped body part can receive at the contact point p_c along u_c is

    F_clamp = max F ≥ 0  s.t.  |g_i(q) + w_i F| ≤ τ_max,i  for every joint i,   w = J_cᵀu_c [m]

(static equilibrium τ = g(q) + J_cᵀ(F u_c): the person pushes back with −F u_c). With the
constraints at F = 0 satisfied, every joint with w_i ≠ 0 bounds F from one side only:

    F_clamp = min over {i : |w_i| > MIN_LEVER} of (τ_max,i − sign(w_i)·g_i) / |w_i|   [N]

Edge cases, both stated by the model and tested:
    - gravity alone beyond a limit (|g_i| > τ_max,i for some joint): the LP is infeasible (the
      arm cannot even hold itself there); F_clamp = 0 — it cannot press with a force it
      controls, and the figure never claims more than the effort limits allow;
    - no joint carries the force (|w_i| ≤ MIN_LEVER for all i: u_c along the structure's
      bearings): the effort limits do not bound it, F_clamp = ∞.

Assumptions: quasi-static (q̇ = q̈ = 0, no friction, no gear back-drive), the effort limits
of the model (URDF) as the drives' torque limits, a point contact at p_c and the force along
u_c. An estimate in simulation, not a certified safety function.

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


@jit
def clamping_force(w, gravity, effort):
    """F_clamp [N] for lever arms w = J_cᵀu_c (n,) [m], gravity torques g(q) (n,) [N·m] and
    effort limits τ_max (n,) [N·m]; 0 when gravity alone exceeds a limit, ∞ when no joint
    carries the force (module docstring)."""
    best = math.inf
    for i in range(w.shape[0]):
        if abs(gravity[i]) > effort[i]:
            return 0.0
        lever = w[i]
        if lever > MIN_LEVER:
            best = min(best, (effort[i] - gravity[i]) / lever)
        elif lever < -MIN_LEVER:
            best = min(best, (effort[i] + gravity[i]) / -lever)
    return best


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
