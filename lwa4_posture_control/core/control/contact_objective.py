"""Objectives at the contact point (``objective_point: contact``) and the blend that keeps a
switch of the closest pair from making a torque jump.

At the contact point the objectives of ``objectives.py`` are evaluated on a snapshot whose
tip Jacobian is replaced by the contact point's (``contact_point_state``): J → J_c, J̇ → J̇_c,
x → p_c, with u → u_c and u̇ → u̇_c. So ``minimize_force`` / ``maximize_force`` use
f = u_cᵀJ_cJ_cᵀu_c and ``minimize_effective_mass`` uses m_R = 1/(u_cᵀJ_cM⁻¹J_cᵀu_c).

Why the tip formulas carry over: for a point on link k the columns of J_c after k are zero,
and the position-Hessian formula ∂J_c,j/∂q_i = z_i × J_c,j (i ≤ j) holds for the point fixed
in link k with the same joint axes z_i; its terms with j > k vanish with those columns
(likewise Ḣ with J̇_c). The gradient is taken with p_c fixed in its link and u_c fixed, as the
paper does for u at the tip. ``minimize_effective_mass`` at the contact point descends
the saturated m_R, ``REFLECTED_MASS_CAP``·tanh(m_R/``REFLECTED_MASS_CAP``) (see
``capped_reflected_mass_terms``): a point that can hardly move along u_c has m_R → ∞ and an
unbounded gradient, and nothing to gain.

ġ. The force objectives' ġ is closed-form (the compiled ``force_measure_terms``), with p_c
fixed in the link and u̇_c from ``contact.py`` (the person at rest). For the others ġ is a
central difference along the motion of the gradient as it is applied, (∇f(q + hq̇) −
∇f(q − hq̇))/2h, h = 1e-6 s, with the pair's closest point found anew at q ± hq̇
(``ContactMonitor.pair_point_jacobian``) and u_c toward the resting person from there. The
applied g is taken each cycle at the closest point, which slides over the link as the arm
moves past the person; the rate at a point held in its link is another quantity. For the
reflected mass the two differed by up to 13× the actual rate of g, and in another direction
(its gradient changes much faster at a material point, whose u_c swings as it passes the
person), so eq. (4) commanded a null-space acceleration the applied g did not follow: in the
governor scenario at k = 2 the self-motion ran away to 13× the joint speed limits (‖ė_N‖
10 rad/s). With the sliding point ġ matches the rate of the applied g along the trajectory
(test/core/control/test_contact_objective_closed_loop.py).

Switches. The closest pair can jump from one link (or body point) to another between cycles,
and with it g. ``ContactSubtask`` then blends over ``blend_time`` T [s] from the old sub-task
vector, continued linearly from its last value and rate (g_old(t) = g_s + ġ_s (t − t_s)), to
the new one with the smoothstep w(s) = 3s² − 2s³, s = (t − t_s)/T:

    g = (1 − w) g_old + w g_new,   ġ = (1 − w) ġ_s + w ġ_new + ẇ (g_new − g_old),

so g and ġ stay continuous (ẇ = 0 at both ends) and eq. (4) stays consistent with the g
that is applied. A person who appears, leaves or goes stale is a switch to/from g = 0. A
switch during a blend restarts it from the blended value. A switch needs the new pair to be
closer than the followed one by ``SWITCH_HYSTERESIS`` (10 mm): the objective may follow a pair
that is up to that much farther than the closest, while ``Step.contact`` (the safety figures)
is always the closest.
"""

from __future__ import annotations

import numpy as np

from ...errors import InvalidInput
from ..safety.contact import Contact, ContactMonitor
from ..robot.model import J_ROWS, JDOT_ROWS, M_ROW, ArmState
from .objectives import (FORCE_MEASURE, MinimizeEffectiveMass, NoObjective, Objective,
                         force_measure_terms)

FD_STEP = 1e-6   # s, central difference of the gradient along the motion
#: kg; the reflected-mass objective at the contact point saturates at this scale
#: (``capped_reflected_mass_terms``). About the LWA4D's whole moving mass (15.9 kg estimated):
#: beyond it m_R is set by geometry (a point close to the axis of the only joint moving it)
#: rather than by posture, and its gradient −∇h/h² grows without bound.
REFLECTED_MASS_CAP = 16.0
SATURATED = 40.0   # m_R/cap beyond which sech²(m_R/cap)·m_R² is below 1e-31·cap²: taken as 0
#: m; the objective keeps following its link (and body point) until another pair is closer by
#: this much: two links at nearly the same distance (upper arm and elbow drum) would otherwise
#: trade places every few cycles, each trade a blend
SWITCH_HYSTERESIS = 0.01


def contact_point_state(state: ArmState, point, jacobian, jacobian_rate) -> ArmState:
    """``state`` with the tip replaced by a contact point: x → p_c [m], J → J_c, J̇ → J̇_c."""
    values = state.values.copy()
    n = values.shape[1]
    values[J_ROWS:J_ROWS + 3] = jacobian
    values[JDOT_ROWS:JDOT_ROWS + 3] = jacobian_rate
    values[M_ROW + 2 * n + 3, :3] = point
    return ArmState(state.model, values, state.has_dynamics)


def capped_reflected_mass_terms(objective: MinimizeEffectiveMass, point_state: ArmState, u,
                                cap: float):
    """(f, ∇f) of the saturated reflected mass f = cap·tanh(m_R/cap) [kg], m_R = 1/h,
    h = uᵀJ_cM⁻¹J_cᵀu: ∇f = sech²(m_R/cap)·∇m_R = −sech²(m_R/cap)·m_R²·∇h.

    Below the cap f ≈ m_R (within 8 % and its gradient within 21 % at m_R ≤ cap/2) and is
    descended the same way. Near a joint axis (or on link 1 along its axis) p_c can hardly
    move along u and m_R → ∞: there ∇m_R = −∇h/h² has no bound, and lowering m_R would mean
    making a point that cannot approach the person move toward them. sech² fades the gradient
    out instead (it is exactly 0 for m_R = ∞), and f stays finite.
    """
    h, grad_h = objective.inverse_mass_terms(point_state, u)
    x = 1.0 / (h * cap) if h * cap > 1.0 / SATURATED else SATURATED   # m_R / cap
    if x >= SATURATED:
        return cap, np.zeros_like(grad_h)
    sech = 1.0 / np.cosh(x)
    return cap * float(np.tanh(x)), -(sech * sech * (cap * x) ** 2) * grad_h


def contact_objective_terms(objective: Objective, state: ArmState, contact: Contact,
                            monitor: ContactMonitor, mass_cap: float = REFLECTED_MASS_CAP):
    """(f, ∇f, d(∇f)/dt) of ``objective`` at the contact point of ``contact`` (see module doc)."""
    u_c, u_c_rate = contact.direction, contact.direction_rate
    n = state.q.size
    if isinstance(objective, NoObjective):
        zero = np.zeros(n)
        return 0.0, zero, zero
    if objective.kernel_objective == FORCE_MEASURE:   # the compiled form, on J_c and u_c
        grad, grad_rate = np.empty(n), np.empty(n)
        value = force_measure_terms(contact.jacobian, contact.jacobian_rate, state.axes,
                                    state.axes_rate, u_c, u_c_rate, grad, grad_rate)
        return float(value), grad, grad_rate
    point_state = contact_point_state(state, contact.contact_point, contact.jacobian,
                                      contact.jacobian_rate)
    if isinstance(objective, MinimizeEffectiveMass):
        terms = lambda s, u: capped_reflected_mass_terms(objective, s, u, mass_cap)
    else:
        terms = lambda s, u: (objective.value(s, u), objective.gradient(s, u))
    value, grad = terms(point_state, u_c)
    rates = []
    for sign in (1.0, -1.0):   # the pair's closest point found anew at q ± hq̇: it slides
        q = state.q + sign * FD_STEP * state.qd
        moved = state.model.state(q, state.qd)
        p_c, J_c = monitor.pair_point_jacobian(q, contact.link_index, contact.body_index)
        u = contact.body_centre - p_c
        moved_point = contact_point_state(moved, p_c, J_c, np.zeros_like(J_c))
        rates.append(terms(moved_point, u / np.linalg.norm(u))[1])
    return float(value), grad, (rates[0] - rates[1]) / (2.0 * FD_STEP)


def _smoothstep(s: float):
    """(w, dw/ds) of w = 3s² − 2s³ on [0, 1]."""
    s = min(max(s, 0.0), 1.0)
    return s * s * (3.0 - 2.0 * s), 6.0 * s * (1.0 - s)


class ContactSubtask:
    """The sub-task (f, g, ġ) of eq. (3)–(4) at the contact point, blended over switches.

    Args:
        objective: the session's objective; gain: k (g = ±k∇f); blend_time: T [s] (0: none);
        monitor: the contact monitor (for the point Jacobians of the finite difference).
    """

    def __init__(self, objective: Objective, gain: float, blend_time: float, monitor: ContactMonitor):
        if not (np.isfinite(blend_time) and blend_time >= 0):
            raise InvalidInput(f"contact_blend_time must be >= 0 s, got {blend_time}")
        self.objective, self.gain, self.blend_time, self.monitor = objective, float(gain), float(blend_time), monitor
        self.reset()

    def reset(self) -> None:
        """Forget the previous pair (a new episode starts from g = 0, blended in)."""
        self._key = None            # (link_index, body_index) of the pair, None: no contact
        self._last = None           # (g, ġ) applied last cycle
        self._blend = None          # (t_s, g_s, ġ_s) of the running blend
        self.switches = 0

    @property
    def pair(self):
        """(link_index, body_index) of the pair the objective follows (None: no contact)."""
        return self._key

    def _held_pair(self, state: ArmState, contact: Contact) -> Contact:
        """The pair the objective follows: the previous one while it is within
        ``SWITCH_HYSTERESIS`` of the closest, else the closest (a switch)."""
        if self._key is None or self._key == (contact.link_index, contact.body_index):
            return contact
        try:
            held = self.monitor.pair_contact(state, *self._key)
        except InvalidInput:          # the person's points changed: that pair is gone
            return contact
        return held if held.distance <= contact.distance + SWITCH_HYSTERESIS else contact

    def subtask(self, state: ArmState, contact: Contact | None, time: float):
        """(f, g, ġ) [unit of f, rad/s, rad/s²] for this cycle at ``time`` [s]."""
        n = state.q.size
        if contact is None:
            value, g_new, g_new_rate = 0.0, np.zeros(n), np.zeros(n)
            key = None
        else:
            contact = self._held_pair(state, contact)
            value, grad, grad_rate = contact_objective_terms(self.objective, state, contact, self.monitor)
            signed = self.gain if self.objective.ascend else -self.gain
            g_new, g_new_rate = signed * grad, signed * grad_rate
            key = (contact.link_index, contact.body_index)
        if key != self._key:
            self._key = key
            if self._last is not None and self.blend_time > 0.0:
                self._blend = (float(time), self._last[0], self._last[1])
                self.switches += 1
        g, g_rate = g_new, g_new_rate
        if self._blend is not None:
            t_s, g_s, g_s_rate = self._blend
            w, dw = _smoothstep((time - t_s) / self.blend_time)
            if w >= 1.0:
                self._blend = None
            else:
                g_old = g_s + g_s_rate * (time - t_s)
                w_rate = dw / self.blend_time
                g = (1.0 - w) * g_old + w * g_new
                g_rate = (1.0 - w) * g_s_rate + w * g_new_rate + w_rate * (g_new - g_old)
        self._last = (g, g_rate)
        return float(value), g, g_rate
