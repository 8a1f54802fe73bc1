"""One closed-loop run of a benchmark scenario (offline, no ROS): the control session of the
nodes and the simulator, the person's body points offered every cycle at the path time τ of
the cycle before (``scenario.py``). Not a certified safety function.

``run_scenario(scenario, objective, governed)`` returns the run's figures:

- ``lap_time_s``: the first t with τ ≥ one lap (the trajectory's duration; NaN if the run ends
  first); ``max_tip_error_after_2s_m``, ``max_subtask_error_after_2s`` (‖ė_N‖ [rad/s]),
  ``max_speed_fraction`` (max over the run and the joints of |q̇_i|/q̇_max,i);
- with the governor: the bound as ``governor_metrics`` checks it (experiment.py:
  ``bound_max_ratio_settled`` = max v_c/(safety_factor·v_max) over the settled samples within
  pfl_distance) and ``max_speed_ratio_near`` = max v_c/v_max within pfl_distance; ``bound_held``
  when the first is ≤ 1 + ``BOUND_TOLERANCE`` and the second ≤ 1;
- without it (the ungoverned reference): ``binding_share``, the share of the lap (in τ, every
  ``SCALING_EVERY`` cycles) where σ*(q) < 1 for the path's joint velocity J⁺x′
  (``path_scaling.permissible_scaling``: what the governor would have to do), the lap time
  ∫dτ/σ* that follows (``static_lap_time_s``, the oracle's convention applied to this run's
  postures) and ``task_over_speed_limit_samples`` (cycles whose path alone needs more than
  speed_limit_fraction of a joint's speed limit), and ``binding_share_by_region`` (the same
  share split by the region of the pair that limits σ*: which body regions make ISO bind).
"""

from __future__ import annotations

import math
import time

import numpy as np

from ..core.offline.experiment import governor_metrics
from ..core.offline.metrics import speed_ratio
from ..core.robot.model import ArmModel
from ..core.robot.simulator import ArmSimulator
from ..core.control.session import ControlSession
from ..core.safety.path_scaling import path_joint_velocity, permissible_scaling
from .scenario import BenchScenario

RATE = 1000.0          # Hz, control and physics
SCALING_EVERY = 10     # cycles between σ* evaluations of the ungoverned reference
AFTER = 2.0            # s: tracking figures after the start transient


def run_scenario(scenario: BenchScenario, objective: str, governed: bool = True,
                 model: ArmModel | None = None) -> dict:
    """The figures of one run (module docstring), on the scenario's robot from its rest
    posture q0 (``model``: that robot's ``ArmModel``, default built once per process)."""
    started = time.perf_counter()
    model = model or scenario.model()
    config = scenario.controller_config(objective, governed)
    session = ControlSession(model, config)
    sim = ArmSimulator(model, scenario.q0, dt=1.0 / RATE)
    steps = int(round(scenario.duration * RATE))
    names = ("path_time", "speed_scaling", "tip_error", "e_N", "speed_fraction", "approach_speed",
             "permissible_speed", "contact_distance", "speed_budget", "task_too_fast")
    log = {name: np.full(steps, np.nan) for name in names}
    velocity_limit = model.limits.velocity
    scaling, limiting, tau, lap = [], [], 0.0, None
    for k in range(steps):
        t = k / RATE
        step = session.step(sim.q, sim.qd, t, body_points=scenario.person_at(tau))
        if lap is None:
            lap = float(session.trajectory.duration)
        tau, out = step.path_time, step.output
        log["path_time"][k], log["speed_scaling"][k] = tau, step.speed_scaling
        log["tip_error"][k] = float(np.linalg.norm(out.x_desired - out.x))
        log["e_N"][k] = out.subtask_error_norm
        log["speed_fraction"][k] = float(np.max(np.abs(sim.qd) / velocity_limit))
        log["task_too_fast"][k] = float(out.task_exceeds_speed_limit)
        if step.contact is not None:
            c = step.contact
            log["approach_speed"][k], log["permissible_speed"][k] = c.approach_speed, c.permissible_speed
            log["contact_distance"][k] = c.distance
        if step.governor is not None:
            log["speed_budget"][k] = step.governor.speed_budget
        if not governed and k % SCALING_EVERY == 0 and tau < lap:
            _, x_prime, _ = session.trajectory.sample(tau)
            if np.any(x_prime):
                qd_path = path_joint_velocity(step.state.J, x_prime)
                permitted = permissible_scaling(
                    session.contact_monitor, step.state, scenario.person_at(tau), qd_path,
                    config.safety_factor, config.pfl_distance)
                scaling.append(permitted.sigma)
                limiting.append(None if permitted.binding is None or permitted.sigma >= 1.0
                                else permitted.binding.region)
            else:
                scaling.append(1.0)
                limiting.append(None)
        sim.step(out.tau, 1.0 / RATE)
    result = _figures(log, lap, governed, np.array(scaling), config, time.perf_counter() - started)
    if not governed:
        result["binding_share_by_region"] = binding_by_region(limiting)
    return result


def binding_by_region(limiting) -> dict:
    """{region: share of the σ* samples where ISO binds (σ* < 1) with the limiting pair on a
    body point of that region}; the shares add up to ``binding_share``."""
    if not limiting:
        return {}
    regions = sorted({r for r in limiting if r is not None})
    return {r: sum(1 for x in limiting if x == r) / len(limiting) for r in regions}


def _figures(log: dict, lap: float, governed: bool, scaling: np.ndarray, config, wall: float) -> dict:
    t = np.arange(log["path_time"].size) / RATE
    reached = np.flatnonzero(log["path_time"] >= lap - 1e-9)
    after = t >= AFTER
    result = {"lap_s": lap, "lap_time_s": float(t[reached[0]]) if reached.size else math.nan,
              "max_tip_error_after_2s_m": float(np.max(log["tip_error"][after])),
              "max_subtask_error_after_2s": float(np.max(log["e_N"][after])),
              "max_speed_fraction": float(np.max(log["speed_fraction"])),
              "min_distance_m": float(np.nanmin(log["contact_distance"])), "wall_s": wall}
    if governed:
        ratios = speed_ratio(log["approach_speed"], log["permissible_speed"])
        g = governor_metrics({"t": t, "path_time": log["path_time"], "speed_scaling": log["speed_scaling"],
                              "speed_budget": log["speed_budget"], "approach_speed": log["approach_speed"],
                              "contact_distance": log["contact_distance"], "speed_ratio": ratios,
                              "pfl_distance": config.pfl_distance, "dt": 1.0 / RATE}, lap)
        ratio = ratios[log["contact_distance"] <= config.pfl_distance]
        result.update({"min_speed_scaling": g["min_speed_scaling"],
                       "bound_max_ratio_settled": g.get("bound_max_ratio_settled", math.nan),
                       "max_speed_ratio_near": float(np.max(ratio)) if ratio.size else math.nan,
                       "bound_held": g["bound_held"] if "bound_held" in g else True})
    else:
        result.update({"binding_share": float(np.mean(scaling < 1.0)) if scaling.size else 0.0,
                       "static_lap_time_s": float(np.mean(1.0 / np.maximum(scaling, 1e-9)) * lap)
                       if scaling.size else lap,
                       "task_over_speed_limit_samples": int(np.count_nonzero(log["task_too_fast"] > 0))})
    return result
