"""The kernels' small dense linear algebra against numpy/LAPACK."""

import numpy as np

from lwa4_posture_control.core.numerics.small_linalg import (dot, mat_t_vec, mat_vec,
                                                             symmetric_eigen)


def _eigen(A):
    eig, V = np.empty(A.shape[0]), np.empty(A.shape)
    symmetric_eigen(np.array(A, dtype=float), eig, V)
    return eig, V


def test_jacobi_eigen_decomposition_matches_lapack():
    rng = np.random.default_rng(0)
    cases = [np.diag([3.0, 1.0, 2.0]), np.eye(3), np.zeros((3, 3)), np.ones((3, 3)),   # sorted, repeated, rank 1
             np.diag([1.0, 1e-20, 1e-10])]
    for _ in range(200):
        B = rng.normal(size=(3, 7)) * rng.uniform(1e-4, 1.0, size=(3, 1))   # JJᵀ-like, badly scaled rows
        cases.append(B @ B.T)
        cases.append(B[:2].T @ B[:2])   # 7×7 of rank 2
    for A in cases:
        eig, V = _eigen(A)
        scale = max(np.abs(A).max(), 1e-300)
        assert np.all(np.diff(eig) >= 0)
        assert np.allclose(eig, np.linalg.eigvalsh(A), rtol=0, atol=1e-14 * scale)
        assert np.allclose(V.T @ V, np.eye(A.shape[0]), atol=1e-13)
        assert np.allclose(V @ np.diag(eig) @ V.T, A, rtol=0, atol=1e-14 * scale)


def test_products():
    rng = np.random.default_rng(1)
    A, x, y = rng.normal(size=(3, 7)), rng.normal(size=7), rng.normal(size=3)
    out7, out3 = np.empty(7), np.empty(3)
    mat_vec(A, x, out3)
    mat_t_vec(A, y, out7)
    assert np.allclose(out3, A @ x) and np.allclose(out7, A.T @ y) and np.isclose(dot(x, x), x @ x)
