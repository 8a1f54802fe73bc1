"""The oracle: the best lap time any posture along the path could allow (DESIGN.md "What the
posture buys, in ISO units"). Not a certified safety function.

For K path times τ_k = (k + ½)·T/K (the midpoints of K equal steps of the lap T [s]), with the
path point x_d(τ_k) and x′(τ_k) [m/s] and the person at τ_k:

    σ_best(τ_k) = max over postures q on the self-motion manifold at x_d(τ_k) of σ*(q)

with σ*(q) = min(1, min_i V_i/a_i) of ``path_scaling.permissible_scaling`` at q̇ = J⁺x′ (s = 0),
at most σ_q, the σ at which J⁺x′ stays within the joint speed limits (``limits.path_speed_scaling``,
as the governor keeps it), and T_best = Σ_k (T/K)/σ_best(τ_k), the midpoint rule of ∫dτ/σ_best. The postures are the IK
solutions within the joint limits (``inverse_kinematics.py``) from ``samples`` seeds: the
reference posture q_ref(τ_k) (IK continued along the path from the rest posture q0 in steps of
``CONTINUATION_STEP``: the minimum-norm motion, close to what objective ``none`` does), half of
the rest q_ref + N(0, ``SEED_SPREAD``²) per joint, half uniform within the limits. Postures in
which the arm touches a body point (a pair distance ≤ 0) are left out. It ignores the bounds on
σ̇ and the continuity of the posture, so T_best is a lower bound on the lap time (an upper
bound on the gain) up to the sampling: more samples can only lower it.
"""

from __future__ import annotations

import numpy as np

from ..core.robot.inverse_kinematics import TipInverseKinematics
from ..core.robot.limits import path_speed_scaling
from ..core.robot.model import ArmModel
from ..core.safety.body_model import load_body_model
from ..core.safety.contact import ContactMonitor
from ..core.safety.path_scaling import path_joint_velocity, permissible_scaling
from .scenario import BenchScenario

CONTINUATION_STEP = 0.01     # s of τ between IK solutions of the reference path
SEED_SPREAD = 0.6            # rad
PATH_SAMPLES = 100           # K
POSTURE_SAMPLES = 200        # seeds per τ_k


def path_times(lap: float, count: int = PATH_SAMPLES) -> np.ndarray:
    """τ_k = (k + ½)·T/K, k = 0 … K − 1 [s]."""
    return (np.arange(count) + 0.5) * lap / count


class Oracle:
    """σ_best at chosen path times of one scenario (module docstring)."""

    def __init__(self, scenario: BenchScenario, model: ArmModel | None = None):
        self.scenario = scenario
        self.model = model or scenario.model()
        self.q0 = scenario.q0            # the robot's rest posture: where every run starts
        self.config = scenario.controller_config("none")
        self.trajectory = self.config.make_trajectory(self.model.tip_position(self.q0))
        self.lap = float(self.trajectory.duration)
        self.ik = TipInverseKinematics(self.model)
        self.monitor = ContactMonitor(self.model, load_body_model(self.config.body_model_file))

    def sigma(self, q, tau: float) -> tuple[float, float]:
        """(min(σ*(q), σ_q), smallest pair distance [m]) at path time τ [s] (s = 0, q̇ = J⁺x′;
        σ_q: the joint speed limits', as the governor's)."""
        _, x_prime, _ = self.trajectory.sample(tau)
        state = self.model.state(q, np.zeros(self.model.n))
        if not np.any(x_prime):
            return 1.0, np.inf
        path_velocity = path_joint_velocity(state.J, x_prime)
        scaling = permissible_scaling(self.monitor, state, self.scenario.person_at(tau), path_velocity,
                                      self.config.safety_factor, self.config.pfl_distance)
        joints = path_speed_scaling(path_velocity, self.model.limits.velocity,
                                    self.config.limits.speed_limit_fraction)
        return min(scaling.sigma, joints), scaling.min_distance

    def reference_postures(self, taus) -> list[np.ndarray]:
        """q_ref(τ) at each of ``taus`` (increasing): IK continued from q0 along the path."""
        q = self.q0.copy()
        postures, tau = [], 0.0
        for target in taus:
            while tau < target:
                tau = min(tau + CONTINUATION_STEP, target)
                q, _ = self.ik.solve(self.trajectory.sample(tau)[0], q)
            postures.append(q.copy())
        return postures

    def postures(self, tau: float, q_ref, samples: int, rng) -> list[np.ndarray]:
        """IK solutions within the limits at x_d(τ) from q_ref and ``samples`` − 1 more seeds."""
        limits = self.model.limits
        seeds = [q_ref] + [q_ref + rng.normal(scale=SEED_SPREAD, size=q_ref.size)
                           if i % 2 else rng.uniform(limits.lower, limits.upper)
                           for i in range(1, samples)]
        return self.ik.self_motion_samples(self.trajectory.sample(tau)[0], seeds)

    def best_over(self, tau: float, postures) -> tuple[float, int]:
        """(max of σ*(q) over the ``postures`` that touch no body point, their number); σ* = 0
        when none is admissible."""
        top, admissible = 0.0, 0
        for q in postures:
            sigma, closest = self.sigma(q, tau)
            if closest > 0.0:
                admissible += 1
                top = max(top, sigma)
        return top, admissible

    def best(self, taus, samples: int = POSTURE_SAMPLES, seed: int = 0) -> dict:
        """σ_best, σ*(q_ref) and the number of admissible postures at each of ``taus``."""
        rng = np.random.default_rng(seed)
        best, reference, counts = [], [], []
        for tau, q_ref in zip(taus, self.reference_postures(taus)):
            top, admissible = self.best_over(tau, self.postures(tau, q_ref, samples, rng))
            sigma_ref, _ = self.sigma(q_ref, tau)
            best.append(max(top, sigma_ref) if admissible else sigma_ref)
            reference.append(sigma_ref)
            counts.append(admissible)
        return {"tau": list(map(float, taus)), "sigma_best": best, "sigma_reference": reference,
                "postures": counts}


def lap_time(sigma, lap: float) -> float:
    """Σ_k (T/K)/σ_k [s] for σ at the K midpoints of the lap T [s] (inf if a σ is 0)."""
    sigma = np.asarray(sigma, dtype=float)
    with np.errstate(divide="ignore"):
        return float(np.sum(lap / sigma.size / sigma))

