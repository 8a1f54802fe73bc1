"""Pinocchio model of the arm and the per-cycle state snapshot.

``ArmModel.state(q, q̇)`` runs the Pinocchio algorithms a control cycle needs once and
returns an immutable ``ArmState``; objectives and the controller only read from it
(one snapshot per cycle, nothing recomputed behind the caller's back). The kernel
``pack_state`` (jit.py) gathers Pinocchio's results into one array, ``ArmState.values``,
which the controller's kernel reads whole; ``hessian_contraction_into`` is the kernel of uᵀH.

Frames: every Cartesian quantity is expressed in the arm's base frame ``arm_base_link``
(the top of the pedestal); the tip point is the origin of the tool flange ``arm_ee_link``.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from pathlib import Path

import numpy as np
import pinocchio as pin

from ...errors import InvalidInput, ModelError
from ... import resources
from ..numerics.jit import jit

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


_F64 = np.dtype(np.float64)
_UNIT_STRIDE = (8,)


def kernel_vector(value, size: int, name: str) -> np.ndarray:
    """``value`` as the vector type the kernels are compiled for (float64, C-contiguous,
    writeable, length ``size``) — itself when it already is one, else a validated copy.

    The fast path checks only the type: the kernel that reads the vector checks that it is
    finite, and its caller then raises ``InvalidInput`` through ``as_vector``.
    """
    if (type(value) is np.ndarray and value.dtype is _F64 and value.shape == (size,)
            and value.strides == _UNIT_STRIDE and value.flags.writeable):
        return value
    return np.array(as_vector(value, size, name))


@dataclass(frozen=True)
class JointLimits:
    """URDF limits, one entry per joint: positions [rad], speeds [rad/s], efforts [N·m]."""

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray


# Rows of the packed state array (``ArmState.values``, (STATE_ROWS(n)) × n): the Jacobian and
# axis blocks, then M and M⁻¹ (n rows each), then one row each for Cq̇ + g, q, q̇ and x (first 3).
J_ROWS, JDOT_ROWS, AXES_ROWS, AXES_RATE_ROWS, M_ROW = 0, 3, 6, 9, 12


def state_rows(n: int) -> int:
    """Number of rows of the packed state array of an n-joint arm."""
    return M_ROW + 2 * n + 4


@jit
def pack_state(q, qd, x, J6, J6dot, M_upper, M_inv_upper, nonlinear, base, out):
    """Fill the packed state ``out`` from Pinocchio's results in the world frame.

    ``base`` (4×3): the base frame's rotation R (rows 0–2) and origin p (row 3) in the world;
    x ← Rᵀ(x − p), J ← RᵀJ per 3-row block; M and M⁻¹ are mirrored from their upper
    triangles (Pinocchio fills only those). Returns False when q or q̇ is not finite.
    """
    n = q.shape[0]
    finite = True
    for j in range(n):
        if not (math.isfinite(q[j]) and math.isfinite(qd[j])):
            finite = False
    for r in range(3):
        for j in range(n):
            lin, ang, lin_rate, ang_rate = 0.0, 0.0, 0.0, 0.0
            for c in range(3):
                R_cr = base[c, r]
                lin += R_cr * J6[c, j]
                ang += R_cr * J6[3 + c, j]
                lin_rate += R_cr * J6dot[c, j]
                ang_rate += R_cr * J6dot[3 + c, j]
            out[J_ROWS + r, j] = lin
            out[AXES_ROWS + r, j] = ang
            out[JDOT_ROWS + r, j] = lin_rate
            out[AXES_RATE_ROWS + r, j] = ang_rate
    for i in range(n):
        for j in range(n):
            lo, hi = min(i, j), max(i, j)
            out[M_ROW + i, j] = M_upper[lo, hi]
            out[M_ROW + n + i, j] = M_inv_upper[lo, hi]
    row = M_ROW + 2 * n
    for j in range(n):
        out[row, j] = nonlinear[j]
        out[row + 1, j] = q[j]
        out[row + 2, j] = qd[j]
        out[row + 3, j] = 0.0
    for r in range(3):
        total = 0.0
        for c in range(3):
            total += base[c, r] * (x[c] - base[3, c])
        out[row + 3, r] = total
    return finite


@jit
def hessian_contraction_into(J, Jdot, axes, axes_rate, u, u_rate, S, S_rate):
    """S = uᵀH and Ṡ = u̇ᵀH + uᵀḢ (n×n, symmetric), see ``ArmState.hessian_contraction_with_rate``."""
    n = J.shape[1]
    a = np.empty((n, 3))          # u × z_i
    a_rate = np.empty((n, 3))     # u̇ × z_i + u × ż_i
    for i in range(n):
        for c in range(3):
            c1, c2 = (c + 1) % 3, (c + 2) % 3
            a[i, c] = u[c1] * axes[c2, i] - u[c2] * axes[c1, i]
            a_rate[i, c] = (u_rate[c1] * axes[c2, i] - u_rate[c2] * axes[c1, i]
                            + u[c1] * axes_rate[c2, i] - u[c2] * axes_rate[c1, i])
    for i in range(n):
        for k in range(i, n):
            value, rate = 0.0, 0.0
            for c in range(3):
                value += a[i, c] * J[c, k]
                rate += a_rate[i, c] * J[c, k] + a[i, c] * Jdot[c, k]
            S[i, k] = value
            S[k, i] = value
            S_rate[i, k] = rate
            S_rate[k, i] = rate


class ArmState:
    """Kinematics and dynamics of one state (q [rad], q̇ [rad/s]), all in the base frame.

    Attributes (computed once by ``ArmModel.state``, views of the packed array ``values``):
        q, qd; x: tip position [m]; J: 3×n translational Jacobian [m/rad]; Jdot: its time
        derivative; axes: 3×n joint axes z_j (the angular Jacobian); axes_rate: their time
        derivative; M: joint-space inertia [kg·m²] and M_inv its inverse; nonlinear:
        C(q,q̇)q̇ + g(q) [N·m]; gravity: g(q) [N·m]. (M, M_inv, nonlinear are None for a
        kinematic-only state.)
    """

    __slots__ = ("model", "values", "has_dynamics", "_n", "_gravity")

    def __init__(self, model, values, has_dynamics):
        self.model = model
        self.values = values
        self.has_dynamics = has_dynamics
        self._n = values.shape[1]
        self._gravity = None

    q = property(lambda self: self.values[M_ROW + 2 * self._n + 1])
    qd = property(lambda self: self.values[M_ROW + 2 * self._n + 2])
    x = property(lambda self: self.values[M_ROW + 2 * self._n + 3, :3])
    J = property(lambda self: self.values[J_ROWS:J_ROWS + 3])
    Jdot = property(lambda self: self.values[JDOT_ROWS:JDOT_ROWS + 3])
    axes = property(lambda self: self.values[AXES_ROWS:AXES_ROWS + 3])
    axes_rate = property(lambda self: self.values[AXES_RATE_ROWS:AXES_RATE_ROWS + 3])
    M = property(lambda self: self.values[M_ROW:M_ROW + self._n] if self.has_dynamics else None)
    M_inv = property(lambda self: self.values[M_ROW + self._n:M_ROW + 2 * self._n]
                     if self.has_dynamics else None)
    nonlinear = property(lambda self: self.values[M_ROW + 2 * self._n] if self.has_dynamics else None)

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
        idx = np.arange(self._n)
        lo, hi = np.minimum.outer(idx, idx), np.maximum.outer(idx, idx)
        return np.cross(self.axes.T[lo], self.J.T[hi])

    def hessian_contraction(self, u: np.ndarray) -> np.ndarray:
        """S = uᵀH (n×n, symmetric): S[i, k] = uᵀ(z_i × J_k) = (u × z_i)·J_k for i ≤ k."""
        return self.hessian_contraction_with_rate(u, np.zeros(3))[0]

    def hessian_contraction_with_rate(self, u: np.ndarray, u_rate: np.ndarray):
        """(S, dS/dt) in one pass (they share u × z_i): dS/dt = u̇ᵀH + uᵀḢ along q̇, with
        Ḣ[i, k] = ż_i × J_k + z_i × J̇_k (i ≤ k) from Pinocchio's J̇ of the tip frame (its
        angular rows are the axis rates ż)."""
        n = self._n
        S, S_rate = np.empty((n, n)), np.empty((n, n))
        hessian_contraction_into(self.J, self.Jdot, self.axes, self.axes_rate, np.array(as_vector(u, 3, "u")),
                                 np.array(as_vector(u_rate, 3, "u_rate")), S, S_rate)
        return S, S_rate

    def inertia_derivative_quadratic(self, lam: np.ndarray) -> np.ndarray:
        """The vector [λᵀ (∂M/∂q_i) λ]_i [kg·m²·(unit of λ)²/rad], from Pinocchio's RNEA derivatives."""
        return self.model.inertia_derivative_quadratic(self.q, lam)


class ArmModel:
    """The arm's Pinocchio model with its joint names, limits and frames.

    Args:
        urdf_path: URDF file; default the package's ``urdf/lwa4d.urdf``.
        base_frame: frame in which Cartesian quantities are expressed.
        tip_frame: frame whose origin is the controlled tip point.
        pin_model: the Pinocchio model to use instead of the URDF's own (a robot description's:
            grippers locked, limits overridden; ``core/robot/description.py``); the URDF still
            supplies the collision geometry.
        package_dirs: directories that resolve the URDF's ``package://`` mesh paths.
        collision_links: the links whose collision geometry the contact monitor uses (None:
            every moving link).
        name: the robot's name (logs, ``lwa4 analyze``); default the URDF file's stem.
        convex_meshes: the contact monitor uses the convex hull of each collision mesh.
    """

    def __init__(self, urdf_path: str | Path | None = None, base_frame: str = "arm_base_link",
                 tip_frame: str = "arm_ee_link", *, pin_model: pin.Model | None = None,
                 package_dirs=(), collision_links=None, name: str | None = None,
                 convex_meshes: bool = False):
        path = Path(urdf_path) if urdf_path is not None else resources.urdf_path()
        if not path.is_file():
            raise ModelError(f"URDF file not found: {path}")
        if pin_model is not None:
            self.model = pin_model
        else:
            try:
                self.model = pin.buildModelFromUrdf(str(path))
            except Exception as exc:  # Pinocchio raises plain RuntimeError/ValueError
                raise ModelError(f"cannot load URDF {path}: {exc}") from exc
        self.name = name or path.stem
        self.convex_meshes = bool(convex_meshes)
        self.package_dirs = tuple(str(d) for d in package_dirs)
        self.collision_links = None if collision_links is None else tuple(collision_links)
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
        self._base = np.vstack((self._R_base, self._p_base))   # pack_state's ``base``
        self._zero_matrix, self._zero_vector = np.zeros((self.n, self.n)), np.zeros(self.n)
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
        nonlinear are None). ``InvalidInput`` for a q or q̇ of the wrong size or not finite.
        """
        q = kernel_vector(q, self.n, "q")
        qd = kernel_vector(qd, self.n, "qdot")
        model, data, fid = self.model, self.data, self.tip_frame_id
        pin.computeJointJacobiansTimeVariation(model, data, q, qd)
        placement = pin.updateFramePlacement(model, data, fid)   # x is a view into it
        J6 = pin.getFrameJacobian(model, data, fid, _LWA)
        J6dot = pin.getFrameJacobianTimeVariation(model, data, fid, _LWA)
        values = np.empty((state_rows(self.n), self.n))
        if dynamics:
            M_upper = pin.crba(model, data, q)
            M_inv_upper = pin.computeMinverse(model, data, q)
            nonlinear = pin.nonLinearEffects(model, data, q, qd)
        else:
            M_upper = M_inv_upper = self._zero_matrix
            nonlinear = self._zero_vector
        # Pinocchio's algorithms are plain arithmetic (a NaN in gives NaNs out, never an
        # error), so the finiteness check of q and q̇ rides in the packing kernel.
        if not pack_state(q, qd, placement.translation, J6, J6dot, M_upper, M_inv_upper,
                          nonlinear, self._base, values):
            as_vector(q, self.n, "q")
            as_vector(qd, self.n, "qdot")
        return ArmState(self, values, dynamics)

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
