"""Tip-position inverse kinematics and samples of the self-motion manifold (Pinocchio).

The self-motion manifold at a tip position x [m] is the set of joint positions within the
URDF limits whose tip is at x (4-dimensional for the LWA4D's 7 joints and a 3-D task). It is
sampled by damped least-squares Newton steps from many seeds,

    q ← q + Jᵀ(JJᵀ + λ²I)⁻¹(x − x(q)),   λ² = ``DAMPING`` [m²],

keeping the converged solutions (‖x − x(q)‖ ≤ ``TOLERANCE``) that lie within the limits.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .model import ArmModel

TOLERANCE = 1e-9      # m
DAMPING = 1e-4        # m², λ² of the damped step
ITERATIONS = 60
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class TipInverseKinematics:
    """IK of the tip position of ``model`` (base frame ``model.base_frame``), own Pinocchio data."""

    def __init__(self, model: ArmModel):
        self.model = model
        self._data = model.model.createData()
        self._R, self._p = model._R_base, model._p_base

    def solve(self, x_target, seed, iterations: int = ITERATIONS):
        """(q [rad], converged) from ``seed``: Newton steps toward the tip at ``x_target`` [m]."""
        model, data, fid = self.model.model, self._data, self.model.tip_frame_id
        target = self._R @ np.asarray(x_target, dtype=float) + self._p    # world frame
        q = np.array(seed, dtype=float)
        damping = DAMPING * np.eye(3)
        for _ in range(iterations):
            pin.framesForwardKinematics(model, data, q)
            error = target - data.oMf[fid].translation
            if error @ error <= TOLERANCE ** 2:
                return q, True
            J = pin.computeFrameJacobian(model, data, q, fid, _LWA)[:3]
            q = q + J.T @ np.linalg.solve(J @ J.T + damping, error)
        pin.framesForwardKinematics(model, data, q)
        error = target - data.oMf[fid].translation
        return q, bool(error @ error <= TOLERANCE ** 2)

    def within_limits(self, q) -> bool:
        limits = self.model.limits
        return bool(np.all(q >= limits.lower) and np.all(q <= limits.upper))

    def self_motion_samples(self, x_target, seeds) -> list[np.ndarray]:
        """The converged solutions within the joint limits, one per seed that gives one."""
        samples = []
        for seed in seeds:
            q, converged = self.solve(x_target, seed)
            if converged and self.within_limits(q):
                samples.append(q)
        return samples
