"""Damped pseudo-inverse of the task Jacobian, its time derivative and the null-space projector.

J⁺ = Jᵀ(JJᵀ + λ²I)⁻¹ (λ = 0 away from singularities: the paper's J⁺ = Jᵀ(JJᵀ)⁻¹),
N = I − J⁺J, and J̇⁺ from docs/design.md:
J̇⁺ = J̇ᵀA⁻¹ − JᵀA⁻¹(J̇Jᵀ + JJ̇ᵀ)A⁻¹ with A = JJᵀ + λ²I (λ held constant over a step).

``pseudo_inverse_into`` and ``pseudo_inverse_rate_times`` are the kernels (jit.py) the
controller's cycle calls; ``damped_pseudo_inverse`` wraps them for Python callers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .jit import jit
from .small_linalg import mat_t_vec, mat_vec, symmetric_eigen


@jit
def damping_squared(sigma_min, sigma_threshold, lambda_max):
    """λ² [m²] = (1 − (σ_min/σ_threshold)²)·λ_max² below the threshold, else 0."""
    if sigma_threshold <= 0.0 or sigma_min >= sigma_threshold:
        return 0.0
    ratio = sigma_min / sigma_threshold
    return (1.0 - ratio * ratio) * lambda_max * lambda_max


@dataclass(frozen=True)
class DampingSettings:
    """Singularity-robust damping (Nakamura & Hanafusa 1986 / Maciejewski & Klein 1988 style).

    λ² = (1 − (σ_min/σ_threshold)²)·λ_max² when σ_min < σ_threshold, else 0.

    Attributes:
        sigma_threshold: smallest singular value of J [m] below which damping starts.
        lambda_max: damping λ [m] reached at σ_min = 0.
    """

    sigma_threshold: float = 0.04
    lambda_max: float = 0.04

    def __post_init__(self):
        if not (np.isfinite(self.sigma_threshold) and self.sigma_threshold >= 0.0):
            raise ValueError(f"sigma_threshold must be finite and >= 0, got {self.sigma_threshold}")
        if not (np.isfinite(self.lambda_max) and self.lambda_max >= 0.0):
            raise ValueError(f"lambda_max must be finite and >= 0, got {self.lambda_max}")

    def damping_squared(self, sigma_min: float) -> float:
        """λ² [m²] for the smallest singular value σ_min [m] of J."""
        return damping_squared(float(sigma_min), float(self.sigma_threshold), float(self.lambda_max))


@jit
def pseudo_inverse_into(J, sigma_threshold, lambda_max, J_pinv, A_inv, N):
    """Fill J⁺ (n×m), A⁻¹ = (JJᵀ + λ²I)⁻¹ (m×m) and N = I − J⁺J (n×n); return (λ², σ_min).

    One symmetric eigen-decomposition JJᵀ = VΛVᵀ gives both σ_min = √λ_min and
    A⁻¹ = V(Λ + λ²I)⁻¹Vᵀ; directions with Λ + λ² ≈ 0 (rank loss without damping) are
    dropped, as the SVD pseudo-inverse does, so the result stays bounded.
    """
    m, n = J.shape
    A = np.empty((m, m))
    for i in range(m):
        for j in range(i, m):
            total = 0.0
            for k in range(n):
                total += J[i, k] * J[j, k]
            A[i, j] = total
            A[j, i] = total
    eig = np.empty(m)
    V = np.empty((m, m))
    symmetric_eigen(A, eig, V)
    sigma_min = math.sqrt(max(eig[0], 0.0))
    lam2 = damping_squared(sigma_min, sigma_threshold, lambda_max)
    tol = 1e-12 * max(eig[m - 1] + lam2, 1.0)
    inv_diag = np.empty(m)
    for i in range(m):
        d = eig[i] + lam2
        inv_diag[i] = 1.0 / d if d > tol else 0.0
    for i in range(m):
        for j in range(m):
            total = 0.0
            for k in range(m):
                total += V[i, k] * inv_diag[k] * V[j, k]
            A_inv[i, j] = total
    for i in range(n):
        for j in range(m):
            total = 0.0
            for k in range(m):
                total += J[k, i] * A_inv[k, j]
            J_pinv[i, j] = total
    for i in range(n):
        for j in range(n):
            total = 0.0
            for k in range(m):
                total += J_pinv[i, k] * J[k, j]
            N[i, j] = (1.0 if i == j else 0.0) - total
    return lam2, sigma_min


@jit
def pseudo_inverse_rate_times(J, Jdot, J_pinv, A_inv, v, out):
    """out = J̇⁺v without forming J̇⁺: with y = A⁻¹v, J̇ᵀy − J⁺(J̇Jᵀy + JJ̇ᵀy)."""
    m, n = J.shape
    y = np.empty(m)
    mat_vec(A_inv, v, y)
    Jdot_t_y = np.empty(n)
    mat_t_vec(Jdot, y, Jdot_t_y)
    J_t_y = np.empty(n)
    mat_t_vec(J, y, J_t_y)
    Adot_y = np.empty(m)
    for i in range(m):
        total = 0.0
        for k in range(n):
            total += Jdot[i, k] * J_t_y[k] + J[i, k] * Jdot_t_y[k]
        Adot_y[i] = total
    mat_vec(J_pinv, Adot_y, out)
    for k in range(n):
        out[k] = Jdot_t_y[k] - out[k]


class PseudoInverse:
    """J⁺, A⁻¹ = (JJᵀ + λ²I)⁻¹ and the projector N = I − J⁺J for one Jacobian."""

    __slots__ = ("J", "J_pinv", "A_inv", "null_space_projector", "damping_squared", "sigma_min")

    def __init__(self, J, J_pinv, A_inv, null_space_projector, damping_squared, sigma_min):
        self.J = J
        self.J_pinv = J_pinv
        self.A_inv = A_inv
        self.null_space_projector = null_space_projector
        self.damping_squared = damping_squared
        self.sigma_min = sigma_min

    def rate(self, Jdot: np.ndarray) -> np.ndarray:
        """J̇⁺ (n×m) for the time derivative J̇ of J (docs/design.md; λ treated as constant),
        column by column from ``rate_times``."""
        return np.column_stack([self.rate_times(Jdot, unit) for unit in np.eye(self.J.shape[0])])

    def rate_times(self, Jdot: np.ndarray, v: np.ndarray) -> np.ndarray:
        """J̇⁺v for a task-space vector v."""
        Jdot, v = _float_array(Jdot), _float_array(v)
        if Jdot.shape != self.J.shape or v.shape != self.J.shape[:1]:   # the kernel does not bound-check
            raise ValueError(f"J̇ must be {self.J.shape} and v {self.J.shape[0]} long, got {Jdot.shape}, {v.shape}")
        out = np.empty(self.J.shape[1])
        pseudo_inverse_rate_times(self.J, Jdot, self.J_pinv, self.A_inv, v, out)
        return out


def _float_array(value) -> np.ndarray:
    """A writeable C-contiguous float64 copy (the array type the kernels are compiled for)."""
    return np.array(value, dtype=float)


def damped_pseudo_inverse(J: np.ndarray, damping: DampingSettings = DampingSettings()) -> PseudoInverse:
    """Damped pseudo-inverse of J (m×n, m ≤ n) and its null-space projector (see
    ``pseudo_inverse_into``)."""
    J = _float_array(J)
    if J.ndim != 2 or J.shape[0] > J.shape[1]:
        raise ValueError(f"J must be m×n with m ≤ n, got shape {J.shape}")
    m, n = J.shape
    J_pinv, A_inv, N = np.empty((n, m)), np.empty((m, m)), np.empty((n, n))
    lam2, sigma_min = pseudo_inverse_into(J, float(damping.sigma_threshold), float(damping.lambda_max),
                                          J_pinv, A_inv, N)
    return PseudoInverse(J, J_pinv, A_inv, N, float(lam2), float(sigma_min))
