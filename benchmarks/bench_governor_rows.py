#!/usr/bin/env python3
"""A/B of the governor's constraint rows (prints figures, asserts nothing): bench_core's
governed cases (``ControlSession.step``, pfl_distance 2 m so the governor acts every cycle,
1 and 15 body points, objectives minimize_force / none / maximize_pfl_speed), each run with
the rows packed in one compiled call (constraint_rows.py, the session's) and with the rows
built one by one in Python (test/core/control/governor_rows_reference.py, the code before),
interleaved in blocks of 500 cycles in one process so both see the same machine; medians and
their ratio. The two sessions' torques are compared on every cycle (they must be equal).

With ``--baseline DIR`` (a checkout of an earlier tree, e.g. ``git worktree add /tmp/base
main``) it instead times the same cases in this tree and in DIR: one child process per tree,
both alive, stepping the same states in alternating blocks of 250 cycles, so both trees see
the same machine moments; medians and their ratio.

Usage: python benchmarks/bench_governor_rows.py [--cycles N] [--baseline DIR]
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
from results import Results  # noqa: E402
from governor_rows_reference import PythonRowsSession  # noqa: E402

from lwa4_posture_control.core.control.session import ControlSession  # noqa: E402
from lwa4_posture_control.core.offline.experiment import controller_defaults  # noqa: E402
from lwa4_posture_control.core.robot.description import load_robot  # noqa: E402
from lwa4_posture_control.core.offline.warmup import warm_up  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cycles", type=int, default=5000)
    parser.add_argument("--baseline", help="another tree to compare with (see above)")
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.baseline:
        return compare_trees(Path(args.baseline).resolve(), args.cycles)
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
    results = Results("bench_governor_rows")
    for key_name, (name, (count, config)) in zip(("one_point", "points_none", "points_max_pfl"),
                                                   cases.items()):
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
        results.add(f"{key_name}.compiled_median_us", new, "µs", label=f"{name}, compiled rows, median")
        results.add(f"{key_name}.python_median_us", old, "µs", label=f"{name}, Python rows, median")
        results.add(f"{key_name}.ratio", new / old, "", label=f"{name}, compiled / Python rows (same run)")
        results.add(f"{key_name}.torques_equal", float(same), "", label=f"{name}, torques equal (1 = yes)",
                    deterministic=True)
    results.write()


def time_cases(model, states, centre, cases) -> None:
    """The child of ``compare_trees``: this tree's sessions; for each line ``<case index>
    <first state> <count>`` read from stdin it steps that case through those states and
    writes one JSON line of the cycle times [µs]."""
    sessions = []
    for count, config in cases.values():
        people = [person(count, np.random.default_rng(1), centre) for _ in range(8)]
        session, clock = ControlSession(model, config), [0]

        def step(q, qd, session=session, clock=clock, people=people):
            k = clock[0]
            clock[0] = k + 1
            session.step(q, qd, k * 1e-3, body_points=people[(k // 33) % 8] if k % 33 == 0 else None)

        _timings(step, states[:200])                 # warm: geometry built, kernels loaded
        sessions.append(step)
    print("ready", flush=True)
    for line in sys.stdin:
        case, start, count = (int(x) for x in line.split())
        print(json.dumps(_timings(sessions[case], states[start:start + count]).tolist()), flush=True)


def compare_trees(baseline: Path, cycles: int, block: int = 250) -> None:
    """This tree against ``baseline``: one child process per tree, both alive, stepping the
    same states in alternating blocks of ``block`` cycles (module docstring)."""
    trees = {"this tree": HERE.parent, "baseline": baseline}
    children = {key: subprocess.Popen([sys.executable, str(Path(__file__).resolve()), "--child",
                                       "--cycles", str(cycles)], stdin=subprocess.PIPE,
                                      stdout=subprocess.PIPE, text=True, cwd=str(tree),
                                      env={**os.environ, "PYTHONPATH": str(tree)})
                for key, tree in trees.items()}
    try:
        for child in children.values():
            if child.stdout.readline().strip() != "ready":
                raise SystemExit("a child process failed to start (its error is above)")
        names = ["governor, 1 body point", "governor, 15 points, none", "governor, 15 points, max PFL"]
        print(f"ControlSession.step medians [µs], {cycles} states in alternating blocks of {block}: "
              f"this tree / {baseline}")
        for case, name in enumerate(names):
            times = {key: [] for key in trees}
            for start in range(0, cycles, block):
                for key, child in children.items():
                    child.stdin.write(f"{case} {start} {block}\n")
                    child.stdin.flush()
                    times[key] += json.loads(child.stdout.readline())
            new, old = (float(np.median(times[key])) for key in trees)
            print(f"  {name:<30} {new:7.1f} / {old:7.1f}   ratio {new / old:5.2f}")
    finally:
        for child in children.values():
            child.stdin.close()
            child.wait(timeout=60)


if __name__ == "__main__":
    main()
