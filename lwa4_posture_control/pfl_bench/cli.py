"""``lwa4 pfl-bench --out DIR [--robot NAME|FILE] [--workers N] [--scheduler ADDRESS]``: the
power-and-force-limiting benchmark suite of an arm (config/pfl_bench/[<robot>/]) on Dask, its table printed and written to
``DIR/results.md`` and ``DIR/results.json`` (docs/posture-suite.md). Not a certified safety
function: estimates in simulation."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from ..core.control.objectives import OBJECTIVES
from ..core.robot.description import add_robot_argument
from ..core.offline.warmup import warm_up_if_needed
from ..errors import InvalidInput, SweepError
from ..output_paths import prepare_output_dir
from .oracle import PATH_SAMPLES, POSTURE_SAMPLES
from .scenario import load_suite
from .suite import OBJECTIVES as SUITE_OBJECTIVES


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=Path, required=True,
                        help="output directory (results.md, results.json)")
    parser.add_argument("--scenarios", type=Path, nargs="+",
                        help="scenario files or directories (default: the robot's packaged suite, "
                             "config/pfl_bench/ for lwa4d, config/pfl_bench/<robot>/ for the others)")
    add_robot_argument(parser, default=None,
                       help_tail="; every scenario must be placed for it (its robot key)")
    parser.add_argument("--objectives", nargs="+", default=list(SUITE_OBJECTIVES),
                        help=f"objectives to run, none first (default: {' '.join(SUITE_OBJECTIVES)})")
    parser.add_argument("--path-samples", type=int, default=PATH_SAMPLES,
                        help=f"oracle: path times per lap (default {PATH_SAMPLES})")
    parser.add_argument("--posture-samples", type=int, default=POSTURE_SAMPLES,
                        help=f"oracle: IK seeds per path time (default {POSTURE_SAMPLES})")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="an existing Dask scheduler, e.g. tcp://127.0.0.1:8786 "
                             "(default: a local cluster on 127.0.0.1)")
    parser.add_argument("--table-only", action="store_true",
                        help="run nothing: rewrite DIR/results.md from DIR/results.json")
    parser.add_argument("--workers", type=int,
                        help="local worker processes (default: one per core); ignored with --scheduler")


def run(args) -> int:
    if args.table_only:
        from .suite import RESULTS_JSON, rerender
        if not (args.out / RESULTS_JSON).is_file():
            raise InvalidInput(f"--out {args.out}: no {RESULTS_JSON} to render (run the suite first)")
        print(rerender(args.out), end="")
        return 0
    scenarios = load_suite(args.scenarios, args.robot)
    unknown = [o for o in args.objectives if o not in OBJECTIVES]
    if unknown:
        raise InvalidInput(f"--objectives: unknown objective {unknown[0]!r}; accepted: {', '.join(OBJECTIVES)}")
    # none is the reference of every comparison: always run, first
    objectives = ["none"] + [o for o in dict.fromkeys(args.objectives) if o != "none"]
    for name, value in (("--path-samples", args.path_samples), ("--posture-samples", args.posture_samples)):
        if value < 1:
            raise InvalidInput(f"{name} must be >= 1, got {value}")
    if args.workers is not None and args.workers < 1:
        raise SweepError(f"--workers must be >= 1, got {args.workers}")
    out = prepare_output_dir(args.out, "--out")
    from ..sweep.engine import dask_client
    from .suite import execute, provenance, suite_tasks, summarise, write_results
    tasks = suite_tasks(scenarios, objectives, args.path_samples, args.posture_samples)
    if args.scheduler is None:
        warm_up_if_needed(lambda notice: print(f"lwa4 pfl-bench: {notice}", flush=True))
    where = args.scheduler or "a local cluster on 127.0.0.1"
    print(f"lwa4 pfl-bench: robot {scenarios[0].robot}, {len(scenarios)} scenarios, {len(tasks)} tasks "
          f"on {where}", flush=True)
    started = time.perf_counter()

    def progress(done, total):
        print(f"\rlwa4 pfl-bench: {done}/{total} tasks", end="" if done < total else "\n",
              file=sys.stderr, flush=True)

    meta = provenance()                  # the commit whose code runs, taken before it runs
    meta["robot"] = scenarios[0].robot
    with dask_client(args.scheduler, args.workers, dashboard=False) as client:
        meta["workers"] = args.scheduler or str(len(client.scheduler_info().get("workers", {})))
        results = execute(tasks, client, progress)
    report = summarise(scenarios, results, objectives)
    text = write_results(out, report, results, meta, objectives)
    print(text, end="")
    print(f"lwa4 pfl-bench: {time.perf_counter() - started:.0f} s wall; wrote {out / 'results.md'} "
          f"and {out / 'results.json'}")
    return 0
