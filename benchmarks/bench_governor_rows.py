#!/usr/bin/env python3
"""A/B of the governor's constraint rows (prints figures, asserts nothing): bench_core's
governed cases (``ControlSession.step``, pfl_distance 2 m so the governor acts every cycle,
1 and 15 body points, objectives minimize_force / none / maximize_pfl_speed), each run with
the rows packed in one compiled call (constraint_rows.py, the session's) and with the rows
built one by one in Python (test/core/control/governor_rows_reference.py, the code before),
interleaved in blocks of 500 cycles in one process so both see the same machine; medians and
their ratio. The two sessions' torques are compared on every cycle (they must be equal).

With ``--baseline DIR`` (a checkout of an earlier tree, e.g. ``git worktree add /tmp/base
main``) it instead times the same cases in this tree and in DIR, in child processes that
alternate, ``--rounds`` rounds, so both trees see the same machine moments; it prints the
median over rounds of each tree's median and the ratio.

Usage: python benchmarks/bench_governor_rows.py [--cycles N] [--baseline DIR [--rounds R]]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent / "test" / "core" / "control"))
from bench_core import _timings, person  # noqa: E402
from governor_rows_reference import PythonRowsSession  # noqa: E402

from lwa4_posture_control.core.control.session import ControlSession  # noqa: E402
from lwa4_posture_control.core.offline.experiment import controller_defaults  # noqa: E402
from lwa4_posture_control.core.robot.description import load_robot  # noqa: E402
from lwa4_posture_control.core.offline.warmup import warm_up  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cycles", type=int, default=5000)
    parser.add_argument("--baseline", help="another tree to compare with (see above)")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.baseline:
        return compare_trees(Path(args.baseline).resolve(), args.cycles, args.rounds)
    warm_up()
    robot = load_robot(None)
    model = robot.build_model()
    rng = np.random.default_rng(0)
    q0, n = np.array(robot.q0), model.n
    states = [(q0 + rng.normal(scale=0.05, size=n), rng.normal(scale=0.1, size=n))
              for _ in range(args.cycles)]
    tip = np.array(robot.scene.approach_point)
    centre = tuple(tip + np.array([0.046, 0.45, 0.023]))       # bench_core's person
    governed = controller_defaults(robot).with_changes(speed_governor="iso_ts_15066", pfl_distance=2.0)
    cases = {"governor, 1 body point": (1, governed),
             "governor, 15 points, none": (15, governed.with_changes(objective="none")),
             "governor, 15 points, max PFL": (15, governed.with_changes(objective="maximize_pfl_speed"))}
    if args.child:
        return time_cases(model, states, centre, cases)
    print(f"ControlSession.step, {args.cycles} states, medians [µs]: compiled rows / Python rows")
    for name, (count, config) in cases.items():
        people = [person(count, np.random.default_rng(1), centre) for _ in range(8)]
        sessions = {"compiled": ControlSession(model, config), "python": PythonRowsSession(model, config)}
        torques = {key: [] for key in sessions}

        def stepper(key):
            session, clock = sessions[key], [0]

            def step(q, qd):
                k = clock[0]
                clock[0] = k + 1
                offer = people[(k // 33) % 8] if k % 33 == 0 else None
                torques[key].append(session.step(q, qd, k * 1e-3, body_points=offer).output.tau)
            return step

        steppers = {key: stepper(key) for key in sessions}
        times = {key: [] for key in sessions}
        for start in range(0, len(states), 500):
            for key in sessions:
                times[key].append(_timings(steppers[key], states[start:start + 500]))
        same = all(np.array_equal(a, b) for a, b in zip(torques["compiled"], torques["python"]))
        new, old = (np.median(np.concatenate(times[key])) for key in ("compiled", "python"))
        print(f"  {name:<30} {new:7.1f} / {old:7.1f}   ratio {new / old:5.2f}   "
              f"torques equal: {same}")


def time_cases(model, states, centre, cases) -> None:
    """The child of ``compare_trees``: this tree's ControlSession, one JSON line of medians."""
    medians = {}
    for name, (count, config) in cases.items():
        people = [person(count, np.random.default_rng(1), centre) for _ in range(8)]
        session, clock = ControlSession(model, config), [0]

        def step(q, qd):
            k = clock[0]
            clock[0] = k + 1
            session.step(q, qd, k * 1e-3, body_points=people[(k // 33) % 8] if k % 33 == 0 else None)

        _timings(step, states[:200])
        medians[name] = float(np.median(_timings(step, states)))
    print(json.dumps(medians))


def compare_trees(baseline: Path, cycles: int, rounds: int) -> None:
    """This tree against ``baseline``, alternating child processes (module docstring)."""
    trees = {"this tree": HERE.parent, "baseline": baseline}
    results = {key: [] for key in trees}
    for _ in range(rounds):
        for key, tree in trees.items():
            done = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--child",
                                   "--cycles", str(cycles)], capture_output=True, text=True,
                                  env={**os.environ, "PYTHONPATH": str(tree)},
                                  cwd=str(tree), check=True, timeout=1200)
            results[key].append(json.loads(done.stdout.splitlines()[-1]))
    print(f"ControlSession.step medians [µs], median of {rounds} alternating rounds of {cycles} "
          f"cycles: this tree / {baseline}")
    for name in results["this tree"][0]:
        new, old = (float(np.median([r[name] for r in results[key]])) for key in trees)
        print(f"  {name:<30} {new:7.1f} / {old:7.1f}   ratio {new / old:5.2f}")


if __name__ == "__main__":
    main()
