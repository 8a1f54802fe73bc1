"""The self-motion posture controller: paper eq. (2)–(4).

Main task, eq. (2):  τ = M{J⁺(ẍ_d + K_v ė + K_p e − J̇q̇) + θ̈_N} + N_c,   e = x_d − x,
with N_c = g(q) (``paper`` compensation) or C(q,q̇)q̇ + g(q) (``full``, the default).

Sub-task, eq. (3):   ė_N = N g − θ̇_N,   θ̇_N = N q̇,   N = I − J⁺J,   g = ±k∇f (objectives.py).

Eq. (4):             θ̈_N = N ġ − (J⁺J̇J⁺ + J̇⁺) J g + K_N ė_N.

How eq. (4) is implemented: J̇ comes from Pinocchio (frame Jacobian time variation),
J̇⁺ from the closed form of DESIGN.md (pseudo_inverse.py), and ġ from the objective's
analytic gradient rate along (q̇, u̇) (for the force objectives the closed form through the
position Hessian and its time derivative). The product (J⁺J̇J⁺ + J̇⁺)Jg is evaluated exactly
as written. It is checked by the tests against the identity (J⁺J̇J⁺ + J̇⁺) = NJ̇⁺, by
J·θ̈_N = 0 at random non-singular states, by ġ against a finite difference of g along the
motion, and by the closed-loop bound on ‖ė_N‖.

Near singularities J⁺ is damped (λ² > 0, see pseudo_inverse.py); J·θ̈_N = 0 then holds
only approximately. Torques are clipped per joint at the URDF effort limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InvalidInput
from .model import ArmModel, ArmState, as_vector
from .limits import LimitSettings, joint_limit_avoidance, null_space_speed_scale, speed_scale_rate
from .objectives import Objective, make_objective
from .pseudo_inverse import DampingSettings, damped_pseudo_inverse

COMPENSATIONS = ("full", "paper")


def _gain(value, size: int, name: str) -> np.ndarray:
    """A scalar or per-axis gain as a non-negative finite vector."""
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.size == 1:
        arr = np.full(size, float(arr[0]))
    if arr.shape != (size,) or not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise InvalidInput(f"gain {name} must be a finite number >= 0 or {size} of them, got {value!r}")
    return arr


@dataclass(frozen=True)
class Gains:
    """Controller gains: K_p [1/s²], K_v [1/s] (task space, scalar or 3 values),
    K_N [1/s] (null space, scalar or n values), k (objective gain, [rad/s per unit of ∇f])."""

    kp: object = 400.0
    kv: object = 40.0
    kn: object = 50.0
    k: float = 2.0

    def vectors(self, m: int, n: int):
        k = float(self.k)
        if not np.isfinite(k) or k < 0:
            raise InvalidInput(f"gain k must be a finite number >= 0, got {self.k!r}")
        return _gain(self.kp, m, "kp"), _gain(self.kv, m, "kv"), _gain(self.kn, n, "kn"), k


def unit_direction(u) -> np.ndarray:
    """u normalised to unit length; ``InvalidInput`` for a zero or non-finite vector."""
    u = as_vector(u, 3, "force direction u")
    norm = math.sqrt(float(u @ u))
    if norm < 1e-9:
        raise InvalidInput(f"force direction u must be non-zero, got {u.tolist()}")
    return u / norm


@dataclass
class ControlOutput:
    """One control cycle's torque and diagnostics (all in the base frame, SI units)."""

    tau: np.ndarray                 # applied command after saturation [N·m]
    tau_unsaturated: np.ndarray     # eq. (2) before saturation [N·m]
    saturated: np.ndarray           # bool per joint
    x: np.ndarray                   # tip position [m]
    x_desired: np.ndarray           # desired tip position [m]
    tip_error: np.ndarray           # e = x_d − x [m]
    subtask_error: np.ndarray       # ė_N = N g − N q̇ [rad/s]
    null_space_acceleration: np.ndarray  # θ̈_N [rad/s²]
    subtask_vector: np.ndarray      # g [rad/s]
    u: np.ndarray                   # unit force direction
    objective: float                # f(q; u) of the active objective
    force_measure: float            # uᵀJJᵀu [m²]
    force_transmission_ratio: float  # φ = (uᵀJJᵀu)^(−1/2) [1/m]
    effective_mass: float           # m_u = 1/(uᵀJM⁻¹Jᵀu) [kg]
    sigma_min: float                # smallest singular value of J [m]
    damping_squared: float          # λ² used in J⁺ [m²]
    null_space_scale: float = 1.0   # s applied to N g for the speed limits (limits.py)
    task_exceeds_speed_limit: bool = False  # the main task alone needs > f·q̇_max

    @property
    def tip_error_norm(self) -> float:
        """‖e‖ [m]."""
        return math.sqrt(self.tip_error @ self.tip_error)

    @property
    def subtask_error_norm(self) -> float:
        """‖ė_N‖ [rad/s]."""
        return math.sqrt(self.subtask_error @ self.subtask_error)


class PostureController:
    """Computed-torque tip tracking with a self-motion sub-task, eq. (2)–(4).

    Args:
        model: the arm model (limits, dynamics).
        objective: an ``Objective`` or its registered name.
        gains: ``Gains``.
        compensation: ``"full"`` (N_c = Cq̇ + g) or ``"paper"`` (N_c = g).
        damping: singularity damping of J⁺.
        limits: joint-limit avoidance and speed scaling of the self-motion (limits.py).
        saturate: clip τ at the URDF effort limits.
    """

    def __init__(self, model: ArmModel, objective: Objective | str = "minimize_force",
                 gains: Gains = Gains(), compensation: str = "full",
                 damping: DampingSettings = DampingSettings(),
                 limits: LimitSettings = LimitSettings(), saturate: bool = True):
        self.model = model
        self.objective = make_objective(objective) if isinstance(objective, str) else objective
        self.set_gains(gains)
        if compensation not in COMPENSATIONS:
            raise InvalidInput(f"unknown compensation {compensation!r}; accepted: {', '.join(COMPENSATIONS)}")
        self.compensation = compensation
        self.damping = damping
        self.limits = limits
        self.saturate = saturate

    def set_gains(self, gains: Gains) -> None:
        """Validate and install new gains (raises ``InvalidInput``, nothing changes then)."""
        vectors = gains.vectors(3, self.model.n)
        self.gains = gains
        self._kp, self._kv, self._kn, self._k = vectors

    def compute(self, q, qd, x_desired, xd_desired, xdd_desired, u, u_rate=None) -> ControlOutput:
        """Torque of eq. (2) for state (q [rad], q̇ [rad/s]), desired tip motion (x_d [m],
        ẋ_d [m/s], ẍ_d [m/s²]) and force direction u (unit, base frame) changing at u̇ [1/s]."""
        state = self.model.state(q, qd)
        return self.compute_from_state(state, x_desired, xd_desired, xdd_desired, u, u_rate)

    def compute_from_state(self, state: ArmState, x_desired, xd_desired, xdd_desired, u,
                           u_rate=None) -> ControlOutput:
        """As ``compute`` for an already evaluated snapshot."""
        x_d = as_vector(x_desired, 3, "x_desired")
        xd_d = as_vector(xd_desired, 3, "xd_desired")
        xdd_d = as_vector(xdd_desired, 3, "xdd_desired")
        u = unit_direction(u)
        u_rate = np.zeros(3) if u_rate is None else as_vector(u_rate, 3, "u_rate")
        J, Jdot, qd = state.J, state.Jdot, state.qd

        pinv = damped_pseudo_inverse(J, self.damping)
        J_pinv, N = pinv.J_pinv, pinv.null_space_projector

        # sub-task vector g: objective + joint-limit avoidance, scaled for the speed limits
        objective_value, g, g_rate = self.objective.subtask(state, u, u_rate, self._k)
        lim = self.model.limits
        g_lim, g_lim_rate = joint_limit_avoidance(state.q, qd, lim.lower, lim.upper, self.limits)
        g, g_rate = g + g_lim, g_rate + g_lim_rate
        task_velocity, null_velocity = J_pinv @ xd_d, N @ g
        scale, active, task_too_fast = null_space_speed_scale(
            task_velocity, null_velocity, lim.velocity, self.limits.speed_limit_fraction)
        if scale < 1.0:
            scale_rate = 0.0
            if active >= 0:
                # ṫ = J̇⁺ẋ_d + J⁺ẍ_d and v̇ = Ṅg + Nġ with Ṅg = −J̇⁺Jg − J⁺J̇g
                task_rate = pinv.rate_times(Jdot, xd_d) + J_pinv @ xdd_d
                null_rate = N @ g_rate - pinv.rate_times(Jdot, J @ g) - J_pinv @ (Jdot @ g)
                scale_rate = speed_scale_rate(scale, active, task_rate, null_velocity, null_rate)
            g, g_rate = scale * g, scale * g_rate + scale_rate * g
        # eq. (3): sub-task error
        e_N = N @ (g - qd)
        # eq. (4)
        Jg = J @ g
        theta_ddot_N = (N @ g_rate - (J_pinv @ (Jdot @ (J_pinv @ Jg)) + pinv.rate_times(Jdot, Jg))
                        + self._kn * e_N)
        # eq. (2): main task
        e = x_d - state.x
        e_rate = xd_d - J @ qd
        task_acc = xdd_d + self._kv * e_rate + self._kp * e - Jdot @ qd
        compensation = state.nonlinear if self.compensation == "full" else state.gravity
        tau_raw = state.M @ (J_pinv @ task_acc + theta_ddot_N) + compensation

        limit = self.model.limits.effort
        if not math.isfinite(tau_raw @ tau_raw):
            # Unreachable for finite, validated inputs; kept as the last line of defence.
            raise InvalidInput("controller produced a non-finite torque")
        tau = np.minimum(np.maximum(tau_raw, -limit), limit) if self.saturate else tau_raw.copy()

        w = J.T @ u
        force_measure = float(w @ w)
        lam = state.M_inv @ w
        return ControlOutput(
            tau=tau, tau_unsaturated=tau_raw, saturated=np.abs(tau_raw) > limit,
            x=state.x, x_desired=x_d, tip_error=e, subtask_error=e_N,
            null_space_acceleration=theta_ddot_N, subtask_vector=g, u=u,
            objective=objective_value, force_measure=force_measure,
            force_transmission_ratio=float(1.0 / np.sqrt(force_measure)) if force_measure > 0 else float("inf"),
            effective_mass=float(1.0 / (w @ lam)) if w @ lam > 0 else float("inf"),
            sigma_min=pinv.sigma_min, damping_squared=pinv.damping_squared,
            null_space_scale=scale, task_exceeds_speed_limit=task_too_fast)
