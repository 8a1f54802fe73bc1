"""Rigid-body simulation of the arm: Pinocchio's forward dynamics (ABA) integrated with
classical RK4 at a fixed physics step, torque held constant over a step (zero-order hold).

q̈ = ABA(q, q̇, τ − b q̇), with optional viscous friction b [N·m·s/rad]. The applied torque
is clamped at the URDF effort limits. ``brake()`` holds every joint (q̇ = 0, q fixed), as the
LWA4D's module brakes do on communication loss. Deterministic: the same inputs give the
same trajectory bit for bit.

A physics step is four Pinocchio ``aba`` calls with the RK4 stage arithmetic between them in
kernels (jit.py): ``rk4_start``, ``rk4_stage``, ``rk4_finish``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ...errors import InvalidInput
from ..numerics.jit import jit
from .model import ArmModel, as_vector, kernel_vector

# rows of the RK4 work array: step start (q, q̇), the next ABA's input (q, v, τ − b v), the
# stage results the final combination needs, the held torque τ and the friction b
_Q, _QD, _STAGE_Q, _STAGE_V, _STAGE_TAU, _V2, _V3, _A1, _A2, _A3, _TAU, _FRICTION = range(12)
POSITION_VIOLATION, VELOCITY_VIOLATION = 1, 2   # rk4_finish's flags


@jit
def clamp_torque(tau, limit, clamp, out):
    """out = τ clamped at ±limit (when ``clamp``); returns -1 if τ is not finite, else 1 when
    a joint was clamped, 0 when none was."""
    clamped = 0
    for i in range(tau.shape[0]):
        value = tau[i]
        if not math.isfinite(value):
            return -1
        if clamp and (value > limit[i] or value < -limit[i]):
            value = min(max(value, -limit[i]), limit[i])
            clamped = 1
        out[i] = value
    return clamped


@jit
def rk4_start(q, qd, tau, work):
    """Step start (q, q̇), held torque τ and the first stage's ABA input (q, q̇, τ − b q̇)."""
    for i in range(q.shape[0]):
        work[_Q, i] = q[i]
        work[_QD, i] = qd[i]
        work[_TAU, i] = tau[i]
        work[_STAGE_Q, i] = q[i]
        work[_STAGE_V, i] = qd[i]
        work[_STAGE_TAU, i] = tau[i] - work[_FRICTION, i] * qd[i]


@jit
def rk4_stage(stage, h, a, work):
    """After stage 1, 2 or 3's ABA gave q̈ = a: the next stage's input. With k_1 = (q̇, a_1):
    stage 2 at (q + h/2 q̇, q̇ + h/2 a_1), stage 3 at (q + h/2 v_2, q̇ + h/2 a_2), stage 4 at
    (q + h v_3, q̇ + h a_3)."""
    half = 0.5 * h
    for i in range(a.shape[0]):
        q, qd = work[_Q, i], work[_QD, i]
        if stage == 1:
            work[_A1, i] = a[i]
            work[_STAGE_Q, i] = q + half * qd
            v = qd + half * a[i]
            work[_V2, i] = v
        elif stage == 2:
            work[_A2, i] = a[i]
            work[_STAGE_Q, i] = q + half * work[_V2, i]
            v = qd + half * a[i]
            work[_V3, i] = v
        else:
            work[_A3, i] = a[i]
            work[_STAGE_Q, i] = q + h * work[_V3, i]
            v = qd + h * a[i]
        work[_STAGE_V, i] = v
        work[_STAGE_TAU, i] = work[_TAU, i] - work[_FRICTION, i] * v


@jit
def rk4_finish(h, a4, work, limits, out):
    """out = (q, q̇) after the step: q + h/6 (q̇ + 2(v_2 + v_3) + v_4) and
    q̇ + h/6 (a_1 + 2(a_2 + a_3) + a_4); returns the limit-violation flags of that state
    (``limits`` rows: lower and upper positions, speeds)."""
    sixth = h / 6.0
    flags = 0
    for i in range(a4.shape[0]):
        q = work[_Q, i] + sixth * (work[_QD, i] + 2.0 * (work[_V2, i] + work[_V3, i]) + work[_STAGE_V, i])
        qd = work[_QD, i] + sixth * (work[_A1, i] + 2.0 * (work[_A2, i] + work[_A3, i]) + a4[i])
        out[0, i], out[1, i] = q, qd
        if q < limits[0, i] or q > limits[1, i]:
            flags |= POSITION_VIOLATION
        if abs(qd) > limits[2, i]:
            flags |= VELOCITY_VIOLATION
    return flags


def physics_substeps(period: float, physics_dt: float) -> int:
    """Physics steps per control period; ``InvalidInput`` unless ``period`` is a whole number
    (≥ 1) of ``physics_dt`` (to 1e-6 of a step)."""
    substeps = period / physics_dt if physics_dt > 0 else math.nan
    if not math.isfinite(substeps) or round(substeps) < 1 or abs(substeps - round(substeps)) > 1e-6:
        raise InvalidInput(f"control period {period} s must be a whole number of physics steps "
                           f"({physics_dt} s)")
    return int(round(substeps))


@dataclass
class LimitViolations:
    """Counts of integration steps at which a joint was outside its URDF limits."""

    position: int = 0
    velocity: int = 0
    effort_clamped: int = 0


class ArmSimulator:
    """Fixed-step simulator of the arm.

    Args:
        model: the arm model (its Pinocchio model and limits are used; its data is not).
        q0, qd0: initial state [rad], [rad/s] (default at rest).
        dt: physics step [s] (≤ 1 ms recommended).
        friction: viscous friction b, scalar or per joint [N·m·s/rad].
        clamp_effort: clamp applied torques at the effort limits.
    """

    def __init__(self, model: ArmModel, q0, qd0=None, dt: float = 1e-3, friction=0.0,
                 clamp_effort: bool = True):
        self.arm = model
        self.model = model.model
        self.data = self.model.createData()
        n = model.n
        if not (np.isfinite(dt) and dt > 0):
            raise InvalidInput(f"physics step dt must be > 0 s, got {dt}")
        self.dt = float(dt)
        # t = steps / (steps per second): exactly k/rate for the usual steps (1 ms → 0.009, not
        # 9·0.001 = 0.009000000000000001), so it matches integer-nanosecond ROS stamps.
        per_second = 1.0 / self.dt
        self._steps_per_second = float(round(per_second)) if abs(per_second - round(per_second)) < 1e-9 else per_second
        fr = np.asarray(friction, dtype=float).reshape(-1)
        self.friction = np.full(n, float(fr[0])) if fr.size == 1 else np.array(as_vector(fr, n, "friction"))
        if np.any(self.friction < 0):
            raise InvalidInput("friction must be >= 0")
        self._check_friction_stability(as_vector(q0, n, "initial positions"))
        self._work = np.zeros((12, n))
        self._work[_FRICTION] = self.friction
        self._limits = np.vstack((model.limits.lower, model.limits.upper, model.limits.velocity))
        self._stage = (self._work[_STAGE_Q], self._work[_STAGE_V], self._work[_STAGE_TAU])
        self.clamp_effort = bool(clamp_effort)
        self.q = as_vector(q0, n, "initial positions").copy()
        self.qd = np.zeros(n) if qd0 is None else as_vector(qd0, n, "initial velocities").copy()
        self.t = 0.0
        self.steps = 0
        self.tau_applied = np.zeros(n)
        self.braked = False
        self.violations = LimitViolations()

    def _check_friction_stability(self, q0):
        """Explicit RK4 is stable for a joint's viscous decay rate b/I only while
        h·b/I ≲ 2.78; refuse frictions beyond 2.0·I_ii/dt (I_ii from M(q0)) with a clear error."""
        inertia = np.diag(pin.crba(self.model, self.data, q0))
        bound = 2.0 * inertia / self.dt
        bad = np.flatnonzero(self.friction > bound)
        if bad.size:
            names = ", ".join(f"{self.arm.joint_names[i]}: {self.friction[i]:g} > {bound[i]:.3g}" for i in bad)
            raise InvalidInput(f"viscous friction too high for a stable {self.dt:g} s step ({names} "
                               "N·m·s/rad); lower it or the physics step")

    def applied_torque(self, tau) -> np.ndarray:
        """τ as the drives apply it: validated, clamped at the effort limits."""
        n = self.arm.n
        tau = kernel_vector(tau, n, "torque")
        applied = np.empty(n)
        status = clamp_torque(tau, self.arm.limits.effort, self.clamp_effort, applied)
        if status < 0:
            as_vector(tau, n, "torque")   # raises InvalidInput
        self.violations.effort_clamped += status
        return applied

    def step(self, tau, duration: float | None = None) -> None:
        """Advance by ``duration`` [s] (default one physics step) holding torque τ [N·m].

        ``duration`` is split into whole physics steps (it must be a multiple of dt to 1e-9).
        """
        n_steps = 1 if duration is None else int(round(duration / self.dt))
        if n_steps < 1 or (duration is not None and abs(n_steps * self.dt - duration) > 1e-9):
            raise InvalidInput(f"duration {duration} s is not a whole number of {self.dt} s steps")
        tau = self.applied_torque(tau)
        self.tau_applied = tau
        if self.braked:   # brake() zeroed q̇; the held state does not change
            self._advance_time(n_steps)
            return
        model, data, h, work, limits = self.model, self.data, self.dt, self._work, self._limits
        stage_q, stage_v, stage_tau = self._stage
        q, qd = self.q, self.qd
        for _ in range(n_steps):
            rk4_start(q, qd, tau, work)
            for stage in (1, 2, 3):
                rk4_stage(stage, h, pin.aba(model, data, stage_q, stage_v, stage_tau), work)
            new = np.empty((2, q.shape[0]))   # new arrays: callers may keep the old ones
            flags = rk4_finish(h, pin.aba(model, data, stage_q, stage_v, stage_tau), work, limits, new)
            q, qd = new[0], new[1]
            # counted per physics step
            if flags & POSITION_VIOLATION:
                self.violations.position += 1
            if flags & VELOCITY_VIOLATION:
                self.violations.velocity += 1
        self.q, self.qd = q, qd
        self._advance_time(n_steps)

    def _advance_time(self, n_steps):
        self.steps += n_steps
        self.t = self.steps / self._steps_per_second

    def brake(self) -> None:
        """Engage the brakes: hold q, zero q̇ until ``release()``."""
        self.braked = True
        self.qd = np.zeros_like(self.qd)

    def release(self) -> None:
        """Release the brakes (the arm starts from rest at the held position)."""
        self.braked = False

    def energy(self) -> float:
        """Kinetic + potential energy [J] of the current state."""
        pin.computeKineticEnergy(self.model, self.data, self.q, self.qd)
        pin.computePotentialEnergy(self.model, self.data, self.q)
        return float(self.data.kinetic_energy + self.data.potential_energy)
