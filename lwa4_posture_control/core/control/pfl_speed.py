"""The objective ``maximize_pfl_speed``: the self-motion raises the path speed that the
ISO/TS 15066 limit permits (DESIGN.md "What the posture buys, in ISO units"). Not a
certified safety function.

The measure. For every pair i (each arm link × each body point, ``path_scaling.near_pairs``)
near the person, with p_i held fixed in its link, u_i = (c_i − p_i)/‖c_i − p_i‖
toward the sphere's centre c_i, J_i (3×n), w_i = J_iᵀu_i, the tip's J⁺ and x′ = dx/dτ [m/s]:

    a_i = w_iᵀ J⁺x′                     the path's approach speed at full speed [m/s]
    h_i = w_iᵀ M⁻¹ w_i = 1/m_R,i,   μ_i = (1/m_H + h_i)⁻¹       [1/kg], [kg]
    r_i = a_i / V_i = a_i √(μ_i k) / (safety_factor · F_T)     the slow-down the pair asks, 1/σ*_i
    d̂_i = d_i − T_a a_i                 where the path at full speed takes the pair within T_a [m]
    ρ_i = c(d̂_i) r_i,   c(d) = smoothstep((D − d)/δ), δ = ``CLEARANCE_BAND``, D = ``pfl_distance``
    f = (1/β) log(e^β + Σ_{i: c > 0} e^{β ρ_i})                 smooth max(1, ρ_i), β = ``SMOOTHNESS``

f is a smooth form of 1/σ, the lap-time density dt/dτ the governor imposes (σ = min(1,
min_i σ*_i) within D, 1 beyond). Descending f (g = −k∇f) lowers m_R (through μ), lowers the
path's approach a_i (a posture in which the path carries the point less toward the person) and
buys clearance (c falls to 0 at D: a pair beyond D does not bind). The smooth maximum keeps
∇f continuous when the binding pair switches, so there is no blend of pairs.

Looking ahead (T_a = ``LOOK_AHEAD_TIME``; 0 in ``PflSpeedMeasure`` unless given). With the
present distance alone (T_a = 0) a pair enters the objective only when it enters D, with the
path already at full speed toward the person: on the LWA4D the posture then had no time left
to change before the binding stretch, whose σ* the self-motion can raise only by a few
hundredths over ~0.5 rad of posture (docs/posture-suite.md, "Why it was inert").
The path's own approach a_i is known (x′ is the trajectory's), so each pair is weighed by the
distance it will have in T_a at full path speed, d̂_i, to first order: the self-motion starts
reshaping the posture for the pairs the path brings near, and lets go of those it carries away.
∇d̂ = −w − T_a∇a.

Gradient (exact, for p_i fixed in its link and the person at rest; ρ_i = ‖c_i − p_i‖ below):

    ∂w/∂q = G = S_p − J_iᵀ(I − u_iu_iᵀ)J_i/ρ_i        S_p = u_iᵀH_i (position Hessian of p_i)
    ∇a = G v − S_α v + S_y N w,   v = J⁺x′, y = (JJᵀ)⁻¹x′, α = J⁺ᵀw, S_x = xᵀH (tip)
    ∇h = 2Gλ + wᵀ ∂(M⁻¹w)/∂q = 2Gλ − λᵀ ∂(Mλ)/∂q,   λ = M⁻¹w held  (∂M⁻¹ = −M⁻¹ ∂M M⁻¹)
    ∇r = K(√μ ∇a − ½ a μ^{3/2} ∇h),   K = √k/(safety_factor·F_T);   ∇d = −w
    ∇ρ = c ∇r + r c′(d̂) ∇d̂,  ∇d̂ = −w − T_a∇a,   ∇f = Σ π_i ∇ρ_i,  π_i = e^{βρ_i}/(e^β + Σ_j e^{βρ_j})

(∂J⁺/∂q_l = −J⁺H_lJ⁺ + N H_lᵀ(JJᵀ)⁻¹ for full row rank; undamped, as away from singularities
the controller's J⁺ is.) test/core/control/test_pfl_speed.py checks ∇f against central finite
differences, and the kernels against a plain numpy composition of these formulas. Pairs with
π_i below ``WEIGHT_CUTOFF`` are left out of ∇f (their share of it is below that fraction of
their own gradient).

Computation (compiled: jit.py). ``pair_points_into`` turns the contact monitor's closest
points of the cycle (``ContactMonitor.near_points``: no second geometry query) into p_i and
J_i = J_v + J_ω × p_i over the link's joints, from one ``computeJointJacobians``;
``pfl_speed_terms`` gives ρ_i, π_i, f, V_i and ∇f but for its inertia part, which is
Σ_i κ_i λ_iᵀ(∂M/∂q)λ_i, κ_i = ½π_i c_i K_i a_i μ_i^{3/2}. With Pinocchio's Coriolis matrix
(Ṁ = C + Cᵀ and C(q, v)v = Ṁv − ½∇_q(vᵀMv) give ∇_q(vᵀMv) = 2C(q, v)ᵀv) that is
2Σ_i κ_i C(q, λ_i)ᵀλ_i, one ``computeCoriolisMatrix`` per weighted pair, or, with more of them
than joints, 2Σ_j C(q, e_j)ᵀΛ[:, j], Λ = Σ_i κ_i λ_iλ_iᵀ (C is linear in q̇): at most n calls
(``inertia_term``).

The sub-task (``PflSpeedSubtask``). g* = −k·``GAIN_SCALE``·∇f over the pairs within
D + ``BUDGET_QUERY`` (those with d̂ ≥ D have c = 0 and are left out of the sum), then projected
pair by pair (budget_projection.py) so that the self-motion's own approach b_i = w_iᵀN g stays
within ``BUDGET_SHARE``·max(V_i − max(a_i, 0), 0), the budget the path leaves at full speed
(the rule the governor applies to every objective's self-motion, self_motion_budget.py; it
charges b first, σ*_i = (V_i − b_i)/a_i), V_i the governor's (v_max/κ within D), for every
pair within D and every pair beyond it that the governor may bind before the next g* is
applied (``BUDGET_HORIZON_TIME``: the self-motion drove a link onto the second face at 0.6 m/s
from just beyond D). A uniform scale s·g, as the governor applies, stopped the whole
self-motion wherever the path held one pair at its budget (a_i ≥ V_i, nothing left) and g
approached it at all: on the LWA4D exactly in the stretch where σ < 1, so the objective was
inert there. The projection removes only the approach toward the pairs beyond their budget
and keeps the rest of the descent, so the governor's own scale then stays at 1.
``GAIN_SCALE`` = 10: ∇f is the gradient of a dimensionless slow-down (about 0.1–1 per rad
where a face binds on the LWA4D) and the joint speed limits bound the self-motion anyway
(limits.py scales it within ``speed_limit_fraction``); with a unit scale the posture moved
too little within a binding stretch to change its σ*. g* is
evaluated every ``UPDATE_PERIOD`` [s] and the applied g ramps linearly from its value toward
the new g* at the slope (g* − g)/``RAMP_TIME``, with ġ the ramp's slope: g is continuous and
eq. (4) is consistent with the g applied. RAMP_TIME is the governor's entry_time (0.072 s,
the order of the time σ needs to follow a target, follower.py): the self-motion's own approach
b = wᵀN g then changes slowly enough for the governor, which looks b ahead by its rate, to make
room for it (a ramp of one UPDATE_PERIOD raised v_c past safety_factor·v_max by up to 13 % on
the Panda: σ was still rising when b grew). Longer ramps (stop_time(1) = 0.14 s) let the
applied g lag the budget-checked g* too far behind a pair entering pfl_distance.
Without a fresh person (none, stale) g* = 0: the ramp takes the self-motion to rest.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..numerics.jit import jit
from ..numerics.pseudo_inverse import pseudo_inverse_into
from ..numerics.small_linalg import dot, mat_t_vec, mat_vec
from ..robot.model import AXES_ROWS, J_ROWS, M_ROW, ArmState
from ..safety.contact import BodyPoints, Contact, ContactMonitor
from .budget_projection import PROJECTION_SWEEPS, controlled_budgets, project_into_budget
from ..safety.follower import entry_time
from ..safety.self_motion_budget import BUDGET_SHARE

SMOOTHNESS = 4.0           # β of the smooth maximum [1]
CLEARANCE_BAND = 0.05      # δ [m]: c(d) rises from 0 at D to 1 at D − δ
WEIGHT_CUTOFF = 1e-4       # π_i below which a pair is left out of ∇f
GAIN_SCALE = 10.0          # rad/s per unit of ∇f (times the objective gain k): module docstring
UPDATE_PERIOD = 0.01       # s between evaluations of g*
_TIME_EPSILON = 1e-9   # s: cycle times k/rate land on the period up to rounding
RAMP_TIME = entry_time()   # s: g's ramp from one g* to the next (module docstring)
#: s: a pair beyond pfl_distance D counts in the budget while d ≤ D + v_fast·this, v_fast =
#: Σ_j |w_j|·q̇_max,j its fastest approach within the joint speed limits: the time from one
#: evaluation until the governor binds a pair entering (UPDATE_PERIOD + RAMP_TIME + entry_time)
BUDGET_HORIZON_TIME = UPDATE_PERIOD + 2.0 * RAMP_TIME
BUDGET_QUERY = 0.3         # m beyond D: the farthest pairs queried (budget and look-ahead)
#: T_a [s]: the sub-task weighs each pair by where the path at full speed takes it within this
#: time, d − T_a·a (module docstring, "Looking ahead")
LOOK_AHEAD_TIME = 1.0

# columns of ``NearPairs.params``: the sphere's radius [m], the region's F_T [N], m_H [kg], k [N/m]
R_RADIUS, R_FORCE_LIMIT, R_MASS, R_STIFFNESS = range(4)
# columns of ``pfl_speed_terms``' per-pair output: ρ_i, π_i, V_i [m/s], κ_i, then w_i and λ_i (n each)
T_RATIO, T_WEIGHT, T_BUDGET, T_INERTIA, T_W = range(5)
# ``settings`` of ``pfl_speed_terms``
S_SAFETY_FACTOR, S_PFL_DISTANCE, S_BAND, S_SMOOTHNESS, S_CUTOFF, S_LOOK_AHEAD = range(6)


@dataclass(frozen=True)
class NearPair:
    """One arm point near a body point (base frame): p [m] and J_p (3×n) [m/rad] of the
    point held in its link, the sphere's centre c [m] and radius [m], the region's F_T [N],
    m_H [kg] and k [N/m]."""

    point: np.ndarray
    jacobian: np.ndarray
    centre: np.ndarray
    radius: float
    force_limit: float
    human_mass: float
    stiffness: float


def near_pair(contact: Contact, body_points: BodyPoints, monitor: ContactMonitor) -> NearPair:
    """The ``NearPair`` of a ``Contact`` (its closest point, held in its link)."""
    region = monitor.body_model.region(contact.region)
    return NearPair(contact.contact_point.copy(), contact.jacobian.copy(), contact.body_centre.copy(),
                    float(body_points.radii[contact.body_index]), region.force_limit, region.mass,
                    region.stiffness)


@dataclass(frozen=True)
class NearPairs:
    """k pairs as the kernel reads them (base frame): points (k×3) [m], jacobians (k×3×n)
    [m/rad], centres (k×3) [m], params (k×4: the R_* columns)."""

    points: np.ndarray
    jacobians: np.ndarray
    centres: np.ndarray
    params: np.ndarray

    @classmethod
    def of(cls, pairs) -> "NearPairs":
        """From ``NearPair``s."""
        jacobians = np.array([p.jacobian for p in pairs], dtype=float)
        return cls(np.array([p.point for p in pairs], dtype=float).reshape(-1, 3),
                   jacobians if jacobians.ndim == 3 else np.zeros((0, 3, 0)),
                   np.array([p.centre for p in pairs], dtype=float).reshape(-1, 3),
                   np.array([(p.radius, p.force_limit, p.human_mass, p.stiffness) for p in pairs],
                            dtype=float).reshape(-1, 4))

    def __len__(self) -> int:
        return self.points.shape[0]


@jit
def pair_points_into(J_world, support, base, joint_ids, world_points, points, jacobians):
    """p_i [m] and J_i (3×n) [m/rad] in the base frame of the world points ``world_points``
    (k×3) held in the links of Pinocchio joints ``joint_ids``: J_i[:, j] = v_j + ω_j × p_i for
    the joints j that move the link (``support``: njoints×n, 1 or 0), from the world-frame joint
    Jacobian ``J_world`` (6×n, Pinocchio's ``data.J``); ``base``: R (rows 0–2) and origin (row 3)
    of the base frame in the world (as ``pack_state``)."""
    n = J_world.shape[1]
    column = np.empty(3)
    for i in range(world_points.shape[0]):
        p = world_points[i]
        joint = joint_ids[i]
        for c in range(3):
            total = 0.0
            for a in range(3):
                total += base[a, c] * (p[a] - base[3, a])
            points[i, c] = total
        for j in range(n):
            if support[joint, j] == 0.0:
                for c in range(3):
                    jacobians[i, c, j] = 0.0
                continue
            for c in range(3):
                c1, c2 = (c + 1) % 3, (c + 2) % 3
                column[c] = J_world[c, j] + J_world[3 + c1, j] * p[c2] - J_world[3 + c2, j] * p[c1]
            for c in range(3):
                total = 0.0
                for a in range(3):
                    total += base[a, c] * column[a]
                jacobians[i, c, j] = total


@jit
def smoothstep(s):
    """(w, dw/ds) of w = 3s² − 2s³ clipped to [0, 1]."""
    if s <= 0.0:
        return 0.0, 0.0
    if s >= 1.0:
        return 1.0, 0.0
    return s * s * (3.0 - 2.0 * s), 6.0 * s * (1.0 - s)


@jit
def tip_terms_into(J, x_prime, J_pinv, A_inv, N, y, v):
    """J⁺ = Jᵀ(JJᵀ)⁻¹ (n×3, undamped), A⁻¹ = (JJᵀ)⁻¹, N = I − J⁺J, y = A⁻¹x′ and v = J⁺x′ of the
    tip Jacobian J (3×n) [m/rad] for the path's x′ [m/s]."""
    pseudo_inverse_into(J, 0.0, 0.0, J_pinv, A_inv, N)
    mat_vec(A_inv, x_prime, y)
    mat_t_vec(J, y, v)


@jit
def _contraction_into(J, axes, u, S):
    """S = uᵀH (n×n) of the point whose Jacobian is J [m/rad]: (u × z_i)·J[:, k] for i ≤ k,
    mirrored (``model.hessian_contraction_into`` without the rate)."""
    n = J.shape[1]
    for i in range(n):
        cross0 = u[1] * axes[2, i] - u[2] * axes[1, i]
        cross1 = u[2] * axes[0, i] - u[0] * axes[2, i]
        cross2 = u[0] * axes[1, i] - u[1] * axes[0, i]
        for k in range(i, n):
            S[i, k] = S[k, i] = cross0 * J[0, k] + cross1 * J[1, k] + cross2 * J[2, k]


@jit
def _curvature_times(S, J_p, u, gap, x, moved, out):
    """out = G x, G = S_p − J_pᵀ(I − uuᵀ)J_p/‖c − p‖ (∂w/∂q, module docstring), S = S_p;
    ``moved``: 3 floats of work space."""
    n = x.shape[0]
    mat_vec(J_p, x, moved)                    # (I − uuᵀ) J_p x / ‖c − p‖
    along = dot(u, moved)
    for c in range(3):
        moved[c] = (moved[c] - along * u[c]) / gap
    mat_vec(S, x, out)
    for j in range(n):
        total = 0.0
        for c in range(3):
            total += J_p[c, j] * moved[c]
        out[j] -= total


@jit
def pfl_speed_terms(state, J_pinv, N, y, v, points, jacobians, centres, params, settings, gradient,
                    terms, grad):
    """f of the module docstring (returned) for k pairs (``NearPairs`` arrays), and per pair in
    ``terms`` (k × (T_W + 2n)) ρ_i, π_i, V_i [m/s], κ_i (the weight of λ_iᵀ(∂M/∂q)λ_i in ∇f,
    0 for a pair left out), w_i [m/rad] and λ_i = M⁻¹w_i; with ``gradient``, ∇f in ``grad``
    but for the inertia part Σ κ_i λ_iᵀ(∂M/∂q)λ_i (``inertia_term``).

    state: ``ArmState.values``; J⁺, N, y, v: ``tip_terms_into``'s for the path's x′; settings: S_*.
    """
    n = state.shape[1]
    J, axes = state[J_ROWS:J_ROWS + 3], state[AXES_ROWS:AXES_ROWS + 3]
    M_inv = state[M_ROW + n:M_ROW + 2 * n]
    safety_factor, horizon, band = settings[S_SAFETY_FACTOR], settings[S_PFL_DISTANCE], settings[S_BAND]
    beta, cutoff, ahead = settings[S_SMOOTHNESS], settings[S_CUTOFF], settings[S_LOOK_AHEAD]
    k = points.shape[0]
    units = np.empty((k, 3))
    scalars = np.empty((k, 7))               # ‖c − p‖, μ, K, a, r, c(d), dc/ds
    top = 1.0
    for i in range(k):
        w, lam = terms[i, T_W:T_W + n], terms[i, T_W + n:T_W + 2 * n]
        gap = 0.0
        for c in range(3):
            units[i, c] = centres[i, c] - points[i, c]
            gap += units[i, c] * units[i, c]
        gap = math.sqrt(gap)
        for c in range(3):
            units[i, c] /= gap
        mat_t_vec(jacobians[i], units[i], w)
        mat_vec(M_inv, w, lam)
        mu = 1.0 / (1.0 / params[i, R_MASS] + dot(w, lam))
        K = math.sqrt(params[i, R_STIFFNESS]) / (safety_factor * params[i, R_FORCE_LIMIT])
        a = dot(w, v)
        ratio = K * math.sqrt(mu) * a
        clear, clear_slope = smoothstep((horizon - (gap - params[i, R_RADIUS] - ahead * a)) / band)
        scalars[i, 0], scalars[i, 1], scalars[i, 2], scalars[i, 3] = gap, mu, K, a
        scalars[i, 4], scalars[i, 5], scalars[i, 6] = ratio, clear, clear_slope
        terms[i, T_RATIO] = clear * ratio
        terms[i, T_BUDGET] = 1.0 / (K * math.sqrt(mu))
        top = max(top, clear * ratio)
    total = math.exp(beta * (1.0 - top))
    for i in range(k):                       # a pair beyond the band (c = 0) is not in the sum
        terms[i, T_WEIGHT] = math.exp(beta * (terms[i, T_RATIO] - top)) if scalars[i, 5] > 0.0 else 0.0
        total += terms[i, T_WEIGHT]
    for i in range(k):
        terms[i, T_WEIGHT] /= total
        terms[i, T_INERTIA] = 0.0
    for j in range(n):
        grad[j] = 0.0
    if not gradient:
        return top + math.log(total) / beta
    S = np.empty((n, n))
    tip_curvature = np.empty((3, n))          # S_{e_c} v: S_α v = Σ_c α_c S_{e_c} v
    unit = np.zeros(3)
    for c in range(3):
        unit[:] = 0.0
        unit[c] = 1.0
        _contraction_into(J, axes, unit, S)
        mat_vec(S, v, tip_curvature[c])
    S_y = np.empty((n, n))
    _contraction_into(J, axes, y, S_y)
    alpha, moved = np.empty(3), np.empty(3)
    Nw, grad_a, G_lam, term = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    for i in range(k):
        weight = terms[i, T_WEIGHT]
        gap, mu, K, a = scalars[i, 0], scalars[i, 1], scalars[i, 2], scalars[i, 3]
        ratio, clear, clear_slope = scalars[i, 4], scalars[i, 5], scalars[i, 6]
        if not weight > cutoff:
            continue
        w, lam, J_p = terms[i, T_W:T_W + n], terms[i, T_W + n:T_W + 2 * n], jacobians[i]
        _contraction_into(J_p, axes, units[i], S)
        _curvature_times(S, J_p, units[i], gap, v, moved, grad_a)       # G v
        _curvature_times(S, J_p, units[i], gap, lam, moved, G_lam)      # G λ
        mat_t_vec(J_pinv, w, alpha)
        mat_vec(N, w, Nw)
        mat_vec(S_y, Nw, term)
        for j in range(n):                   # ∇a = G v − S_α v + S_y N w
            grad_a[j] += term[j] - (alpha[0] * tip_curvature[0, j] + alpha[1] * tip_curvature[1, j]
                                    + alpha[2] * tip_curvature[2, j])
        root_mu = math.sqrt(mu)
        for j in range(n):                   # π(c ∇r − r c′ ∇d̂/δ), ∇d̂ = −w − T_a∇a, but for the inertia part
            grad[j] += weight * (clear * K * (root_mu * grad_a[j] - a * mu * root_mu * G_lam[j])
                                 + ratio * (clear_slope / band) * (w[j] + ahead * grad_a[j]))
        terms[i, T_INERTIA] = 0.5 * weight * clear * K * a * mu * root_mu
    return top + math.log(total) / beta


@dataclass
class TipTerms:
    """J⁺ (n×3), N (n×n), y = (JJᵀ)⁻¹x′ and v = J⁺x′ of the tip for the path's x′."""

    J_pinv: np.ndarray
    N: np.ndarray
    y: np.ndarray
    v: np.ndarray

    @classmethod
    def of(cls, J: np.ndarray, x_prime) -> "TipTerms":
        n = J.shape[1]
        tip = cls(np.empty((n, 3)), np.empty((n, n)), np.empty(3), np.empty(n))
        tip_terms_into(np.ascontiguousarray(J, dtype=float), np.array(x_prime, dtype=float).reshape(3),
                       tip.J_pinv, np.empty((3, 3)), tip.N, tip.y, tip.v)
        return tip


@dataclass
class Evaluation:
    """f, ∇f [1/rad], per pair ρ_i, π_i, w_i (k×n) and V_i [m/s], and the tip terms."""

    value: float
    gradient: np.ndarray
    ratios: np.ndarray
    weights: np.ndarray
    directions: np.ndarray
    budgets: np.ndarray
    tip: TipTerms


class PflSpeedMeasure:
    """f(q) and ∇f of the module docstring for a ``safety_factor``, ``pfl_distance`` D [m] and
    the look-ahead time T_a [s] (``look_ahead``; 0: the present distances alone)."""

    def __init__(self, pin_model: pin.Model, safety_factor: float, pfl_distance: float,
                 band: float = CLEARANCE_BAND, smoothness: float = SMOOTHNESS,
                 look_ahead: float = 0.0):
        self._model = pin.Model(pin_model)
        self._data = self._model.createData()
        self.safety_factor, self.pfl_distance = float(safety_factor), float(pfl_distance)
        self.band, self.smoothness = float(band), float(smoothness)
        self.look_ahead = float(look_ahead)
        n = self._model.nv
        self._unit = np.eye(n)
        # support[joint id, j]: joint j moves the link of that joint (pair_points_into)
        self.support = np.zeros((self._model.njoints, n))
        for joint in range(1, self._model.njoints):
            for ancestor in self._model.supports[joint]:
                if ancestor > 0:
                    self.support[joint, self._model.idx_vs[ancestor]] = 1.0

    def pairs_at(self, q, joint_ids, world_points, base, centres, params) -> NearPairs:
        """``NearPairs`` of world points (k×3) [m] held in the links of Pinocchio joints
        ``joint_ids`` at joint positions q [rad] (base: the 4×3 base frame, as ``pack_state``)."""
        pin.computeJointJacobians(self._model, self._data, q)
        k, n = world_points.shape[0], self._model.nv
        points, jacobians = np.empty((k, 3)), np.empty((k, 3, n))
        pair_points_into(self._data.J, self.support, base, joint_ids, world_points, points, jacobians)
        return NearPairs(points, jacobians, centres, params)

    def inertia_term(self, q, terms) -> np.ndarray:
        """Σ_i κ_i λ_iᵀ(∂M/∂q)λ_i [1/rad] for ``pfl_speed_terms``' per-pair ``terms`` (module
        docstring): 2Σ_i κ_i C(q, λ_i)ᵀλ_i, or 2Σ_j C(q, e_j)ᵀΛ[:, j] when there are more
        weighted pairs than joints."""
        n = q.size
        weighted = np.flatnonzero(terms[:, T_INERTIA])
        total = np.zeros(n)
        model, data = self._model, self._data
        if weighted.size <= n:
            for i in weighted:
                lam = terms[i, T_W + n:T_W + 2 * n]
                total += (2.0 * terms[i, T_INERTIA]) * (lam @ pin.computeCoriolisMatrix(model, data, q, lam))
            return total
        lams = terms[weighted, T_W + n:T_W + 2 * n]
        inertia = (lams.T * terms[weighted, T_INERTIA]) @ lams        # Λ
        for j in range(n):                   # C is linear in q̇: C(q, λ) = Σ_j λ_j C(q, e_j)
            total += 2.0 * (inertia[:, j] @ pin.computeCoriolisMatrix(model, data, q, self._unit[j]))
        return total

    def evaluate(self, state: ArmState, pairs, x_prime, gradient: bool = True,
                 cutoff: float = WEIGHT_CUTOFF) -> Evaluation:
        """f, ∇f (if ``gradient``) at ``state`` (with dynamics) for ``pairs`` (``NearPairs``, or
        ``NearPair``s) and the path's x′ [m/s]; pairs with π_i ≤ ``cutoff`` are left out of ∇f."""
        if not isinstance(pairs, NearPairs):
            pairs = NearPairs.of(pairs)
        n = state.q.size
        tip = TipTerms.of(state.J, x_prime)
        terms, grad = np.empty((len(pairs), T_W + 2 * n)), np.empty(n)
        settings = np.array((self.safety_factor, self.pfl_distance, self.band, self.smoothness,
                             cutoff, self.look_ahead))
        value = pfl_speed_terms(state.values, tip.J_pinv, tip.N, tip.y, tip.v, pairs.points,
                                pairs.jacobians, pairs.centres, pairs.params, settings, gradient,
                                terms, grad)
        if gradient:
            grad += self.inertia_term(state.q, terms)
        return Evaluation(value, grad, terms[:, T_RATIO].copy(), terms[:, T_WEIGHT].copy(),
                          np.ascontiguousarray(terms[:, T_W:T_W + n]), terms[:, T_BUDGET].copy(), tip)


class PflSpeedSubtask:
    """(f, g, ġ) of ``maximize_pfl_speed`` for eq. (3)–(4), evaluated every ``UPDATE_PERIOD``
    and ramped in between (module docstring)."""

    def __init__(self, monitor: ContactMonitor, safety_factor: float, pfl_distance: float):
        self.monitor = monitor
        self.measure = PflSpeedMeasure(monitor.model.model, safety_factor, pfl_distance,
                                       look_ahead=LOOK_AHEAD_TIME)
        self._params_key = self._params = None    # the person's R_* columns, per body point
        self.reset()

    def reset(self) -> None:
        """Forget the ramp: the next call evaluates g* and ramps from g = 0."""
        self._start = None           # time [s] of the last evaluation
        self._from = self._to = None  # the ramp's ends: g at the evaluation and g*
        self.value = 1.0

    def configure(self, safety_factor: float, pfl_distance: float) -> None:
        self.measure.safety_factor, self.measure.pfl_distance = float(safety_factor), float(pfl_distance)

    def _target(self, state: ArmState, body_points: BodyPoints | None, x_prime, gain: float):
        """(f, g*) [1, rad/s] for the path's x′ [m/s] (``subtask``): ∇f over the pairs whose
        look-ahead distance d − T_a·a is within D, g* within every pair's budget
        (``_within_budget``)."""
        n = state.q.size
        if body_points is None or not np.any(x_prime):
            return 1.0, np.zeros(n)
        monitor, distance = self.monitor, self.measure.pfl_distance
        near = monitor.near_points(state, body_points, distance + BUDGET_QUERY)
        if not near:
            return 1.0, np.zeros(n)
        pairs = self._pairs(state, body_points, near)
        evaluation = self.measure.evaluate(state, pairs, x_prime)   # pairs with d̂ ≥ D: π_i = 0
        if not np.any(evaluation.weights):
            return 1.0, np.zeros(n)
        distances = np.array([pair[3] for pair in near])
        path_speeds = evaluation.directions @ evaluation.tip.v
        g = -gain * GAIN_SCALE * evaluation.gradient
        # pairs the governor may bind before the next g* is applied (BUDGET_HORIZON_TIME)
        fastest = np.abs(evaluation.directions) @ monitor.model.limits.velocity
        budgeted = distances <= distance + fastest * BUDGET_HORIZON_TIME
        bodies = np.array([pair[1] for pair in near])
        return evaluation.value, self._within_budget(state, pairs, evaluation, budgeted, bodies,
                                                     distances, path_speeds, g)

    def _within_budget(self, state: ArmState, pairs: NearPairs, evaluation: Evaluation, budgeted,
                       bodies, distances, path_speeds, g) -> np.ndarray:
        """g projected pair by pair into the self-motion's budget (budget_projection.py) of the
        ``budgeted`` pairs, V_i the governor's (``controlled_budgets``)."""
        budgets = evaluation.budgets.copy()
        controlled = self.monitor.controlled
        if controlled is not None:
            controlled_budgets(np.ascontiguousarray(state.J), np.ascontiguousarray(state.M_inv),
                               pairs.points, pairs.jacobians, pairs.centres, pairs.params, bodies,
                               np.where(budgeted, distances, np.inf), path_speeds, budgets,
                               np.array((controlled.kp, controlled.kv, controlled.kn)), controlled.distance)
        projected = np.empty_like(g)
        project_into_budget(evaluation.directions, budgets, path_speeds, evaluation.tip.N, g,
                            BUDGET_SHARE, PROJECTION_SWEEPS, projected, budgeted)
        return projected

    def _pairs(self, state: ArmState, body_points: BodyPoints, near) -> NearPairs:
        """``NearPairs`` of ``near_points`` tuples."""
        _, bodies, joints, _, world_points = zip(*near)
        bodies = np.array(bodies)
        return self.measure.pairs_at(state.q, np.array(joints), np.array(world_points),
                                     self.monitor.model._base, body_points.points[bodies],
                                     self._body_params(body_points)[bodies])

    def _body_params(self, body_points: BodyPoints) -> np.ndarray:
        """The ``NearPairs.params`` row of each body point (radius, its region's F_T, m_H, k)."""
        body_model = self.monitor.body_model
        key = self._params_key              # the objects themselves (an id could be reused)
        if key is None or key[0] is not body_points or key[1] is not body_model:
            regions = [body_model.region(name) for name in body_points.regions]
            self._params = np.array([(radius, r.force_limit, r.mass, r.stiffness)
                                     for radius, r in zip(body_points.radii.tolist(), regions)])
            self._params_key = (body_points, body_model)
        return self._params

    def subtask(self, state: ArmState, body_points: BodyPoints | None, time: float, x_prime,
                gain: float):
        """(f, g [rad/s], ġ [rad/s²]) at ``time`` [s] for the person's ``body_points`` (None:
        no fresh person) and the path's x′ [m/s]."""
        if self._start is None or time < self._start:
            self._from = self._to = np.zeros(state.q.size)
            self._start = None
        if self._start is None or time - self._start >= UPDATE_PERIOD - _TIME_EPSILON:
            now, _ = self._ramp(time)
            self.value, target = self._target(state, body_points, x_prime, gain)
            self._from, self._to, self._start = now, target, float(time)
        g, g_rate = self._ramp(time)
        return self.value, g, g_rate

    def _ramp(self, time: float):
        """(g, ġ) of the ramp from ``_from`` toward ``_to`` over RAMP_TIME from ``_start``."""
        if self._start is None:
            return self._from.copy(), np.zeros_like(self._from)
        if time - self._start >= RAMP_TIME - _TIME_EPSILON:
            return self._to.copy(), np.zeros_like(self._to)
        slope = (self._to - self._from) / RAMP_TIME
        return self._from + slope * (time - self._start), slope
