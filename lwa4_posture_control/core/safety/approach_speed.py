"""The approach speeds of a contact point (docs/speed-governor.md): the path's a = u_cᵀJ_cJ⁺x′
at σ = 1 and the self-motion's b = u_cᵀJ_cN g, with J⁺ and N damped as in the controller
(eq. (2)–(4)). The governor's bound is σa + s·b ≤ safety_factor·v_max (governor.py)."""

from __future__ import annotations

import numpy as np

from ..numerics.jit import jit
from ..numerics.pseudo_inverse import pseudo_inverse_into
from ..numerics.small_linalg import dot, mat_t_vec, mat_vec
from ..robot.limits import path_speed_scaling


@jit
def approach_speeds_of(w, J_pinv, N, x_prime, g):
    """(a, b) = (wᵀJ⁺x′, wᵀN g) for w = J_cᵀu_c [m/rad] (``approach_speeds``)."""
    joint_velocity = np.empty(w.shape[0])
    mat_vec(J_pinv, x_prime, joint_velocity)
    a = dot(w, joint_velocity)
    mat_vec(N, g, joint_velocity)
    return a, dot(w, joint_velocity)


@jit
def approach_speeds(J, sigma_threshold, lambda_max, contact_jacobian, direction, x_prime, g):
    """(a, b) [m/s]: a = u_cᵀJ_cJ⁺x′ (the path's approach speed at σ = 1) and b = u_cᵀJ_cN g
    (the self-motion's), with J_c (3×n) [m/rad] and u_c of the contact point, x′ [m/s], g
    [rad/s]; J⁺ and N of the tip Jacobian J, damped as in the controller."""
    m, n = J.shape
    J_pinv, A_inv, N = np.empty((n, m)), np.empty((m, m)), np.empty((n, n))
    pseudo_inverse_into(J, sigma_threshold, lambda_max, J_pinv, A_inv, N)
    w = np.empty(n)
    mat_t_vec(contact_jacobian, direction, w)
    return approach_speeds_of(w, J_pinv, N, x_prime, g)


@jit
def damped_path_speed_scaling(J, sigma_threshold, lambda_max, x_prime, velocity_limit, fraction):
    """σ_q of ``limits.path_speed_scaling`` for q̇_path = J⁺x′ [rad/s], J⁺ damped as in
    ``approach_speeds`` (the path's joint velocity the governor scales)."""
    m, n = J.shape
    J_pinv, A_inv, N = np.empty((n, m)), np.empty((m, m)), np.empty((n, n))
    pseudo_inverse_into(J, sigma_threshold, lambda_max, J_pinv, A_inv, N)
    path_velocity = np.empty(n)
    mat_vec(J_pinv, x_prime, path_velocity)
    return path_speed_scaling(path_velocity, velocity_limit, fraction)
