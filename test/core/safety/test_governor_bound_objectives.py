"""The speed governor's bound holds for EVERY registered objective, in the closed loop
(controller ↔ simulator, offline), docs/speed-governor.md and docs/clamping.md:

- v_c ≤ safety_factor·v_max at every settled sample (from ``stop_time()`` after each entry
  into pfl_distance on) within ``governor.BOUND_TOLERANCE`` (1 %, the controller's tracking of
  the commanded velocity);
- v_c ≤ v_max at EVERY sample within pfl_distance, entries included: the governor acts from
  each pair's acting distance on (governor.py, "Acting before the zone"), so σ is at its
  target when the pair enters the zone. At config/sweep_example.yaml's worst position the arm
  entered the zone at up to 1.10·v_max when the governor acted only within pfl_distance.

v_c is the simulated approach speed u_cᵀJ_cq̇ that the contact monitor logs, not the governor's
own prediction. The test iterates over ``objectives.OBJECTIVES``, so an objective added there is
covered without touching this file. Scenario: config/pfl_scenario.yaml (the wide 10 s lap,
objectives at the contact point) with a face on the path and beside it."""

import numpy as np
import pytest

from lwa4_posture_control import resources
from lwa4_posture_control.core.control.config import (CONTROLLER_NODE, ControllerConfig,
                                                      load_ros_parameters)
from lwa4_posture_control.core.control.objectives import OBJECTIVES
from lwa4_posture_control.core.offline.experiment import ExperimentConfig, governor_metrics, run_experiment
from lwa4_posture_control.core.safety.governor import BOUND_TOLERANCE, stop_time

LAP = 10.0
FACES = {"on_path": ((-0.46, -0.22, 0.73), 6.0),       # the tip passes it at ~4.6 s
         "beside_path": ((-0.45, -0.35, 0.73), 6.0),   # the README's headline scenario
         # config/sweep_example.yaml's position with the largest v_c/v_max within pfl_distance:
         # the arm re-enters pfl_distance at ~4.97 s, there at v_c ≈ v_max
         "sweep_worst": ((-0.45, -0.40, 0.65), 6.0)}


def _config(objective: str) -> ControllerConfig:
    params = load_ros_parameters(resources.config_path("pfl_scenario.yaml"), CONTROLLER_NODE)
    return ControllerConfig.from_parameters({**params, "objective": objective,
                                             "human_body_region": "face",
                                             "speed_governor": "iso_ts_15066"})


@pytest.mark.parametrize("face", sorted(FACES))
@pytest.mark.parametrize("objective", sorted(OBJECTIVES))
def test_the_bound_holds_for_every_objective(model, objective, face):
    position, duration = FACES[face]
    config = ExperimentConfig(controller=_config(objective), duration=duration, human=position,
                              body_region="face", path_duration=LAP)
    log = run_experiment(config, model)
    dt = float(log["dt"])
    distance, ratio = log["contact_distance"], log["speed_ratio"]
    v_c, budget = log["approach_speed"], log["speed_budget"]
    pfl_distance, safety_factor = float(log["pfl_distance"]), float(log["safety_factor"])
    assert pfl_distance == config.controller.pfl_distance and safety_factor < 1.0

    near = np.nan_to_num(distance, nan=np.inf) <= pfl_distance
    # the scenario is meaningful: the person is near for a while and the governor slows the path
    assert near.sum() * dt > 1.0, f"{objective}: the face was within pfl_distance for too short"
    assert log["speed_scaling"].min() < 1.0, f"{objective}: the governor never acted"

    # v_c ≤ v_max at every sample within pfl_distance, the first after each entry included
    worst = int(np.flatnonzero(near)[np.argmax(ratio[near])])
    assert ratio[worst] <= 1.0, (f"{objective}, face {face}: v_c/v_max {ratio[worst]:.4f} at "
                                 f"t={log['t'][worst]:.3f} s, {distance[worst]:.3f} m")

    # v_c ≤ safety_factor·v_max, settled: from stop_time() after each entry into
    # pfl_distance on (the governor acts there: its budget is logged at every such sample)
    settled = near.copy()
    for k in np.flatnonzero(near & ~np.concatenate(([False], near[:-1]))):
        settled[k:k + int(round(stop_time() / dt))] = False
    assert settled.any() and np.isfinite(budget[settled]).all()
    excess = v_c[settled] / (safety_factor * log["permissible_speed"][settled])
    assert excess.max() <= 1.0 + BOUND_TOLERANCE, (
        f"{objective}, face {face}: settled v_c/(sf·v_max) {excess.max():.4f}")

    # the metrics the summaries print say the same (bound_held is the strict claim)
    metrics = governor_metrics(log, LAP)
    assert metrics["bound_max_ratio_settled"] <= 1.0 + BOUND_TOLERANCE
    assert metrics["bound_held"] is True
