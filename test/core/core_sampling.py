"""Helpers of the core tests: reproducible random states and a relative error."""

import numpy as np


def random_states(model, count, seed=0, margin=0.3, min_sigma=0.05):
    """(q, q̇) pairs inside the joint limits and away from singularities (σ_min(J) ≥ min_sigma)."""
    rng = np.random.default_rng(seed)
    lo, hi = model.limits.lower + margin, model.limits.upper - margin
    states = []
    while len(states) < count:
        q = rng.uniform(lo, hi)
        qd = rng.uniform(-0.4, 0.4, model.n)
        if np.linalg.svd(model.state(q, qd, dynamics=False).J, compute_uv=False)[-1] >= min_sigma:
            states.append((q, qd))
    return states


def random_unit(rng):
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def relative_error(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-12))
