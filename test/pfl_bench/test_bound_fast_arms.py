"""The governor's strict bound (issue 19, point 6) on a fast arm, the Franka Panda, in short
closed loops (controller ↔ simulator) cut from the posture suite's scenarios at the samples
where it failed (docs/speed-governor.md, "Looking ahead"):

- the path starts from rest with the tip already within pfl_distance of a face: a grows with
  the path's acceleration while σ still falls (face_beside_wide_swing, the first 0.3 s);
- the hand slides past a face at 1.8 m/s: its approach speed along u_c turns from receding to
  approaching at ~9 m/s², faster than σ falls from 1 within entry_time, unless the target looks
  ahead by the measured rate ȧ (person_walking_through, objective none, up to 2.35 s);
- the closest pair jumps from the right finger to the hand, which is not next to it in the
  monitor's link order (person_walking_through, maximize_pfl_speed, up to 1.7 s);
- the self-motion of minimize_effective_mass takes more than the path leaves: with s* =
  min(1, V/b) it drove the hand into the zone at 1.87·v_max at 0.28 s (s = 0.93, b = 2·V) and
  then held σ at 0 (face_beside_wide_swing; its approach budget, self_motion_budget.py);
- σ rising while the hand's approach turns (maximize_pfl_speed, the walking person, up to
  2.6 s): a receding neighbour releases σ toward 0.9 while the hand's a turns from −0.44 to
  +0.3 m/s at ~9 m/s² per path time; main's governor reached 1.055·v_max within pfl_distance
  (1.32 of safety_factor·v_max settled); a's rate is now looked ahead over the time a rising σ
  needs to turn (governor.path_look_ahead);
- the self-motion's b growing faster than s can fall (minimize_effective_mass, the face, up to
  2.75 s; main 1.017 of safety_factor·v_max settled): the applied s is capped every cycle to
  σ·max(a, 0) + s·b ≤ V (governor.strict_scale).

Checked with ``governor_metrics`` as the suite checks it, on the simulated approach speed v_c:
v_c ≤ v_max at every sample within pfl_distance and v_c ≤ safety_factor·v_max (within
BOUND_TOLERANCE) at every settled one. Each run also asserts that the governor limited the
path there (σ < 1 with the pair within pfl_distance), so the check is not vacuous."""

import dataclasses

import numpy as np
import pytest

from lwa4_posture_control.core.control.session import ControlSession
from lwa4_posture_control.core.offline.experiment import governor_metrics
from lwa4_posture_control.core.robot.simulator import ArmSimulator
from lwa4_posture_control.core.safety.governor import BOUND_TOLERANCE
from lwa4_posture_control.pfl_bench.scenario import load_suite

RATE = 1000.0
CASES = {"start_within_the_zone": ("face_beside_wide_swing", "none", 0.3),
         "hand_sliding_past_the_face": ("person_walking_through", "none", 2.35),
         "pair_jumping_finger_to_hand": ("person_walking_through", "maximize_pfl_speed", 1.7),
         "self_motion_within_its_budget": ("face_beside_wide_swing", "minimize_effective_mass", 0.4),
         "rising_sigma_while_the_hand_turns": ("person_walking_through", "maximize_pfl_speed", 2.6),
         "self_motion_capped_every_cycle": ("face_beside_wide_swing", "minimize_effective_mass", 2.75)}


@pytest.fixture(scope="module")
def panda_suite():
    suite = {scenario.name: scenario for scenario in load_suite(robot="panda")}
    return suite, next(iter(suite.values())).model()


def _run(scenario, objective, model):
    config = scenario.controller_config(objective, governed=True)
    session, sim = ControlSession(model, config), ArmSimulator(model, scenario.q0, dt=1.0 / RATE)
    names = ("t", "path_time", "speed_scaling", "speed_budget", "approach_speed",
             "contact_distance", "speed_ratio")
    log = {name: np.full(int(round(scenario.duration * RATE)), np.nan) for name in names}
    tau = 0.0
    for k in range(log["t"].size):
        step = session.step(sim.q, sim.qd, k / RATE, body_points=scenario.person_at(tau))
        tau = step.path_time
        log["t"][k], log["path_time"][k], log["speed_scaling"][k] = k / RATE, tau, step.speed_scaling
        log["speed_budget"][k] = step.governor.speed_budget
        if step.contact is not None:
            c = step.contact
            log["approach_speed"][k], log["contact_distance"][k] = c.approach_speed, c.distance
            log["speed_ratio"][k] = c.approach_speed / c.permissible_speed
        sim.step(step.output.tau, 1.0 / RATE)
    return log, config


@pytest.mark.parametrize("case", CASES)
def test_the_strict_bound_holds_on_the_panda(panda_suite, case):
    name, objective, duration = CASES[case]
    suite, model = panda_suite
    log, config = _run(dataclasses.replace(suite[name], duration=duration), objective, model)
    near = np.nan_to_num(log["contact_distance"], nan=np.inf) <= config.pfl_distance
    assert np.any(near & (log["speed_scaling"] < 0.9)), "the governor did not limit the path here"
    metrics = governor_metrics({**log, "pfl_distance": config.pfl_distance, "dt": 1.0 / RATE}, np.inf)
    worst = float(np.max(log["speed_ratio"][near]))
    print(f"{case}: max v_c/v_max within pfl_distance {worst:.3f}, settled v_c/V "
          f"{metrics['bound_max_ratio_settled']:.3f}")
    assert worst <= 1.0
    assert metrics["bound_max_ratio_settled"] <= 1.0 + BOUND_TOLERANCE
    assert metrics["bound_held"]
