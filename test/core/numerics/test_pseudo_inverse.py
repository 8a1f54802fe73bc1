"""Damped pseudo-inverse, its rate and the null-space projector (docs/design.md identities)."""

import numpy as np

from lwa4_posture_control.core.numerics.pseudo_inverse import (DampingSettings,
                                                               damped_pseudo_inverse)
from core_sampling import random_states, relative_error

H = 1e-6


def test_penrose_identities_and_projector(model):
    for q, qd in random_states(model, 10):
        J = model.state(q, qd).J
        p = damped_pseudo_inverse(J)
        Jp, N = p.J_pinv, p.null_space_projector
        assert p.damping_squared == 0.0
        assert np.allclose(J @ Jp @ J, J) and np.allclose(Jp @ J @ Jp, Jp)      # eq. (1)
        assert np.allclose((Jp @ J).T, Jp @ J) and np.allclose((J @ Jp).T, J @ Jp)
        assert np.allclose(N @ N, N, atol=1e-12) and np.allclose(N, N.T)
        assert np.allclose(J @ N, 0.0, atol=1e-12)
        assert np.isclose(p.sigma_min, np.linalg.svd(J, compute_uv=False)[-1])


def test_pseudo_inverse_rate_against_finite_difference_and_identities(model):
    for q, qd in random_states(model, 10, seed=1):
        s = model.state(q, qd)
        p = damped_pseudo_inverse(s.J)
        rate = p.rate(s.Jdot)
        Jp_plus = damped_pseudo_inverse(model.state(q + H * qd, qd).J).J_pinv
        Jp_minus = damped_pseudo_inverse(model.state(q - H * qd, qd).J).J_pinv
        assert relative_error(rate, (Jp_plus - Jp_minus) / (2 * H)) <= 1e-6
        # J J̇⁺ = −J̇ J⁺ and (J⁺J̇J⁺ + J̇⁺) = N J̇⁺ (full row rank)
        assert np.allclose(s.J @ rate, -s.Jdot @ p.J_pinv, atol=1e-10)
        assert np.allclose(p.J_pinv @ s.Jdot @ p.J_pinv + rate, p.null_space_projector @ rate, atol=1e-10)
        v = np.arange(3.0)
        assert np.allclose(p.rate_times(s.Jdot, v), rate @ v)


def test_damped_inverse_is_bounded_at_the_stretched_singularity(model):
    damping = DampingSettings(sigma_threshold=0.04, lambda_max=0.04)
    for scale in (0.0, 1e-4, 1e-2):
        q = scale * np.ones(model.n)   # q = 0 is the fully stretched, singular posture
        J = model.state(q, np.zeros(model.n)).J
        p = damped_pseudo_inverse(J, damping)
        assert np.all(np.isfinite(p.J_pinv))
        # ‖J⁺‖ = max σ/(σ² + λ²) ≤ 1/(2λ) once damped; σ_min < threshold here
        assert p.damping_squared > 0
        assert np.linalg.norm(p.J_pinv, 2) <= 1.0 / (2.0 * np.sqrt(p.damping_squared)) + 1e-9


def test_undamped_rank_loss_stays_finite(model):
    J = model.state(np.zeros(model.n), np.zeros(model.n)).J
    p = damped_pseudo_inverse(J, DampingSettings(sigma_threshold=0.0, lambda_max=0.0))
    assert np.all(np.isfinite(p.J_pinv)) and np.allclose(J @ p.J_pinv @ J, J, atol=1e-9)
