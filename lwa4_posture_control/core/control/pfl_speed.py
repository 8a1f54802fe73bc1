"""The objective ``maximize_pfl_speed``: the self-motion raises the path speed that the
ISO/TS 15066 limit permits (DESIGN.md "What the posture buys, in ISO units"). Not a
certified safety function.

The measure. For every pair i (each arm link × each body point, ``path_scaling.near_pairs``)
within ``pfl_distance`` D [m], with p_i held fixed in its link, u_i = (c_i − p_i)/‖c_i − p_i‖
toward the sphere's centre c_i, J_i (3×n), w_i = J_iᵀu_i, the tip's J⁺ and x′ = dx/dτ [m/s]:

    a_i = w_iᵀ J⁺x′                     the path's approach speed at full speed [m/s]
    h_i = w_iᵀ M⁻¹ w_i = 1/m_R,i,   μ_i = (1/m_H + h_i)⁻¹       [1/kg], [kg]
    r_i = a_i / V_i = a_i √(μ_i k) / (safety_factor · F_T)     the slow-down the pair asks, 1/σ*_i
    ρ_i = c(d_i) r_i,   c(d) = smoothstep((D − d)/δ), δ = ``CLEARANCE_BAND``
    f = (1/β) log(e^β + Σ_i e^{β ρ_i})                          smooth max(1, ρ_i), β = ``SMOOTHNESS``

f is a smooth form of 1/σ, the lap-time density dt/dτ the governor imposes (σ = min(1,
min_i σ*_i) within D, 1 beyond). Descending f (g = −k∇f) lowers m_R (through μ), lowers the
path's approach a_i (a posture in which the path carries the point less toward the person) and
buys clearance (c falls to 0 at D: a pair beyond D does not bind). The smooth maximum keeps
∇f continuous when the binding pair switches, so there is no blend of pairs.

Gradient (exact, for p_i fixed in its link and the person at rest; ρ_i = ‖c_i − p_i‖):

    ∂w/∂q = G = S_p − J_iᵀ(I − u_iu_iᵀ)J_i/ρ_i        S_p = u_iᵀH_i (position Hessian of p_i)
    ∇a = G v − S_α v + S_y N w,   v = J⁺x′, y = (JJᵀ)⁻¹x′, α = J⁺ᵀw, S_x = xᵀH (tip)
    ∇h = 2Gλ + wᵀ ∂(M⁻¹w)/∂q,   λ = M⁻¹w   (Pinocchio's computeABADerivatives at q̇ = 0,
                                             gravity off, τ = w: DESIGN.md)
    ∇r = K(√μ ∇a − ½ a μ^{3/2} ∇h),   K = √k/(safety_factor·F_T);   ∇d = −w
    ∇ρ = c ∇r + r c′(d) ∇d,   ∇f = Σ π_i ∇ρ_i,  π_i = e^{βρ_i}/(e^β + Σ_j e^{βρ_j})

(∂J⁺/∂q_l = −J⁺H_lJ⁺ + N H_lᵀ(JJᵀ)⁻¹ for full row rank; undamped, as away from singularities
the controller's J⁺ is.) test/core/control/test_pfl_speed.py checks ∇f against central finite
differences. Pairs with π_i below ``WEIGHT_CUTOFF`` are left out of ∇f (their share of it is
below that fraction of their own gradient).

The sub-task (``PflSpeedSubtask``). g* = −k·``GAIN_SCALE``·∇f, then scaled so that the
self-motion's own approach b_i = w_iᵀN g of every pair within D stays within
``BUDGET_SHARE``·V_i (the governor charges b against the same budget, governor.py). g* is
evaluated every ``UPDATE_PERIOD`` [s] (a cycle with the person near costs one ABA derivative
per weighted pair) and the applied g ramps linearly from its value to the new g* over the next
period, with ġ the ramp's slope: g is continuous and eq. (4) is consistent with the g applied.
Without a fresh person (none, stale) g* = 0: the ramp takes the self-motion to rest.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..robot.model import ArmState, hessian_contraction_into
from ..safety.contact import BodyPoints, Contact, ContactMonitor
from ..safety.path_scaling import near_pairs

SMOOTHNESS = 4.0           # β of the smooth maximum [1]
CLEARANCE_BAND = 0.05      # δ [m]: c(d) rises from 0 at D to 1 at D − δ
WEIGHT_CUTOFF = 1e-4       # π_i below which a pair is left out of ∇f
GAIN_SCALE = 1.0           # rad/s per unit of ∇f (times the objective gain k)
BUDGET_SHARE = 0.5         # b_i ≤ this share of V_i
UPDATE_PERIOD = 0.01       # s between evaluations of g*
_ZERO3 = np.zeros(3)
_TIME_EPSILON = 1e-9   # s: cycle times k/rate land on the period up to rounding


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


def hessian_contraction(J: np.ndarray, axes: np.ndarray, u) -> np.ndarray:
    """S = uᵀH (n×n) of the point whose Jacobian is J (columns after its link zero) [m/rad²·|u|]."""
    n = J.shape[1]
    S, S_rate, zero = np.empty((n, n)), np.empty((n, n)), np.zeros_like(J)
    hessian_contraction_into(J, zero, axes, zero, np.array(u, dtype=float), _ZERO3, S, S_rate)
    return S


def smoothstep(s: float):
    """(w, dw/ds) of w = 3s² − 2s³ clipped to [0, 1]."""
    if s <= 0.0:
        return 0.0, 0.0
    if s >= 1.0:
        return 1.0, 0.0
    return s * s * (3.0 - 2.0 * s), 6.0 * s * (1.0 - s)


@dataclass
class TipTerms:
    """J⁺ (n×3), N (n×n), y = (JJᵀ)⁻¹x′ and v = J⁺x′ of the tip for the path's x′."""

    J_pinv: np.ndarray
    N: np.ndarray
    y: np.ndarray
    v: np.ndarray

    @classmethod
    def of(cls, J: np.ndarray, x_prime) -> "TipTerms":
        A = J @ J.T
        y = np.linalg.solve(A, np.asarray(x_prime, dtype=float))
        J_pinv = np.linalg.solve(A, J).T
        return cls(J_pinv, np.eye(J.shape[1]) - J_pinv @ J, y, J.T @ y)


@dataclass
class Evaluation:
    """f, ∇f [1/rad], per pair ρ_i, π_i, w_i and V_i [m/s], and the tip terms."""

    value: float
    gradient: np.ndarray
    ratios: np.ndarray
    weights: np.ndarray
    directions: list
    budgets: np.ndarray
    tip: TipTerms


class PflSpeedMeasure:
    """f(q) and ∇f of the module docstring for a ``safety_factor`` and ``pfl_distance`` D [m]."""

    def __init__(self, pin_model: pin.Model, safety_factor: float, pfl_distance: float,
                 band: float = CLEARANCE_BAND, smoothness: float = SMOOTHNESS):
        self._model = pin.Model(pin_model)
        self._model.gravity.linear[:] = 0.0        # ∂(M⁻¹τ)/∂q alone
        self._data = self._model.createData()
        self.safety_factor, self.pfl_distance = float(safety_factor), float(pfl_distance)
        self.band, self.smoothness = float(band), float(smoothness)

    def _pair(self, state: ArmState, pair: NearPair, v: np.ndarray):
        delta = pair.centre - pair.point
        gap = math.sqrt(float(delta @ delta))
        u = delta / gap
        w = pair.jacobian.T @ u
        lam = state.M_inv @ w
        mu = 1.0 / (1.0 / pair.human_mass + float(w @ lam))
        K = math.sqrt(pair.stiffness) / (self.safety_factor * pair.force_limit)
        a = float(w @ v)
        ratio = K * math.sqrt(mu) * a
        c, dc = smoothstep((self.pfl_distance - (gap - pair.radius)) / self.band)
        return c * ratio, (gap, u, w, lam, mu, K, a, ratio, c, dc)

    def _pair_gradient(self, state: ArmState, pair: NearPair, tip: TipTerms, parts) -> np.ndarray:
        gap, u, w, lam, mu, K, a, ratio, c, dc_ds = parts
        J_p = pair.jacobian
        G = hessian_contraction(J_p, state.axes, u) - J_p.T @ (J_p - np.outer(u, u @ J_p)) / gap
        alpha = tip.J_pinv.T @ w
        grad_a = (G @ tip.v - hessian_contraction(state.J, state.axes, alpha) @ tip.v
                  + hessian_contraction(state.J, state.axes, tip.y) @ (tip.N @ w))
        ddq_dq = pin.computeABADerivatives(self._model, self._data, state.q, np.zeros(state.q.size), w)[0]
        grad_h = 2.0 * (G @ lam) + w @ ddq_dq
        grad_ratio = K * (math.sqrt(mu) * grad_a - 0.5 * a * mu ** 1.5 * grad_h)
        # ∇c = c′(d)∇d with c′(d) = −(dc/ds)/δ and ∇d = −w
        return c * grad_ratio + ratio * (dc_ds / self.band) * w

    def evaluate(self, state: ArmState, pairs, x_prime, gradient: bool = True,
                 cutoff: float = WEIGHT_CUTOFF) -> Evaluation:
        """f, ∇f (if ``gradient``) at ``state`` (with dynamics) for ``pairs`` (``NearPair``s)
        and the path's x′ [m/s]; pairs with π_i ≤ ``cutoff`` are left out of ∇f."""
        tip = TipTerms.of(state.J, x_prime)
        ratios, parts = np.empty(len(pairs)), []
        for i, pair in enumerate(pairs):
            ratios[i], part = self._pair(state, pair, tip.v)
            parts.append(part)
        beta = self.smoothness
        top = max(1.0, float(ratios.max())) if len(pairs) else 1.0
        exponentials = np.exp(beta * (ratios - top))
        total = math.exp(beta * (1.0 - top)) + float(exponentials.sum())
        weights = exponentials / total
        grad = np.zeros(state.q.size)
        if gradient:
            for weight, pair, part in zip(weights, pairs, parts):
                if weight > cutoff:
                    grad += weight * self._pair_gradient(state, pair, tip, part)
        budgets = np.array([1.0 / (part[5] * math.sqrt(part[4])) for part in parts])   # V_i
        return Evaluation(top + math.log(total) / beta, grad, ratios, weights,
                          [part[2] for part in parts], budgets, tip)


def budget_scale(evaluation: Evaluation, g: np.ndarray, share: float = BUDGET_SHARE) -> float:
    """The largest s ∈ [0, 1] with s·b_i ≤ share·V_i for every pair, b_i = w_iᵀN g [m/s]."""
    scale = 1.0
    Ng = evaluation.tip.N @ g
    for w, budget in zip(evaluation.directions, evaluation.budgets):
        b = float(w @ Ng)
        if b > 0.0:
            scale = min(scale, share * budget / b)
    return scale


class PflSpeedSubtask:
    """(f, g, ġ) of ``maximize_pfl_speed`` for eq. (3)–(4), evaluated every ``UPDATE_PERIOD``
    and ramped in between (module docstring)."""

    def __init__(self, monitor: ContactMonitor, safety_factor: float, pfl_distance: float):
        self.monitor = monitor
        self.measure = PflSpeedMeasure(monitor.model.model, safety_factor, pfl_distance)
        self.reset()

    def reset(self) -> None:
        """Forget the ramp: the next call evaluates g* and ramps from g = 0."""
        self._start = None           # time [s] of the last evaluation
        self._from = self._to = None  # the ramp's ends: g at the evaluation and g*
        self.value = 1.0

    def configure(self, safety_factor: float, pfl_distance: float) -> None:
        self.measure.safety_factor, self.measure.pfl_distance = float(safety_factor), float(pfl_distance)

    def _target(self, state: ArmState, body_points: BodyPoints | None, x_prime, gain: float):
        """(f, g*) [1, rad/s] for the path's x′ [m/s] (``subtask``)."""
        n = state.q.size
        if body_points is None:
            return 1.0, np.zeros(n)
        contacts = near_pairs(self.monitor, state, body_points, self.measure.pfl_distance)
        if not contacts or not np.any(x_prime):
            return 1.0, np.zeros(n)
        pairs = [near_pair(c, body_points, self.monitor) for c in contacts]
        evaluation = self.measure.evaluate(state, pairs, x_prime)
        g = -gain * GAIN_SCALE * evaluation.gradient
        return evaluation.value, budget_scale(evaluation, g) * g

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
        """(g, ġ) of the ramp from ``_from`` to ``_to`` over UPDATE_PERIOD from ``_start``."""
        if self._start is None:
            return self._from.copy(), np.zeros_like(self._from)
        if time - self._start >= UPDATE_PERIOD - _TIME_EPSILON:
            return self._to.copy(), np.zeros_like(self._to)
        slope = (self._to - self._from) / UPDATE_PERIOD
        return self._from + slope * (time - self._start), slope
