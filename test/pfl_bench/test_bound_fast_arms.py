"""The governor's strict bound (issue 19, point 6) on the fast arms, the Franka Panda and the
UR5, in short closed loops (controller ↔ simulator) cut from the posture suite's scenarios at the samples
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
  σ·max(a, 0) + s·b ≤ V (governor.strict_scale);
- a receding pair whose approach rate dips while a crosses 0 and then re-accelerates to ~5 m/s²
  (minimize_force, the walking person, up to 3.5 s; main 1.010·v_max at 3.45 s): σ was released
  toward 1 at the dip. It holds now (0.97·v_max) because the measured self-motion charge below
  changed σ's history before, not by a rule for the dip (docs/speed-governor.md, "Still open");
- on the UR5 the self-motion of minimize_effective_mass asks for joint speeds far above the
  limits, limits.py's null-space scale jumped between 0.01 and 1 from cycle to cycle, and the
  arm's self-motion lagged its command (‖ė_N‖ up to 2 rad/s): v_c exceeded σa + s·b by up to
  15 % of V (face_beside_wide_swing up to 3.6 s, main 1.096; person_walking_through up to 7.3 s,
  main 1.041 of safety_factor·v_max settled); s is now at most the joint-speed scale s_q and the
  measured part of v_c beyond the path's is charged to σ (governor, "The joint speeds").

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
from lwa4_posture_control.core.offline.metrics import speed_ratio
from lwa4_posture_control.pfl_bench.scenario import load_suite

RATE = 1000.0
CASES = {"start_within_the_zone": ("panda", "face_beside_wide_swing", "none", 0.3),
         "hand_sliding_past_the_face": ("panda", "person_walking_through", "none", 2.35),
         "pair_jumping_finger_to_hand": ("panda", "person_walking_through", "maximize_pfl_speed", 1.7),
         "self_motion_within_its_budget": ("panda", "face_beside_wide_swing", "minimize_effective_mass", 0.4),
         "rising_sigma_while_the_hand_turns": ("panda", "person_walking_through", "maximize_pfl_speed", 2.6),
         "self_motion_capped_every_cycle": ("panda", "face_beside_wide_swing", "minimize_effective_mass", 2.75),
         "approach_rate_dipping_at_zero": ("panda", "person_walking_through", "minimize_force", 3.5),
         "self_motion_lagging_its_command": ("ur5", "face_beside_wide_swing", "minimize_effective_mass", 3.6),
         "self_motion_lagging_after_the_lap": ("ur5", "person_walking_through", "minimize_effective_mass", 7.3)}
_SUITES = {}


def _suite(robot):
    """The robot's scenarios by name and its model, built once per test module."""
    if robot not in _SUITES:
        suite = {scenario.name: scenario for scenario in load_suite(robot=robot)}
        _SUITES[robot] = suite, next(iter(suite.values())).model()
    return _SUITES[robot]


def _run(scenario, objective, model):
    config = scenario.controller_config(objective, governed=True)
    session, sim = ControlSession(model, config), ArmSimulator(model, scenario.q0, dt=1.0 / RATE)
    names = ("t", "path_time", "speed_scaling", "speed_budget", "approach_speed",
             "contact_distance", "permissible_speed")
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
            log["permissible_speed"][k] = c.permissible_speed
        sim.step(step.output.tau, 1.0 / RATE)
    log["speed_ratio"] = speed_ratio(log["approach_speed"], log["permissible_speed"])  # as the suite
    return log, config


@pytest.mark.parametrize("case", CASES)
def test_the_strict_bound_holds_on_the_fast_arms(case):
    robot, name, objective, duration = CASES[case]
    suite, model = _suite(robot)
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
