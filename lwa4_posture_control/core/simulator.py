"""Rigid-body simulation of the arm: Pinocchio's forward dynamics (ABA) integrated with
classical RK4 at a fixed physics step, torque held constant over a step (zero-order hold).

q̈ = ABA(q, q̇, τ − b q̇), with optional viscous friction b [N·m·s/rad]. The applied torque
is clamped at the URDF effort limits. ``brake()`` holds every joint (q̇ = 0, q fixed), as the
LWA4D's module brakes do on communication loss. Deterministic: the same inputs give the
same trajectory bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import InvalidInput
from .model import ArmModel, as_vector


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
        self.friction = np.full(n, float(fr[0])) if fr.size == 1 else as_vector(fr, n, "friction")
        if np.any(self.friction < 0):
            raise InvalidInput("friction must be >= 0")
        self._check_friction_stability(as_vector(q0, n, "initial positions"))
        self._frictionless = not np.any(self.friction)
        self.clamp_effort = clamp_effort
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

    def _acceleration(self, q, qd, tau):
        if self._frictionless:
            return pin.aba(self.model, self.data, q, qd, tau)
        return pin.aba(self.model, self.data, q, qd, tau - self.friction * qd)

    def applied_torque(self, tau) -> np.ndarray:
        """τ as the drives apply it: validated, clamped at the effort limits."""
        tau = as_vector(tau, self.arm.n, "torque")
        if self.clamp_effort:
            limit = self.arm.limits.effort
            clamped = np.minimum(np.maximum(tau, -limit), limit)
            if np.any(clamped != tau):
                self.violations.effort_clamped += 1
            return clamped
        return tau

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
        q, qd, h = self.q, self.qd, self.dt
        half, sixth = 0.5 * h, h / 6.0
        accel = self._acceleration
        lower, upper, vmax = self.arm.limits.lower, self.arm.limits.upper, self.arm.limits.velocity
        for _ in range(n_steps):
            a1 = accel(q, qd, tau)
            v2 = qd + half * a1
            a2 = accel(q + half * qd, v2, tau)
            v3 = qd + half * a2
            a3 = accel(q + half * v2, v3, tau)
            v4 = qd + h * a3
            a4 = accel(q + h * v3, v4, tau)
            q = q + sixth * (qd + 2.0 * (v2 + v3) + v4)
            qd = qd + sixth * (a1 + 2.0 * (a2 + a3) + a4)
            # counted per physics step; min/max of the stacked margins is one pass each
            if min((q - lower).min(), (upper - q).min()) < 0.0:
                self.violations.position += 1
            if (np.abs(qd) - vmax).max() > 0.0:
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
