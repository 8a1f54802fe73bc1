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

One cycle is one call of the kernel ``control_kernel`` (jit.py): pseudo-inverse, objective
(unless it has no compiled form, then ``Objective.subtask`` supplies f, g, ġ), limits,
eq. (2)–(4), saturation and diagnostics, written into one array that ``ControlOutput`` reads.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..errors import InvalidInput
from .jit import jit
from .model import ArmModel, ArmState, as_vector, kernel_vector
from .limits import LimitSettings, add_joint_limit_avoidance, speed_scale, speed_scale_rate
from .objectives import FORCE_MEASURE, Objective, force_measure_terms, make_objective
from .pseudo_inverse import DampingSettings, pseudo_inverse_into, pseudo_inverse_rate_times
from .small_linalg import dot, mat_t_vec, mat_vec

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


# --- layout of ControlOutput.values: n-vectors, then 3-vectors, then scalars -------------
VECTOR_FIELDS = ("tau", "tau_unsaturated", "saturated", "subtask_error", "null_space_acceleration",
                 "subtask_vector", "q", "qd")
TASK_FIELDS = ("x", "x_desired", "tip_error", "u")
SCALAR_FIELDS = ("objective", "force_measure", "force_transmission_ratio", "effective_mass",
                 "sigma_min", "damping_squared", "null_space_scale", "task_exceeds_speed_limit",
                 "tip_error_norm", "subtask_error_norm", "saturated_count")
(_TAU, _TAU_RAW, _SATURATED, _E_N, _THETA_DDOT_N, _G, _Q, _QD) = range(len(VECTOR_FIELDS))
(_X, _X_D, _E, _U) = range(len(TASK_FIELDS))
(_OBJECTIVE, _FORCE_MEASURE, _PHI, _EFFECTIVE_MASS, _SIGMA_MIN, _LAMBDA2, _SCALE, _TOO_FAST,
 _E_NORM, _E_N_NORM, _SATURATED_COUNT) = range(len(SCALAR_FIELDS))
_TASK_START = len(VECTOR_FIELDS)                  # × n
_SCALARS_START = 3 * len(TASK_FIELDS)             # + _TASK_START × n


@lru_cache(maxsize=8)
def output_layout(n: int) -> dict:
    """{field: slice or index} into ``ControlOutput.values`` for an n-joint arm (for loggers)."""
    layout = {name: slice(i * n, (i + 1) * n) for i, name in enumerate(VECTOR_FIELDS)}
    base = len(VECTOR_FIELDS) * n
    layout.update({name: slice(base + 3 * i, base + 3 * i + 3) for i, name in enumerate(TASK_FIELDS)})
    base += 3 * len(TASK_FIELDS)
    layout.update({name: base + i for i, name in enumerate(SCALAR_FIELDS)})
    layout["size"] = base + len(SCALAR_FIELDS)
    return layout


class _Vector:
    """A vector field of ControlOutput: a view of its ``values``."""

    __slots__ = ("name",)

    def __set_name__(self, owner, name):
        self.name = name

    def __get__(self, obj, owner=None):
        return self if obj is None else obj.values[obj._layout[self.name]]


class _Scalar(_Vector):
    __slots__ = ()

    def __get__(self, obj, owner=None):
        return self if obj is None else float(obj.values[obj._layout[self.name]])


class ControlOutput:
    """One control cycle's torque and diagnostics (all in the base frame, SI units).

    The fields are read from one packed array ``values`` (layout: ``output_layout(n)``);
    vector fields are views of it, so a logger can also copy ``values`` whole.
    """

    __slots__ = ("values", "_layout")

    tau = _Vector()                      # applied command after saturation [N·m]
    tau_unsaturated = _Vector()          # eq. (2) before saturation [N·m]
    x = _Vector()                        # tip position [m]
    x_desired = _Vector()                # desired tip position [m]
    tip_error = _Vector()                # e = x_d − x [m]
    subtask_error = _Vector()            # ė_N = N g − N q̇ [rad/s]
    null_space_acceleration = _Vector()  # θ̈_N [rad/s²]
    subtask_vector = _Vector()           # g [rad/s]
    u = _Vector()                        # unit force direction
    objective = _Scalar()                # f(q; u) of the active objective
    force_measure = _Scalar()            # uᵀJJᵀu [m²]
    force_transmission_ratio = _Scalar()  # φ = (uᵀJJᵀu)^(−1/2) [1/m]
    effective_mass = _Scalar()           # m_u = 1/(uᵀJM⁻¹Jᵀu) [kg]
    sigma_min = _Scalar()                # smallest singular value of J [m]
    damping_squared = _Scalar()          # λ² used in J⁺ [m²]
    null_space_scale = _Scalar()         # s applied to N g for the speed limits (limits.py)
    tip_error_norm = _Scalar()           # ‖e‖ [m]
    subtask_error_norm = _Scalar()       # ‖ė_N‖ [rad/s]

    def __init__(self, values: np.ndarray, layout: dict):
        self.values = values
        self._layout = layout

    @property
    def saturated(self) -> np.ndarray:
        """bool per joint: |eq. (2) torque| above the effort limit."""
        return self.values[self._layout["saturated"]] != 0.0

    @property
    def task_exceeds_speed_limit(self) -> bool:
        """The main task alone needs more than f·q̇_max (limits.py)."""
        return bool(self.values[self._layout["task_exceeds_speed_limit"]] != 0.0)

    def __repr__(self):
        return f"ControlOutput(tau={self.tau!r}, tip_error_norm={self.tip_error_norm:.3g})"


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
    J, Jdot = state[0:3], state[3:6]
    M, M_inv = state[12:12 + n], state[12 + n:12 + 2 * n]
    q, qd, x = state[13 + 2 * n], state[14 + 2 * n], state[15 + 2 * n, :3]
    vectors = params[_P_VECTORS:].reshape(5, n)

    J_pinv, A_inv, N = np.empty((n, 3)), np.empty((3, 3)), np.empty((n, n))
    lam2, sigma_min = pseudo_inverse_into(J, params[_P_SIGMA_THRESHOLD], params[_P_LAMBDA_MAX],
                                          J_pinv, A_inv, N)

    # sub-task vector g: objective + joint-limit avoidance, scaled for the speed limits
    g, g_rate = np.empty(n), np.empty(n)
    if params[_P_OBJECTIVE] == FORCE_MEASURE:
        objective_value = force_measure_terms(J, Jdot, state[6:9], state[9:12], u, u_rate, g, g_rate)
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
    tmp_n += theta_ddot_N
    tau_raw = out[_TAU_RAW * n:(_TAU_RAW + 1) * n]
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
        out[_SATURATED * n + i] = 1.0 if over else 0.0
        value = tau_raw[i]
        if params[_P_SATURATE] != 0.0:
            value = min(max(value, -limit), limit)
        out[_TAU * n + i] = value
        out[_E_N * n + i] = e_N[i]
        out[_THETA_DDOT_N * n + i] = theta_ddot_N[i]
        out[_G * n + i] = g[i]
        out[_Q * n + i] = q[i]
        out[_QD * n + i] = qd[i]
    task = _TASK_START * n
    for c in range(3):
        out[task + 3 * _X + c] = x[c]
        out[task + 3 * _X_D + c] = x_d[c]
        out[task + 3 * _E + c] = e[c]
        out[task + 3 * _U + c] = u[c]

    w, lam = np.empty(n), np.empty(n)
    mat_t_vec(J, u, w)
    mat_vec(M_inv, w, lam)
    force_measure, w_lam = dot(w, w), dot(w, lam)
    scalars = task + _SCALARS_START
    out[scalars + _OBJECTIVE] = objective_value
    out[scalars + _FORCE_MEASURE] = force_measure
    out[scalars + _PHI] = 1.0 / math.sqrt(force_measure) if force_measure > 0 else math.inf
    out[scalars + _EFFECTIVE_MASS] = 1.0 / w_lam if w_lam > 0 else math.inf
    out[scalars + _SIGMA_MIN] = sigma_min
    out[scalars + _LAMBDA2] = lam2
    out[scalars + _SCALE] = scale
    out[scalars + _TOO_FAST] = 1.0 if task_too_fast else 0.0
    out[scalars + _E_NORM] = math.sqrt(dot(e, e))
    out[scalars + _E_N_NORM] = math.sqrt(dot(e_N, e_N))
    out[scalars + _SATURATED_COUNT] = saturated
    return OK


_NO_EXTERNAL = np.zeros(1)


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
        self.objective = objective
        self.set_gains(gains)
        self.compensation = compensation
        self.damping = damping
        self.limits = limits
        self.saturate = saturate

    # settings: each assignment re-packs the kernel's params
    def _setting(name, check=None):
        def get(self):
            return getattr(self, "_" + name)

        def set_(self, value):
            setattr(self, "_" + name, check(value) if check else value)
            self._params = None
        return property(get, set_)

    def _check_objective(objective):
        return make_objective(objective) if isinstance(objective, str) else objective

    def _check_compensation(compensation):
        if compensation not in COMPENSATIONS:
            raise InvalidInput(f"unknown compensation {compensation!r}; accepted: {', '.join(COMPENSATIONS)}")
        return compensation

    objective = _setting("objective", _check_objective)
    compensation = _setting("compensation", _check_compensation)
    damping = _setting("damping")
    limits = _setting("limits")
    saturate = _setting("saturate", bool)
    del _setting, _check_objective, _check_compensation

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
                           u_rate=None) -> ControlOutput:
        """As ``compute`` for an already evaluated snapshot (with dynamics)."""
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
        objective = self._objective
        if objective.kernel_objective == FORCE_MEASURE:
            external = _NO_EXTERNAL
        else:
            self._check_inputs(x_d, xd_d, xdd_d, u_in, u_rate)
            value, g, g_rate = objective.subtask(state, unit_direction(u_in), u_rate, self._k)
            external = np.concatenate(((value,), g, g_rate))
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
