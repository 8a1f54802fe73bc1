"""The self-motion posture controller: paper eq. (2)–(4).

Main task, eq. (2):  τ = M{J⁺(ẍ_d + K_v ė + K_p e − J̇q̇) + θ̈_N} + N_c,   e = x_d − x,
with N_c = g(q) (``paper`` compensation) or C(q,q̇)q̇ + g(q) (``full``, the default).

Sub-task, eq. (3):   ė_N = N g − θ̇_N,   θ̇_N = N q̇,   N = I − J⁺J,   g = ±k∇f (objectives.py).

Eq. (4):             θ̈_N = N ġ − (J⁺J̇J⁺ + J̇⁺) J g + K_N ė_N.

How eq. (4) is implemented: J̇ comes from Pinocchio (frame Jacobian time variation),
J̇⁺ from the closed form of docs/design.md (pseudo_inverse.py), and ġ from the objective's
analytic gradient rate along (q̇, u̇) (for the force objectives the closed form through the
position Hessian and its time derivative). The product (J⁺J̇J⁺ + J̇⁺)Jg is evaluated exactly
as written. It is checked by the tests against the identity (J⁺J̇J⁺ + J̇⁺) = NJ̇⁺, by
J·θ̈_N = 0 at random non-singular states, by ġ against a finite difference of g along the
motion, and by the closed-loop bound on ‖ė_N‖.

Near singularities J⁺ is damped (λ² > 0, see pseudo_inverse.py); J·θ̈_N = 0 then holds
only approximately. Torques are clipped per joint at the URDF effort limits.

One cycle is one call of the kernel ``control_kernel`` (jit.py): pseudo-inverse, objective
(unless it has no compiled form, then ``Objective.subtask`` supplies f, g, ġ), limits,
eq. (2)–(4), saturation and diagnostics, written into one array that ``ControlOutput`` reads.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...errors import InvalidInput
# control_output names: V_ n-vector blocks, T_ 3-vector blocks, S_ scalars
from .control_output import (S_E_N_NORM, S_E_NORM, S_EFFECTIVE_MASS, S_FORCE_MEASURE, S_LAMBDA2,
                             S_OBJECTIVE, S_PHI, S_SATURATED_COUNT, S_SCALE, S_SIGMA_MIN,
                             S_TOO_FAST, SCALARS_START, T_E, T_U, T_X, T_X_D, TASK_START, V_E_N,
                             V_G, V_Q, V_QD, V_SATURATED, V_TAU, V_TAU_RAW, V_THETA_DDOT_N,
                             ControlOutput, output_layout)
from ..numerics.jit import jit
from ..robot.model import (AXES_RATE_ROWS, AXES_ROWS, J_ROWS, JDOT_ROWS, M_ROW, ArmModel,
                           ArmState, as_vector, kernel_vector)
from ..robot.limits import LimitSettings, add_joint_limit_avoidance, speed_scale, speed_scale_rate
from .self_motion_limit import drive_scale, torque_drive_scale
from .objectives import EXTERNAL, FORCE_MEASURE, Objective, force_measure_terms, make_objective
from ..numerics.pseudo_inverse import (DampingSettings, pseudo_inverse_into,
                                       pseudo_inverse_rate_times)
from ..numerics.small_linalg import dot, mat_t_vec, mat_vec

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


# --- the cycle's kernel ------------------------------------------------------------------
# params (``PostureController._params``): scalars, then kp, kv (3 each), then n-vectors
(_P_SIGNED_K, _P_OBJECTIVE, _P_SIGMA_THRESHOLD, _P_LAMBDA_MAX, _P_MARGIN, _P_LIMIT_GAIN,
 _P_SPEED_FRACTION, _P_SATURATE) = range(8)
_P_KP, _P_KV, _P_VECTORS = 8, 11, 14
(_P_KN, _P_EFFORT, _P_LOWER, _P_UPPER, _P_VELOCITY) = range(5)

OK, BAD_INPUT, ZERO_DIRECTION, NON_FINITE_TORQUE = 0, 1, 2, 3   # control_kernel's status


@jit
def control_kernel(state, x_d, xd_d, xdd_d, u_in, u_rate, external, params, compensation, out):
    """One cycle of eq. (2)–(4) into ``out`` (layout ``output_layout``); returns a status.

    state: ``ArmState.values``; x_d, ẋ_d, ẍ_d [m, m/s, m/s²]; u_in (not yet unit), u̇ [1/s];
    external: [f, g, ġ] when the objective has no compiled form (else unused); params: gains,
    settings and limits; compensation: N_c [N·m].
    """
    n = state.shape[1]
    for c in range(3):
        if not (math.isfinite(x_d[c]) and math.isfinite(xd_d[c]) and math.isfinite(xdd_d[c])
                and math.isfinite(u_in[c]) and math.isfinite(u_rate[c])):
            return BAD_INPUT
    u_norm = math.sqrt(dot(u_in, u_in))
    if u_norm < 1e-9:
        return ZERO_DIRECTION
    u = u_in / u_norm
    J, Jdot = state[J_ROWS:J_ROWS + 3], state[JDOT_ROWS:JDOT_ROWS + 3]
    axes, axes_rate = state[AXES_ROWS:AXES_ROWS + 3], state[AXES_RATE_ROWS:AXES_RATE_ROWS + 3]
    M, M_inv = state[M_ROW:M_ROW + n], state[M_ROW + n:M_ROW + 2 * n]
    q, qd, x = state[M_ROW + 2 * n + 1], state[M_ROW + 2 * n + 2], state[M_ROW + 2 * n + 3, :3]
    vectors = params[_P_VECTORS:].reshape(5, n)

    J_pinv, A_inv, N = np.empty((n, 3)), np.empty((3, 3)), np.empty((n, n))
    lam2, sigma_min = pseudo_inverse_into(J, params[_P_SIGMA_THRESHOLD], params[_P_LAMBDA_MAX],
                                          J_pinv, A_inv, N)

    # sub-task vector g: objective + joint-limit avoidance, scaled for the speed limits
    g, g_rate = np.empty(n), np.empty(n)
    if params[_P_OBJECTIVE] == FORCE_MEASURE:
        objective_value = force_measure_terms(J, Jdot, axes, axes_rate, u, u_rate, g, g_rate)
        signed_k = params[_P_SIGNED_K]
        for i in range(n):
            g[i] *= signed_k
            g_rate[i] *= signed_k
    else:
        objective_value = external[0]
        g[:] = external[1:1 + n]
        g_rate[:] = external[1 + n:1 + 2 * n]
    add_joint_limit_avoidance(q, qd, vectors[_P_LOWER], vectors[_P_UPPER], params[_P_MARGIN],
                              params[_P_LIMIT_GAIN], g, g_rate)
    task_velocity, null_velocity = np.empty(n), np.empty(n)
    mat_vec(J_pinv, xd_d, task_velocity)
    mat_vec(N, g, null_velocity)
    scale, active, task_too_fast = speed_scale(task_velocity, null_velocity, vectors[_P_VELOCITY],
                                               params[_P_SPEED_FRACTION])
    Jg, tmp_m, tmp_n, tmp2_n = np.empty(3), np.empty(3), np.empty(n), np.empty(n)
    if scale < 1.0:
        scale_rate = 0.0
        if active >= 0:
            # ṫ = J̇⁺ẋ_d + J⁺ẍ_d and v̇ = Ṅg + Nġ with Ṅg = −J̇⁺Jg − J⁺J̇g
            task_rate, null_rate = np.empty(n), np.empty(n)
            pseudo_inverse_rate_times(J, Jdot, J_pinv, A_inv, xd_d, task_rate)
            mat_vec(J_pinv, xdd_d, tmp_n)
            task_rate += tmp_n
            mat_vec(N, g_rate, null_rate)
            mat_vec(J, g, Jg)
            pseudo_inverse_rate_times(J, Jdot, J_pinv, A_inv, Jg, tmp_n)
            mat_vec(Jdot, g, tmp_m)
            mat_vec(J_pinv, tmp_m, tmp2_n)
            null_rate -= tmp_n + tmp2_n
            scale_rate = speed_scale_rate(scale, active, task_rate, null_velocity, null_rate)
        for i in range(n):
            g_rate[i] = scale * g_rate[i] + scale_rate * g[i]
            g[i] = scale * g[i]

    # eq. (3): sub-task error
    e_N = np.empty(n)
    mat_vec(N, g - qd, e_N)
    # eq. (4): θ̈_N = N ġ − (J⁺J̇J⁺ + J̇⁺) J g + K_N ė_N
    theta_ddot_N = np.empty(n)
    mat_vec(N, g_rate, theta_ddot_N)
    mat_vec(J, g, Jg)
    mat_vec(J_pinv, Jg, tmp_n)
    mat_vec(Jdot, tmp_n, tmp_m)
    mat_vec(J_pinv, tmp_m, tmp_n)
    pseudo_inverse_rate_times(J, Jdot, J_pinv, A_inv, Jg, tmp2_n)
    kn = vectors[_P_KN]
    for i in range(n):
        theta_ddot_N[i] += kn[i] * e_N[i] - (tmp_n[i] + tmp2_n[i])
    # eq. (2): main task, e = x_d − x
    e, task_acc = np.empty(3), np.empty(3)
    mat_vec(J, qd, tmp_m)
    mat_vec(Jdot, qd, task_acc)
    for c in range(3):
        e[c] = x_d[c] - x[c]
        task_acc[c] = (xdd_d[c] + params[_P_KV + c] * (xd_d[c] - tmp_m[c]) + params[_P_KP + c] * e[c]
                       - task_acc[c])
    mat_vec(J_pinv, task_acc, tmp_n)
    # speed limits at the acceleration level (self_motion_limit.py): θ̈_N = B + s_a D
    brake, drive = np.empty(n), np.empty(n)
    mat_vec(N, qd, brake)
    for i in range(n):
        brake[i] *= -kn[i]
        drive[i] = theta_ddot_N[i] - brake[i]
    drive_s = drive_scale(qd, tmp_n, brake, drive, kn, vectors[_P_VELOCITY], params[_P_SPEED_FRACTION])
    if params[_P_SATURATE] != 0.0:   # the effort rows: τ₀ = M(a + B) + N_c, τ_D = M D
        tau_0, tau_drive = np.empty(n), np.empty(n)
        mat_vec(M, tmp_n + brake, tau_0)
        tau_0 += compensation
        mat_vec(M, drive, tau_drive)
        drive_s = torque_drive_scale(drive_s, tau_0, tau_drive, vectors[_P_EFFORT])
    if drive_s < 1.0:   # = eq. (3)–(4) with g ← s_a g, ġ ← s_a ġ: report ė_N and g of that
        for i in range(n):
            theta_ddot_N[i] = brake[i] + drive_s * drive[i]
            g[i] *= drive_s
        mat_vec(N, g - qd, e_N)
        scale *= drive_s
    tmp_n += theta_ddot_N
    tau_raw = out[V_TAU_RAW * n:(V_TAU_RAW + 1) * n]
    mat_vec(M, tmp_n, tau_raw)
    tau_raw += compensation
    if not math.isfinite(dot(tau_raw, tau_raw)):
        # Unreachable for finite, validated inputs; kept as the last line of defence.
        return NON_FINITE_TORQUE

    effort = vectors[_P_EFFORT]
    saturated = 0
    for i in range(n):
        limit = effort[i]
        over = abs(tau_raw[i]) > limit
        saturated += over
        out[V_SATURATED * n + i] = 1.0 if over else 0.0
        value = tau_raw[i]
        if params[_P_SATURATE] != 0.0:
            value = min(max(value, -limit), limit)
        out[V_TAU * n + i] = value
        out[V_E_N * n + i] = e_N[i]
        out[V_THETA_DDOT_N * n + i] = theta_ddot_N[i]
        out[V_G * n + i] = g[i]
        out[V_Q * n + i] = q[i]
        out[V_QD * n + i] = qd[i]
    task = TASK_START * n
    for c in range(3):
        out[task + 3 * T_X + c] = x[c]
        out[task + 3 * T_X_D + c] = x_d[c]
        out[task + 3 * T_E + c] = e[c]
        out[task + 3 * T_U + c] = u[c]

    w, lam = np.empty(n), np.empty(n)
    mat_t_vec(J, u, w)
    mat_vec(M_inv, w, lam)
    force_measure, w_lam = dot(w, w), dot(w, lam)
    scalars = task + SCALARS_START
    out[scalars + S_OBJECTIVE] = objective_value
    out[scalars + S_FORCE_MEASURE] = force_measure
    out[scalars + S_PHI] = 1.0 / math.sqrt(force_measure) if force_measure > 0 else math.inf
    out[scalars + S_EFFECTIVE_MASS] = 1.0 / w_lam if w_lam > 0 else math.inf
    out[scalars + S_SIGMA_MIN] = sigma_min
    out[scalars + S_LAMBDA2] = lam2
    out[scalars + S_SCALE] = scale
    out[scalars + S_TOO_FAST] = 1.0 if task_too_fast else 0.0
    out[scalars + S_E_NORM] = math.sqrt(dot(e, e))
    out[scalars + S_E_N_NORM] = math.sqrt(dot(e_N, e_N))
    out[scalars + S_SATURATED_COUNT] = saturated
    return OK


_NO_EXTERNAL = np.zeros(1)


def _repacking(name: str, check=None) -> property:
    """A PostureController setting whose assignment (after ``check``) re-packs the kernel's
    params on the next cycle."""
    def get(self):
        return getattr(self, "_" + name)

    def set_(self, value):
        setattr(self, "_" + name, check(value) if check else value)
        self._params = None
    return property(get, set_)


def _objective_instance(objective):
    return make_objective(objective) if isinstance(objective, str) else objective


def _known_compensation(compensation):
    if compensation not in COMPENSATIONS:
        raise InvalidInput(f"unknown compensation {compensation!r}; accepted: {', '.join(COMPENSATIONS)}")
    return compensation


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

    Every setting may be replaced between cycles (attribute assignment or ``set_gains``).
    """

    def __init__(self, model: ArmModel, objective: Objective | str = "minimize_force",
                 gains: Gains = Gains(), compensation: str = "full",
                 damping: DampingSettings = DampingSettings(),
                 limits: LimitSettings = LimitSettings(), saturate: bool = True):
        self.model = model
        self._layout = output_layout(model.n)
        self._params = None
        self._params_external = None   # _params with the objective taken from `external`
        self.objective = objective
        self.set_gains(gains)
        self.compensation = compensation
        self.damping = damping
        self.limits = limits
        self.saturate = saturate

    objective = _repacking("objective", _objective_instance)
    compensation = _repacking("compensation", _known_compensation)
    damping = _repacking("damping")
    limits = _repacking("limits")
    saturate = _repacking("saturate", bool)

    def set_gains(self, gains: Gains) -> None:
        """Validate and install new gains (raises ``InvalidInput``, nothing changes then)."""
        vectors = gains.vectors(3, self.model.n)
        self.gains = gains
        self._kp, self._kv, self._kn, self._k = vectors
        self._params = None

    def _pack_params(self) -> np.ndarray:
        objective, lim, limits = self._objective, self.model.limits, self._limits
        scalars = [self._k if objective.ascend else -self._k, objective.kernel_objective,
                   self._damping.sigma_threshold, self._damping.lambda_max, limits.joint_limit_margin,
                   limits.joint_limit_gain, limits.speed_limit_fraction, 1.0 if self._saturate else 0.0]
        return np.concatenate((np.array(scalars, dtype=float), self._kp, self._kv, self._kn, lim.effort,
                               lim.lower, lim.upper, lim.velocity))

    def compute(self, q, qd, x_desired, xd_desired, xdd_desired, u, u_rate=None) -> ControlOutput:
        """Torque of eq. (2) for state (q [rad], q̇ [rad/s]), desired tip motion (x_d [m],
        ẋ_d [m/s], ẍ_d [m/s²]) and force direction u (unit, base frame) changing at u̇ [1/s]."""
        state = self.model.state(q, qd)
        return self.compute_from_state(state, x_desired, xd_desired, xdd_desired, u, u_rate)

    def compute_from_state(self, state: ArmState, x_desired, xd_desired, xdd_desired, u,
                           u_rate=None, subtask=None) -> ControlOutput:
        """As ``compute`` for an already evaluated snapshot (with dynamics).

        ``subtask``: (f, g [rad/s], ġ [rad/s²]) computed by the caller (e.g. the objective
        at the contact point, ``contact_objective.py``) instead of the configured objective's."""
        x_d = kernel_vector(x_desired, 3, "x_desired")
        xd_d = kernel_vector(xd_desired, 3, "xd_desired")
        xdd_d = kernel_vector(xdd_desired, 3, "xdd_desired")
        u_in = kernel_vector(u, 3, "force direction u")
        u_rate = np.zeros(3) if u_rate is None else kernel_vector(u_rate, 3, "u_rate")
        if not state.has_dynamics:
            raise InvalidInput("the controller needs a state with dynamics (ArmModel.state(q, qd))")
        params = self._params
        if params is None:
            params = self._params = self._pack_params()
            self._params_external = None
        objective = self._objective
        if objective.kernel_objective == FORCE_MEASURE and subtask is None:
            external = _NO_EXTERNAL
        else:
            if subtask is None:   # (a given subtask needs no u: the kernel checks the inputs)
                self._check_inputs(x_d, xd_d, xdd_d, u_in, u_rate)
                value, g, g_rate = objective.subtask(state, unit_direction(u_in), u_rate, self._k)
            else:
                value, g, g_rate = subtask
                if self._params_external is None:   # the kernel must take g, ġ from `external`
                    self._params_external = params.copy()
                    self._params_external[_P_OBJECTIVE] = EXTERNAL
                params = self._params_external
            external = np.concatenate(((value,), g, g_rate), dtype=float)
            if external.shape != (1 + 2 * self.model.n,):   # the kernel does not bound-check
                raise InvalidInput(f"objective {objective.name!r} must give g and ġ of "
                                   f"{self.model.n} values each")
        compensation = state.nonlinear if self._compensation == "full" else state.gravity
        values = np.empty(self._layout["size"])
        status = control_kernel(state.values, x_d, xd_d, xdd_d, u_in, u_rate, external, params,
                                compensation, values)
        if status != OK:
            self._check_inputs(x_d, xd_d, xdd_d, u_in, u_rate)
            # Unreachable for finite, validated inputs; kept as the last line of defence.
            raise InvalidInput("controller produced a non-finite torque")
        return ControlOutput(values, self._layout)

    @staticmethod
    def _check_inputs(x_d, xd_d, xdd_d, u, u_rate) -> None:
        """``InvalidInput`` naming the first bad input (the kernel only reports that one is)."""
        as_vector(x_d, 3, "x_desired")
        as_vector(xd_d, 3, "xd_desired")
        as_vector(xdd_d, 3, "xdd_desired")
        unit_direction(u)
        as_vector(u_rate, 3, "u_rate")
