"""Small dense linear algebra for the kernels (jit.py), as explicit loops.

numba's ``@`` and ``np.linalg`` need SciPy's BLAS/LAPACK; for 3×7 and 7×7 matrices loops
are as fast and keep SciPy out. ``symmetric_eigen`` replaces ``np.linalg.eigh`` for JJᵀ.
"""

from __future__ import annotations

import math

from .jit import jit

JACOBI_MAX_SWEEPS = 50


@jit
def dot(a, b):
    """aᵀb of two vectors."""
    total = 0.0
    for i in range(a.shape[0]):
        total += a[i] * b[i]
    return total


@jit
def mat_vec(A, x, out):
    """out = A x (out must not alias x)."""
    rows, cols = A.shape
    for i in range(rows):
        total = 0.0
        for j in range(cols):
            total += A[i, j] * x[j]
        out[i] = total


@jit
def mat_t_vec(A, x, out):
    """out = Aᵀ x (out must not alias x)."""
    rows, cols = A.shape
    for j in range(cols):
        out[j] = 0.0
    for i in range(rows):
        xi = x[i]
        for j in range(cols):
            out[j] += A[i, j] * xi


@jit
def symmetric_eigen(A, eig, V):
    """A = V diag(eig) Vᵀ for a small symmetric A, eigenvalues ascending (columns of V).

    Cyclic Jacobi: each rotation in the (p, q) plane zeroes A[p, q]; sweeps repeat until the
    off-diagonal part is below round-off of the diagonal (quadratic convergence: 4–6 sweeps
    for 3×3). Eigenvectors come out orthonormal to round-off and small eigenvalues keep
    their absolute accuracy ~ε‖A‖, as with LAPACK's ``syevd``.
    """
    m = A.shape[0]
    a = A.copy()
    for i in range(m):
        for j in range(m):
            V[i, j] = 1.0 if i == j else 0.0
    for _ in range(JACOBI_MAX_SWEEPS):
        off, diagonal = 0.0, 0.0
        for p in range(m):
            diagonal += a[p, p] * a[p, p]
            for q in range(p + 1, m):
                off += a[p, q] * a[p, q]
        if off <= 1e-30 * diagonal or off == 0.0:
            break
        for p in range(m - 1):
            for q in range(p + 1, m):
                apq = a[p, q]
                if apq == 0.0:
                    continue
                theta = (a[q, q] - a[p, p]) / (2.0 * apq)
                if abs(theta) > 1e150:        # θ² would overflow: t ≈ 1/(2θ)
                    t = 0.5 / theta
                elif theta >= 0.0:
                    t = 1.0 / (theta + math.sqrt(theta * theta + 1.0))
                else:
                    t = -1.0 / (-theta + math.sqrt(theta * theta + 1.0))
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                for k in range(m):            # a ← a R (columns p, q)
                    akp, akq = a[k, p], a[k, q]
                    a[k, p] = c * akp - s * akq
                    a[k, q] = s * akp + c * akq
                for k in range(m):            # a ← Rᵀ a (rows p, q)
                    apk, aqk = a[p, k], a[q, k]
                    a[p, k] = c * apk - s * aqk
                    a[q, k] = s * apk + c * aqk
                a[p, q] = 0.0
                a[q, p] = 0.0
                for k in range(m):            # V ← V R
                    vkp, vkq = V[k, p], V[k, q]
                    V[k, p] = c * vkp - s * vkq
                    V[k, q] = s * vkp + c * vkq
    for i in range(m):
        eig[i] = a[i, i]
    for i in range(m - 1):                    # selection sort, ascending, columns follow
        smallest = i
        for j in range(i + 1, m):
            if eig[j] < eig[smallest]:
                smallest = j
        if smallest != i:
            eig[i], eig[smallest] = eig[smallest], eig[i]
            for k in range(m):
                V[k, i], V[k, smallest] = V[k, smallest], V[k, i]
