"""The path speed the ISO/TS 15066 limit permits at one posture (DESIGN.md "What the posture
buys, in ISO units"). Not a certified safety function: an estimate in simulation.

For every pair i (each arm link with collision geometry × each body point) whose distance
d_i is within ``pfl_distance`` [m], with the pair's closest point p_i, u_i, J_i and reflected
mass m_R,i as ``contact.py`` computes them:

    a_i = u_iᵀ J_i q̇_path            (the path's approach speed at full speed [m/s])
    V_i = safety_factor · v_max(m_R,i)     (the budget [m/s], ``body_model.py``)
    σ*(q) = min(1, min over i with a_i > 0 of V_i / a_i)

with q̇_path = J⁺x′ (``path_joint_velocity``: the minimum-norm joint velocity of the path's
x′ = dx/dτ [m/s]) or a measured q̇. The self-motion's own approach b_i is not counted (s = 0,
the oracle's convention); the governor (``governor.py``) charges it. A pair beyond
``pfl_distance`` does not bind: σ* = 1 there.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...errors import InvalidInput
from ..robot.model import ArmState
from .contact import BodyPoints, Contact, ContactMonitor


def path_joint_velocity(J: np.ndarray, x_prime) -> np.ndarray:
    """q̇_path = J⁺x′ = Jᵀ(JJᵀ)⁻¹x′ [rad/s] for the 3×n tip Jacobian J [m/rad] (full row rank)."""
    return J.T @ np.linalg.solve(J @ J.T, np.asarray(x_prime, dtype=float))


def near_pairs(monitor: ContactMonitor, state: ArmState, body_points: BodyPoints,
               horizon: float) -> list[Contact]:
    """Every pair (link × body point) within ``horizon`` [m] at ``state`` (with dynamics), the
    closest point of each pair from one ``ContactMonitor.evaluate``."""
    monitor.evaluate(state, body_points)
    pairs = []
    for link in range(len(monitor.link_names)):
        for body in range(len(body_points)):
            try:
                contact = monitor.pair_contact(state, link, body)
            except InvalidInput:          # a link without collision geometry
                continue
            if contact.distance <= horizon:
                pairs.append(contact)
    return pairs


@dataclass(frozen=True)
class Scaling:
    """σ* [0, 1] at one posture, the binding pair (None when σ* = 1 or nothing is near) and
    the smallest pair distance [m] (inf: no pair within the horizon; ≤ 0: touching)."""

    sigma: float
    binding: Contact | None
    min_distance: float


def permissible_scaling(monitor: ContactMonitor, state: ArmState, body_points: BodyPoints,
                        joint_velocity, safety_factor: float, pfl_distance: float) -> Scaling:
    """σ*(q) of the module docstring for the path joint velocity ``joint_velocity`` [rad/s]."""
    qd = np.asarray(joint_velocity, dtype=float)
    sigma, binding, closest = 1.0, None, np.inf
    for contact in near_pairs(monitor, state, body_points, pfl_distance):
        closest = min(closest, contact.distance)
        a = float(contact.direction @ (contact.jacobian @ qd))
        if a > 0.0:
            limit = safety_factor * contact.permissible_speed / a
            if limit < sigma:
                sigma, binding = limit, contact
    return Scaling(float(sigma), binding, float(closest))
