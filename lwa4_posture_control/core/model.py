"""Pinocchio model of the arm and the per-cycle state snapshot.

``ArmModel.state(q, q̇)`` runs the Pinocchio algorithms a control cycle needs once and
returns an immutable ``ArmState``; objectives and the controller only read from it
(one snapshot per cycle, nothing recomputed behind the caller's back).

Frames: every Cartesian quantity is expressed in the arm's base frame ``arm_base_link``
(the top of the pedestal); the tip point is the origin of the tool flange ``arm_ee_link``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import InvalidInput, ModelError
from .. import resources

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def as_vector(value, size: int, name: str) -> np.ndarray:
    """``value`` as a finite float vector of length ``size``, else ``InvalidInput``."""
    if type(value) is np.ndarray and value.shape == (size,) and value.dtype == np.float64:
        if np.isfinite(value).all():   # fast path for the control loop
            return value
        raise InvalidInput(f"{name} must be finite, got {value.tolist()}")
    try:
        arr = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise InvalidInput(f"{name} must be {size} numbers, got {value!r}") from exc
    if arr.shape != (size,):
        raise InvalidInput(f"{name} must have {size} elements, got {arr.size}")
    if not np.isfinite(arr).all():
        raise InvalidInput(f"{name} must be finite, got {arr.tolist()}")
    return arr


@dataclass(frozen=True)
class JointLimits:
    """URDF limits, one entry per joint: positions [rad], speeds [rad/s], efforts [N·m]."""

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray


@lru_cache(maxsize=4)
def _upper_mask(n: int) -> np.ndarray:
    """Boolean n×n mask of i ≤ k."""
    return np.triu(np.ones((n, n), dtype=bool))


def _skew(v: np.ndarray) -> np.ndarray:
    """[v]× such that [v]× a = v × a."""
    return np.array(((0.0, -v[2], v[1]), (v[2], 0.0, -v[0]), (-v[1], v[0], 0.0)))


class ArmState:
    """Kinematics and dynamics of one state (q [rad], q̇ [rad/s]), all in the base frame.

    Attributes (computed once by ``ArmModel.state``):
        x: tip position [m]; J: 3×n translational Jacobian [m/rad]; Jdot: its time derivative;
        axes: 3×n joint axes z_j (the angular Jacobian); axes_rate: their time derivative;
        M: joint-space inertia [kg·m²] and M_inv its inverse; nonlinear: C(q,q̇)q̇ + g(q) [N·m]; gravity: g(q) [N·m].
    """

    __slots__ = ("model", "q", "qd", "x", "J", "Jdot", "axes", "axes_rate", "M", "M_inv",
                 "nonlinear", "_gravity")

    def __init__(self, model, q, qd, x, J6, J6dot, M, M_inv, nonlinear):
        self.model = model
        self.q = q
        self.qd = qd
        self.x = x
        self.J = J6[:3]
        self.Jdot = J6dot[:3]
        self.axes = J6[3:]
        self.axes_rate = J6dot[3:]
        self.M = M
        self.M_inv = M_inv
        self.nonlinear = nonlinear
        self._gravity = None

    @property
    def gravity(self) -> np.ndarray:
        """g(q) [N·m], evaluated on first use (only the ``paper`` compensation needs it)."""
        if self._gravity is None:
            self._gravity = self.model.gravity_torque(self.q)
        return self._gravity

    def position_hessian(self) -> np.ndarray:
        """H[i, k] = ∂²x/∂q_i∂q_k (n×n×3) [m/rad²].

        For revolute joints ∂J_k/∂q_i = z_i × J_k for i ≤ k (and symmetric), with z the
        joint axes and J_k the k-th column of the translational Jacobian. (The controller
        only needs the contraction uᵀH, see ``hessian_contraction``.)
        """
        idx = np.arange(self.q.size)
        lo, hi = np.minimum.outer(idx, idx), np.maximum.outer(idx, idx)
        return np.cross(self.axes.T[lo], self.J.T[hi])

    def hessian_contraction(self, u: np.ndarray) -> np.ndarray:
        """S = uᵀH (n×n, symmetric): S[i, k] = uᵀ(z_i × J_k) = (u × z_i)·J_k for i ≤ k."""
        P = (_skew(u) @ self.axes).T @ self.J
        return np.where(_upper_mask(P.shape[0]), P, P.T)

    def hessian_contraction_with_rate(self, u: np.ndarray, u_rate: np.ndarray):
        """(S, dS/dt) in one pass (they share u × z_i): dS/dt = u̇ᵀH + uᵀḢ along q̇, with
        Ḣ[i, k] = ż_i × J_k + z_i × J̇_k (i ≤ k) from Pinocchio's J̇ of the tip frame (its
        angular rows are the axis rates ż)."""
        su = _skew(u)
        A = (su @ self.axes).T
        P = A @ self.J
        P_rate = (_skew(u_rate) @ self.axes + su @ self.axes_rate).T @ self.J + A @ self.Jdot
        upper = _upper_mask(P.shape[0])
        return np.where(upper, P, P.T), np.where(upper, P_rate, P_rate.T)

    def inertia_derivative_quadratic(self, lam: np.ndarray) -> np.ndarray:
        """The vector [λᵀ (∂M/∂q_i) λ]_i [kg·m²·(unit of λ)²/rad], from Pinocchio's RNEA derivatives."""
        return self.model.inertia_derivative_quadratic(self.q, lam)


class ArmModel:
    """The arm's Pinocchio model with its joint names, limits and frames.

    Args:
        urdf_path: URDF file; default the package's ``urdf/lwa4d.urdf``.
        base_frame: frame in which Cartesian quantities are expressed.
        tip_frame: frame whose origin is the controlled tip point.
    """

    def __init__(self, urdf_path: str | Path | None = None, base_frame: str = "arm_base_link",
                 tip_frame: str = "arm_ee_link"):
        path = Path(urdf_path) if urdf_path is not None else resources.urdf_path()
        if not path.is_file():
            raise ModelError(f"URDF file not found: {path}")
        try:
            self.model = pin.buildModelFromUrdf(str(path))
        except Exception as exc:  # Pinocchio raises plain RuntimeError/ValueError
            raise ModelError(f"cannot load URDF {path}: {exc}") from exc
        self.urdf_path = path
        model = self.model
        for j in range(1, model.njoints):
            joint = model.joints[j]
            if joint.nq != 1 or joint.nv != 1 or not joint.shortname().startswith("JointModelR"):
                raise ModelError(f"joint {model.names[j]!r} is {joint.shortname()}: only 1-DoF "
                                 "revolute joints are supported")
        self.joint_names = [model.names[j] for j in range(1, model.njoints)]
        self.n = model.nv
        for frame in (base_frame, tip_frame):
            if not model.existFrame(frame):
                raise ModelError(f"frame {frame!r} not in {path}")
        self.base_frame, self.tip_frame = base_frame, tip_frame
        self.tip_frame_id = model.getFrameId(tip_frame)
        self.data = model.createData()
        pin.framesForwardKinematics(model, self.data, pin.neutral(model))
        base = self.data.oMf[model.getFrameId(base_frame)]
        if model.frames[model.getFrameId(base_frame)].parentJoint != 0:
            raise ModelError(f"base frame {base_frame!r} must be fixed to the world")
        self._R_base = base.rotation.copy()
        self._p_base = base.translation.copy()
        self._base_is_world_aligned = np.allclose(self._R_base, np.eye(3))
        self.limits = JointLimits(model.lowerPositionLimit.copy(), model.upperPositionLimit.copy(),
                                  model.velocityLimit.copy(), model.effortLimit.copy())
        self._derivative_model = pin.Model(model)
        self._derivative_model.gravity.linear[:] = 0.0
        self._derivative_data = self._derivative_model.createData()

    # --- one state ---------------------------------------------------------------------
    def state(self, q, qd, *, dynamics: bool = True) -> ArmState:
        """Snapshot of (q [rad], q̇ [rad/s]): one pass of forward kinematics with Jacobians and
        their time variation, CRBA (M), M⁻¹ and nonlinear effects (Cq̇ + g); g(q) on demand.

        With ``dynamics=False`` only the kinematic quantities are filled (M, M_inv and
        nonlinear are None).
        """
        q = as_vector(q, self.n, "q")
        qd = as_vector(qd, self.n, "qdot")
        model, data, fid = self.model, self.data, self.tip_frame_id
        pin.computeJointJacobiansTimeVariation(model, data, q, qd)
        pin.updateFramePlacement(model, data, fid)
        J6 = pin.getFrameJacobian(model, data, fid, _LWA)
        J6dot = pin.getFrameJacobianTimeVariation(model, data, fid, _LWA)
        x = data.oMf[fid].translation  # a view into data (copied below); the Jacobians are copies
        if not self._base_is_world_aligned:
            Rt = self._R_base.T
            J6 = np.vstack((Rt @ J6[:3], Rt @ J6[3:]))
            J6dot = np.vstack((Rt @ J6dot[:3], Rt @ J6dot[3:]))
            x = Rt @ (x - self._p_base)
        else:
            x = x - self._p_base
        M = M_inv = nonlinear = None
        if dynamics:
            upper = _upper_mask(self.n)
            M = pin.crba(model, data, q)
            M = np.where(upper, M, M.T)
            M_inv = pin.computeMinverse(model, data, q)
            M_inv = np.where(upper, M_inv, M_inv.T)
            nonlinear = pin.nonLinearEffects(model, data, q, qd).copy()
        return ArmState(self, q, qd, x, J6, J6dot, M, M_inv, nonlinear)

    def tip_position(self, q) -> np.ndarray:
        """Tip position [m] in the base frame for joint positions q [rad]."""
        q = as_vector(q, self.n, "q")
        pin.framesForwardKinematics(self.model, self.data, q)
        x = self.data.oMf[self.tip_frame_id].translation
        return self._R_base.T @ (x - self._p_base)

    def joint_placements(self, q) -> np.ndarray:
        """Positions [m] of every joint origin and the tip in the base frame ((n+1)×3), for drawing."""
        q = as_vector(q, self.n, "q")
        pin.framesForwardKinematics(self.model, self.data, q)
        pts = [self.data.oMi[j].translation for j in range(1, self.model.njoints)]
        pts.append(self.data.oMf[self.tip_frame_id].translation)
        return (np.asarray(pts) - self._p_base) @ self._R_base

    def inertia_derivative_quadratic(self, q: np.ndarray, lam: np.ndarray) -> np.ndarray:
        """[λᵀ (∂M/∂q_i) λ]_i: ∂(M(q)λ)/∂q from RNEA derivatives at q̇ = 0, q̈ = λ, no gravity."""
        dtau_dq, _, _ = pin.computeRNEADerivatives(self._derivative_model, self._derivative_data,
                                                   q, np.zeros(self.n), lam)
        return lam @ dtau_dq

    def gravity_torque(self, q) -> np.ndarray:
        """g(q) [N·m]."""
        q = as_vector(q, self.n, "q")
        return pin.computeGeneralizedGravity(self.model, self.data, q).copy()
