#!/usr/bin/env python3
"""Core benchmark (prints figures, asserts nothing).

1. Controller cycle time (median, p99) of ``PostureController.compute`` and, in the same run,
   the bare Pinocchio calls one cycle makes (the floor), with their ratio. The kernels are
   compiled (or loaded from numba's cache) before timing starts.
2. Contact monitor (issue 8 targets: median ≤ 60 µs with 1 body point, ≤ 150 µs with 15;
   issue 19: ≤ 150 µs with the governor on, 15 body points and maximize_pfl_speed, whose g*
   is evaluated every pfl_speed.UPDATE_PERIOD, so p99 shows the evaluating cycles):
   one ``ControlSession.step`` per cycle — the node's core call — without a person (today's
   cycle, the baseline), with 1 body point and with 15 body points, interleaved in blocks so
   all see the same machine. The person is re-sent every ``--person-every`` cycles (33: a
   30 Hz tracker at 1 kHz), as the node offers a PoseArray only when one arrives. The same
   with the speed governor acting every cycle (issue 9 target: median ≤ 80 µs, 1 body point),
   and with the governor on but the person beyond ``pfl_distance`` (0 m: σ = 1, nothing limits).
3. Offline experiment speed: simulated seconds per wall second at 1 kHz (full 20 s run), and
   the share of it spent in the simulator.

With ``--robot NAME|FILE`` (default lwa4d; config/robots/) every figure is that arm's: its
model, rest posture, default path and gains; the person's points are placed beside its rest
tip. The cycle-to-floor ratio (target ≤ 4×) is then that arm's own, measured in the same run.

Usage: python benchmarks/bench_core.py [--robot NAME|FILE] [--cycles N] [--duration S]
       [--person-every N]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from lwa4_posture_control.core.safety.contact import BodyPoints
from lwa4_posture_control.core.control.controller import PostureController
from lwa4_posture_control.core.control.session import ControlSession
from lwa4_posture_control.core.offline.experiment import controller_defaults, preset, run_experiment
from lwa4_posture_control.core.robot.description import add_robot_argument, load_robot
from lwa4_posture_control.core.robot.simulator import ArmSimulator
from lwa4_posture_control.core.offline.warmup import warm_up

sys.path.insert(0, str(Path(__file__).resolve().parent))
from results import Results  # noqa: E402


def _timings(fn, args_list):
    out = np.empty(len(args_list))
    for i, args in enumerate(args_list):
        t0 = time.perf_counter_ns()
        fn(*args)
        out[i] = time.perf_counter_ns() - t0
    return out / 1e3  # µs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_robot_argument(parser)
    parser.add_argument("--cycles", type=int, default=20000)
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--person-every", type=int, default=33,
                        help="cycles between person inputs in the contact benchmark (default 33)")
    args = parser.parse_args()
    # one results file per arm: bench_core.json is the LWA4D's (the default)
    results = Results("bench_core" if args.robot in (None, "lwa4d")
                      else f"bench_core_{Path(str(args.robot)).stem}")

    warm_up()
    robot = load_robot(args.robot)
    model = robot.build_model()
    gains = controller_defaults(robot).gains
    controller = PostureController(model, "minimize_force", gains)
    rng = np.random.default_rng(0)
    q0 = np.array(robot.q0)
    n = model.n
    states = [(q0 + rng.normal(scale=0.05, size=n), rng.normal(scale=0.1, size=n))
              for _ in range(args.cycles)]
    print(f"robot {robot.name} ({n} joints, {robot.model_file.name})")
    x_d = model.tip_position(q0)
    zero3, u = np.zeros(3), np.array([1.0, 0.0, 0.0])
    m, d, fid = model.model, model.model.createData(), model.tip_frame_id
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    def floor(q, qd):
        # exactly the calls ArmModel.state makes; g(q) alone is computed only for the
        # ``paper`` compensation, not in this ``full`` cycle
        pin.computeJointJacobiansTimeVariation(m, d, q, qd)
        pin.updateFramePlacement(m, d, fid)
        pin.getFrameJacobian(m, d, fid, lwa)
        pin.getFrameJacobianTimeVariation(m, d, fid, lwa)
        pin.crba(m, d, q)
        pin.computeMinverse(m, d, q)
        pin.nonLinearEffects(m, d, q, qd)

    def cycle(q, qd):
        controller.compute(q, qd, x_d, zero3, zero3, u, zero3)

    # interleave in blocks so both see the same machine load
    floor_t, cycle_t = [], []
    for start in range(0, args.cycles, 1000):
        block = states[start:start + 1000]
        floor_t.append(_timings(floor, block))
        cycle_t.append(_timings(cycle, block))
    floor_t, cycle_t = np.concatenate(floor_t), np.concatenate(cycle_t)
    print(f"controller cycle over {args.cycles} states")
    print(f"  PostureController.compute   median {np.median(cycle_t):7.1f} µs   p99 {np.percentile(cycle_t, 99):7.1f} µs")
    print(f"  bare Pinocchio calls (floor) median {np.median(floor_t):7.1f} µs   p99 {np.percentile(floor_t, 99):7.1f} µs")
    print(f"  ratio (median)               {np.median(cycle_t) / np.median(floor_t):7.1f} ×   (target ≤ 4×, median ≤ 100 µs)")
    results.add("cycle_median_us", np.median(cycle_t), "µs", label="PostureController.compute, median",
                target="<= 100")
    results.add("cycle_p99_us", np.percentile(cycle_t, 99), "µs", label="PostureController.compute, p99")
    results.add("floor_median_us", np.median(floor_t), "µs",
                label="bare Pinocchio calls of one cycle (floor), median")
    results.add("cycle_floor_ratio", np.median(cycle_t) / np.median(floor_t), "×",
                label="cycle / floor (medians)", target="<= 4")

    contact_benchmark(model, states, args.person_every, results, robot)

    sim = ArmSimulator(model, q0)
    tau = model.gravity_torque(q0)
    sim_t = _timings(lambda: sim.step(tau), [()] * 2000)
    cfg = preset("default", robot, duration=args.duration)
    t0 = time.perf_counter()
    run_experiment(cfg, model)
    wall = time.perf_counter() - t0
    print(f"offline experiment, 1 kHz, {args.duration:g} s simulated")
    print(f"  wall {wall:.2f} s  ->  {args.duration / wall:.1f} × real time   (target ≥ 20×)")
    print(f"  simulator step (RK4, 4 ABA calls) median {np.median(sim_t):.1f} µs per 1 ms step")
    results.add("offline_real_time_factor", args.duration / wall, "×",
                label=f"offline experiment, 1 kHz, {args.duration:g} s simulated, × real time", target=">= 20")
    results.add("simulator_step_median_us", np.median(sim_t), "µs", label="simulator step (RK4, 4 ABA), median")
    results.write()


def person(count: int, rng, centre=(-0.45, 0.45, 0.75)) -> BodyPoints:
    """``count`` body points of a person ~0.3-0.6 m beside the rest tip (hands and torso)."""
    centre = np.asarray(centre)
    points = centre + rng.uniform(-0.25, 0.25, size=(count, 3))
    regions = ["hands_fingers", "lower_arms_wrists", "chest", "face", "upper_arms_elbows"]
    return BodyPoints(points, np.full(count, 0.06), [regions[i % len(regions)] for i in range(count)])


#: case -> results key of its figures (``step_<key>_median_us``, ``…_p99_us``)
CASE_KEYS = {"no person": "no_person", "1 body point": "1_body_point",
             "15 body points": "15_body_points", "governor, 1 body point": "governed",
             "governor on, person far": "governor_person_far",
             "governor, 15 points, none": "governed_15_points_none",
             "governor, 15 points, max PFL": "governed_15_points_max_pfl"}


def contact_benchmark(model, states, person_every: int, results, robot=None) -> None:
    """``ControlSession.step`` without a person, with 1 and with 15 body points (module doc)."""
    rng = np.random.default_rng(1)
    config = controller_defaults(robot)
    # the person's centre (-0.45, 0.45, 0.75) m beside the LWA4D's rest tip: the same offset
    # from each arm's approach point (its rest tip)
    tip = np.array(robot.scene.approach_point if robot is not None else (-0.496, 0.0, 0.727))
    centre = tuple(tip + np.array([0.046, 0.45, 0.023]))
    # the speed governor acting every cycle (pfl_distance beyond the person): its worst case;
    # and on, but with the person beyond pfl_distance (0 m): the cycle while nothing limits
    governed = config.with_changes(speed_governor="iso_ts_15066", pfl_distance=2.0)
    governor_far = config.with_changes(speed_governor="iso_ts_15066", pfl_distance=0.0)
    cases = {"no person": (None, config), "1 body point": (1, config),
             "15 body points": (15, config), "governor, 1 body point": (1, governed),
             "governor on, person far": (1, governor_far),
             "governor, 15 points, none": (15, governed.with_changes(objective="none")),
             "governor, 15 points, max PFL": (15, governed.with_changes(objective="maximize_pfl_speed"))}
    sessions = {name: ControlSession(model, case_config) for name, (_, case_config) in cases.items()}
    people = {name: [person(n, rng, centre) for _ in range(8)] if n else None
              for name, (n, _) in cases.items()}
    clock = {name: 0 for name in cases}

    def stepper(name):
        session, options = sessions[name], people[name]

        def step(q, qd):
            k = clock[name]
            clock[name] = k + 1
            offer = options[(k // person_every) % len(options)] if (
                options is not None and k % person_every == 0) else None
            session.step(q, qd, k * 1e-3, body_points=offer)
        return step

    steppers = {name: stepper(name) for name in cases}
    for name in cases:                       # warm-up: geometry built, kernels loaded
        for q, qd in states[:200]:
            steppers[name](q, qd)
    times = {name: [] for name in cases}
    for start in range(0, len(states), 1000):
        block = states[start:start + 1000]
        for name in cases:
            times[name].append(_timings(steppers[name], block))
    print(f"controller cycle with the contact monitor (ControlSession.step, {len(states)} states, "
          f"person re-sent every {person_every} cycles)")
    base = None
    targets = {"1 body point": 60.0, "15 body points": 150.0, "governor, 1 body point": 80.0,
               "governor, 15 points, max PFL": 150.0}
    for name in cases:
        t = np.concatenate(times[name])
        base = np.median(t) if base is None else base
        target = f"   (target median ≤ {targets[name]:g} µs)" if name in targets else ""
        print(f"  {name:<28} median {np.median(t):7.1f} µs   p99 {np.percentile(t, 99):7.1f} µs   "
              f"{np.median(t) / base:5.2f} × the cycle without a person{target}")
        key = CASE_KEYS[name]
        results.add(f"step_{key}_median_us", np.median(t), "µs", label=f"ControlSession.step, {name}, median",
                    target=None if name not in targets else f"<= {targets[name]:g}")
        results.add(f"step_{key}_p99_us", np.percentile(t, 99), "µs", label=f"ControlSession.step, {name}, p99")


if __name__ == "__main__":
    main()
