"""Damped pseudo-inverse of the task Jacobian, its time derivative and the null-space projector.

J⁺ = Jᵀ(JJᵀ + λ²I)⁻¹ (λ = 0 away from singularities: the paper's J⁺ = Jᵀ(JJᵀ)⁻¹),
N = I − J⁺J, and J̇⁺ from DESIGN.md:
J̇⁺ = J̇ᵀA⁻¹ − JᵀA⁻¹(J̇Jᵀ + JJ̇ᵀ)A⁻¹ with A = JJᵀ + λ²I (λ held constant over a step).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np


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
        if self.sigma_threshold <= 0.0 or sigma_min >= self.sigma_threshold:
            return 0.0
        ratio = sigma_min / self.sigma_threshold
        return (1.0 - ratio * ratio) * self.lambda_max * self.lambda_max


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
        """J̇⁺ (n×m) for the time derivative J̇ of J (DESIGN.md; λ treated as constant)."""
        J, A_inv = self.J, self.A_inv
        Adot = Jdot @ J.T + J @ Jdot.T
        return Jdot.T @ A_inv - J.T @ A_inv @ Adot @ A_inv

    def rate_times(self, Jdot: np.ndarray, v: np.ndarray) -> np.ndarray:
        """J̇⁺v without forming J̇⁺: with y = A⁻¹v, J̇ᵀy − J⁺(J̇Jᵀy + JJ̇ᵀy)."""
        y = self.A_inv @ v
        Jdot_t_y = Jdot.T @ y
        return Jdot_t_y - self.J_pinv @ (Jdot @ (self.J.T @ y) + self.J @ Jdot_t_y)


def damped_pseudo_inverse(J: np.ndarray, damping: DampingSettings = DampingSettings()) -> PseudoInverse:
    """Damped pseudo-inverse of J (m×n, m ≤ n) and its null-space projector.

    One symmetric eigen-decomposition JJᵀ = VΛVᵀ gives both σ_min = √λ_min and
    A⁻¹ = V(Λ + λ²I)⁻¹Vᵀ; directions with Λ + λ² ≈ 0 (rank loss without damping) are
    dropped, as the SVD pseudo-inverse does, so the result stays bounded.
    """
    m, n = J.shape
    eig, V = np.linalg.eigh(J @ J.T)
    sigma_min = math.sqrt(max(eig[0], 0.0))
    lam2 = damping.damping_squared(sigma_min)
    diag = eig + lam2
    tol = 1e-12 * max(diag[-1], 1.0)
    inv_diag = np.divide(1.0, diag, out=np.zeros(m), where=diag > tol)
    A_inv = (V * inv_diag) @ V.T
    J_pinv = J.T @ A_inv
    N = _identity(n) - J_pinv @ J
    return PseudoInverse(J, J_pinv, A_inv, N, lam2, sigma_min)


@lru_cache(maxsize=4)
def _identity(n: int) -> np.ndarray:
    eye = np.eye(n)
    eye.flags.writeable = False
    return eye
