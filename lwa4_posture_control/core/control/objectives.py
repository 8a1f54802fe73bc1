"""Sub-task objectives for the self-motion (paper §3–4).

Each objective is a scalar measure f(q; u) of the posture, with its gradient ∇f [unit/rad]
and the time derivative of that gradient d(∇f)/dt along the motion (q̇, u̇). The sub-task
vector is g = k∇f (ascend f) or g = −k∇f (descend f), eq. (3)–(4): ``subtask_vector`` and
``subtask_vector_rate``.

Adding an objective is one subclass with ``name``, ``ascend``, ``value``, ``gradient`` and
(optionally) ``gradient_rate``; ``OBJECTIVES`` registers it by name. The controller calls
``subtask`` (numpy) for it. The force objectives also have a compiled form: the controller's
kernel evaluates ``force_measure_terms`` itself (``kernel_objective`` = ``FORCE_MEASURE``),
the same function their Python methods call.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from ...errors import UnknownObjective
from ..numerics.jit import jit
from ..robot.model import ArmState, as_vector, hessian_contraction_into

#: ``Objective.kernel_objective`` values: what the controller's kernel evaluates itself
EXTERNAL, FORCE_MEASURE = 0, 1


class Objective(ABC):
    """A posture measure f(q; u) and whether the self-motion ascends or descends it."""

    name: str = ""
    ascend: bool = True
    #: unit of f, for documentation and plots
    unit: str = ""
    #: EXTERNAL: the controller takes (f, g, ġ) from ``subtask``; else the compiled form
    #: the controller's kernel evaluates. A subclass that overrides any of the methods
    #: below falls back to EXTERNAL, so its own mathematics is what runs.
    kernel_objective: int = EXTERNAL

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if "kernel_objective" not in vars(cls) and any(
                name in vars(cls) for name in ("value", "gradient", "gradient_rate", "evaluate", "subtask")):
            cls.kernel_objective = EXTERNAL

    @abstractmethod
    def value(self, state: ArmState, u: np.ndarray) -> float:
        """f(q; u) for unit force direction u (base frame)."""

    @abstractmethod
    def gradient(self, state: ArmState, u: np.ndarray) -> np.ndarray:
        """∇_q f(q; u) at fixed u [unit/rad]."""

    def gradient_rate(self, state: ArmState, u: np.ndarray, u_rate: np.ndarray) -> np.ndarray:
        """d(∇f)/dt along q̇ and u̇ [unit/(rad·s)].

        Generic fallback, used only by objectives without a closed form: a central
        difference of the analytic gradient along the motion, (∇f(q+hq̇, u+hu̇) −
        ∇f(q−hq̇, u−hu̇))/2h, h = 1e-6 s. Costs two extra snapshots.
        """
        h = 1e-6
        model = state.model
        plus = model.state(state.q + h * state.qd, state.qd)
        minus = model.state(state.q - h * state.qd, state.qd)
        return (self.gradient(plus, u + h * u_rate) - self.gradient(minus, u - h * u_rate)) / (2 * h)

    def evaluate(self, state: ArmState, u: np.ndarray, u_rate: np.ndarray):
        """(f, ∇f, d(∇f)/dt) in one call; subclasses may share intermediate results."""
        return self.value(state, u), self.gradient(state, u), self.gradient_rate(state, u, u_rate)

    # --- sub-task vector g of eq. (3)-(4) -----------------------------------------------
    def subtask(self, state: ArmState, u: np.ndarray, u_rate: np.ndarray, gain: float):
        """(f, g, ġ) with g = ±k∇f [rad/s] (+ to ascend f, − to descend it) and ġ [rad/s²]."""
        value, grad, grad_rate = self.evaluate(state, u, u_rate)
        signed_gain = gain if self.ascend else -gain
        return value, signed_gain * grad, signed_gain * grad_rate


@jit
def force_measure_terms(J, Jdot, axes, axes_rate, u, u_rate, grad, grad_rate):
    """f = uᵀJJᵀu; fills ∇f and d(∇f)/dt (see ``_ForceMeasure``) and returns f."""
    n = J.shape[1]
    w, w_rate = np.empty(n), np.empty(n)
    for k in range(n):
        wk, wk_rate = 0.0, 0.0
        for c in range(3):
            wk += J[c, k] * u[c]
            wk_rate += Jdot[c, k] * u[c] + J[c, k] * u_rate[c]
        w[k], w_rate[k] = wk, wk_rate
    S, S_rate = np.empty((n, n)), np.empty((n, n))
    hessian_contraction_into(J, Jdot, axes, axes_rate, u, u_rate, S, S_rate)
    value = 0.0
    for i in range(n):
        value += w[i] * w[i]
        total, total_rate = 0.0, 0.0
        for k in range(n):
            total += S[i, k] * w[k]
            total_rate += S_rate[i, k] * w[k] + S[i, k] * w_rate[k]
        grad[i] = 2.0 * total
        grad_rate[i] = 2.0 * total_rate
    return value


class _ForceMeasure(Objective):
    """f = uᵀJJᵀu (paper eq. 8) = φ⁻², the inverse squared force transmission ratio along u.

    With w = Jᵀu and the position Hessian H (H[i,k] = ∂²x/∂q_i∂q_k):
    ∇f_i = 2 uᵀ H[i] w and d(∇f_i)/dt = 2(u̇ᵀH[i]w + uᵀḢ[i]w + uᵀH[i]ẇ), ẇ = J̇ᵀu + Jᵀu̇.
    """

    unit = "m²"
    kernel_objective = FORCE_MEASURE

    def value(self, state, u):
        w = state.J.T @ u
        return float(w @ w)

    def gradient(self, state, u):
        return self.evaluate(state, u, np.zeros(3))[1]

    def gradient_rate(self, state, u, u_rate):
        return self.evaluate(state, u, u_rate)[2]

    def evaluate(self, state, u, u_rate):
        n = state.J.shape[1]
        grad, grad_rate = np.empty(n), np.empty(n)
        value = force_measure_terms(state.J, state.Jdot, state.axes, state.axes_rate,
                                    np.array(as_vector(u, 3, "u")), np.array(as_vector(u_rate, 3, "u_rate")),
                                    grad, grad_rate)
        return float(value), grad, grad_rate


class MinimizeForce(_ForceMeasure):
    """Minimise the static force the arm can exert along u: ascend uᵀJJᵀu (g = +k∇f)."""

    name = "minimize_force"
    ascend = True


class MaximizeForce(_ForceMeasure):
    """Maximise the static force the arm can exert along u: descend uᵀJJᵀu (g = −k∇f)."""

    name = "maximize_force"
    ascend = False


class MinimizeEffectiveMass(Objective):
    """Minimise the effective mass along u, m_u = 1/(uᵀJM⁻¹Jᵀu) [kg] (Khatib 1995; beyond the paper).

    With h = uᵀJM⁻¹Jᵀu and λ = M⁻¹Jᵀu: ∂h/∂q_i = 2uᵀH[i]λ − λᵀ(∂M/∂q_i)λ (the last term from
    Pinocchio's RNEA derivatives) and ∇m_u = −m_u²∇h. Descends m_u. Its gradient rate uses the
    generic central difference along the motion (a closed form would need ∂²M/∂q²).
    """

    name = "minimize_effective_mass"
    ascend = False
    unit = "kg"

    def value(self, state, u):
        w = state.J.T @ u
        return float(1.0 / (w @ state.M_inv @ w))

    def inverse_mass_terms(self, state, u):
        """(h, ∇h): h = uᵀJM⁻¹Jᵀu = 1/m_u [1/kg] and its gradient [1/(kg·rad)]."""
        w = state.J.T @ u
        lam = state.M_inv @ w
        h = float(w @ lam)
        return h, 2.0 * state.hessian_contraction(u) @ lam - state.inertia_derivative_quadratic(lam)

    def gradient(self, state, u):
        h, grad_h = self.inverse_mass_terms(state, u)
        return -grad_h / (h * h)


class NoObjective(Objective):
    """Pure tracking: g = 0, the self-motion is only damped (ė_N = −θ̇_N)."""

    name = "none"

    def value(self, state, u):
        return 0.0

    def gradient(self, state, u):
        return np.zeros(state.q.size)

    def gradient_rate(self, state, u, u_rate):
        return np.zeros(state.q.size)


class MaximizePflSpeed(Objective):
    """Raise the path speed the ISO/TS 15066 limit permits: descend f, a smooth form of the
    lap-time density 1/σ over every arm link × body point near the person (pfl_speed.py;
    DESIGN.md "What the posture buys"). It acts at the contact points whatever
    ``objective_point`` says, and needs a person and the path's x′: the session evaluates it
    (``pfl_speed.PflSpeedSubtask``). At the tip alone there is nothing to raise: f = 1, g = 0."""

    name = "maximize_pfl_speed"
    ascend = False
    unit = "1"
    #: the session evaluates it at the contact points (``ControlSession``), not ``subtask``
    acts_at_contacts = True

    def value(self, state, u):
        return 1.0

    def gradient(self, state, u):
        return np.zeros(state.q.size)

    def gradient_rate(self, state, u, u_rate):
        return np.zeros(state.q.size)


OBJECTIVES: dict[str, type[Objective]] = {
    cls.name: cls for cls in (MinimizeForce, MaximizeForce, MinimizeEffectiveMass, NoObjective,
                              MaximizePflSpeed)
}


def make_objective(name: str) -> Objective:
    """The objective registered as ``name``; ``UnknownObjective`` lists the accepted names."""
    try:
        return OBJECTIVES[name]()
    except (KeyError, TypeError):
        raise UnknownObjective(
            f"unknown objective {name!r}; accepted: {', '.join(OBJECTIVES)}") from None
