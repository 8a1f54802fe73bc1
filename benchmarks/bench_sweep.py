"""Benchmark of `lwa4 sweep` (prints figures, asserts nothing; docs/sweep.md).

All figures come from one run on the same grid, against baselines measured in that run:

1. Serial baseline: the grid's scenarios run one after another in this process
   (``run_scenario``, no Dask), mean seconds per scenario.
2. 1 worker vs 2 workers: the same grid on a LocalCluster of each size (fresh output
   directories); speedup = time(1) / time(2) (target >= 1.6 on 2 cores). Cluster start-up
   (worker processes + kernel warm-up) is reported apart.
3. Per-scenario overhead (scheduling, transfer, row writing): (sweep time on 1 worker - the
   sum of the tasks' own wall_s) / scenarios, against the mean scenario (target <= 10 % of
   a 5 s scenario).
4. A 200-scenario map on all workers: wall time and scenarios per second per worker.

    .venv/bin/python benchmarks/bench_sweep.py                 # a few minutes on 2 idle cores
    .venv/bin/python benchmarks/bench_sweep.py --quick         # smoke run, figures meaningless
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np


def grid(count: int, duration: float, objectives=("none", "minimize_force")) -> dict:
    """A scenario document of ``count`` scenarios: objectives × person positions on a line of
    x values in front of the arm (hands: a region whose v_max the runs report)."""
    positions = max(1, count // len(objectives))
    return {"duration": duration, "path_duration": 20.0, "objectives": list(objectives),
            "human": {"body_region": "hands_fingers",
                      "x": np.round(np.linspace(-1.2, -0.8, positions), 6).tolist(),
                      "y": 0.3, "z": 0.9}}


def _prime_worker() -> None:
    """Import the runner and build the arm model once, as the first scenario would."""
    from lwa4_posture_control.sweep.scenario import _model
    _model()


def timed_sweep(spec, workers: int, out: Path):
    """(start-up s, sweep s, sum of task wall_s) of one sweep on a fresh LocalCluster (start-up:
    worker processes, kernel warm-up and priming)."""
    import pyarrow.parquet as pq

    from lwa4_posture_control.sweep.engine import dask_client, run_sweep
    from lwa4_posture_control.sweep.store import ResultStore

    started = time.perf_counter()
    with dask_client(workers=workers, dashboard=False) as client:
        client.run(_prime_worker)   # each worker's first-use costs, outside the timing
        ready = time.perf_counter()
        outcome = run_sweep(spec, ResultStore(out), client)
        finished = time.perf_counter()
    table = pq.read_table(out / "results.parquet")
    if outcome.failed_total:
        print(f"  warning: {outcome.failed_total} scenarios failed: "
              f"{sorted(set(table.column('error').to_pylist()) - {''})[:3]}")
    return ready - started, finished - ready, float(np.nansum(table.column("wall_s").to_numpy()))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenarios", type=int, default=16, help="grid size for 1 vs 2 workers")
    parser.add_argument("--duration", type=float, default=5.0, help="simulated s per scenario")
    parser.add_argument("--map-scenarios", type=int, default=200)
    parser.add_argument("--map-duration", type=float, default=5.0)
    parser.add_argument("--workers", type=int, default=2, help="workers of the parallel runs")
    parser.add_argument("--quick", action="store_true", help="tiny sizes: a smoke run")
    args = parser.parse_args()
    from results import Results   # benchmarks/ is on the path of a script run as a file
    results = Results("bench_sweep")
    if args.quick:
        args.scenarios, args.duration, args.map_scenarios, args.map_duration = 4, 0.2, 8, 0.2

    from lwa4_posture_control.core.offline.warmup import warm_up
    from lwa4_posture_control.sweep.scenario import run_scenario
    from lwa4_posture_control.sweep.spec import parse_spec

    warm_up()
    spec = parse_spec(grid(args.scenarios, args.duration), "benchmark grid")
    scenarios = spec.scenarios()
    print(f"grid: {len(scenarios)} scenarios of {args.duration:g} s simulated "
          f"({', '.join(spec.objectives)}; person hands)")

    serial = []
    for settings in scenarios:
        t0 = time.perf_counter()
        run_scenario(settings)
        serial.append(time.perf_counter() - t0)
    mean = statistics.fmean(serial)
    print(f"serial, in process: {sum(serial):.2f} s, {mean:.3f} s per scenario "
          f"({args.duration / mean:.1f}x real time)")

    with tempfile.TemporaryDirectory(prefix="bench_sweep_") as tmp:
        tmp = Path(tmp)
        start1, time1, busy1 = timed_sweep(spec, 1, tmp / "one")
        start2, time2, _ = timed_sweep(spec, args.workers, tmp / "two")
        overhead = (time1 - busy1) / len(scenarios)
        print(f"1 worker: {time1:.2f} s (+{start1:.1f} s start-up); {args.workers} workers: "
              f"{time2:.2f} s (+{start2:.1f} s start-up)")
        print(f"speedup {args.workers} workers / 1: {time1 / time2:.2f}x (target >= 1.6 on 2 cores)")
        print(f"per-scenario overhead: {1e3 * overhead:.1f} ms = {100 * overhead / mean:.1f} % of a "
              f"{args.duration:g} s scenario ({mean:.3f} s wall; target <= 10 %); "
              f"task wall vs serial: {busy1 / sum(serial):.2f}x")

        map_spec = parse_spec(grid(args.map_scenarios, args.map_duration), "map grid")
        start_m, time_m, _ = timed_sweep(map_spec, args.workers, tmp / "map")
        count = len(map_spec.scenarios())
        print(f"{count}-scenario map ({args.map_duration:g} s simulated each) on {args.workers} "
              f"workers: {time_m:.1f} s (+{start_m:.1f} s start-up), "
              f"{count / time_m / args.workers:.2f} scenarios/s per worker; "
              f"estimate for N workers: {count} / (N x {count / time_m / args.workers:.2f}) s")
    if args.quick:
        print("quick run: figures not written to a results file")
        return
    results.add("serial_s_per_scenario", mean, "s", label=f"one {args.duration:g} s scenario in process, wall")
    results.add("one_worker_s", time1, "s", label=f"{len(scenarios)} scenarios on 1 worker")
    results.add("workers_s", time2, "s", label=f"{len(scenarios)} scenarios on {args.workers} workers")
    results.add("speedup", time1 / time2, "×", label=f"speed-up, {args.workers} workers / 1", target=">= 1.6")
    results.add("overhead_ms", 1e3 * overhead, "ms", label="per-scenario overhead (scheduling, row writing)")
    results.add("overhead_percent", 100 * overhead / mean, "%",
                label=f"per-scenario overhead, % of a {args.duration:g} s scenario", target="<= 10")
    results.add("map_s", time_m, "s", label=f"{count}-scenario map on {args.workers} workers")
    results.add("scenarios_per_s_per_worker", count / time_m / args.workers, "1/s",
                label=f"{args.map_duration:g} s scenarios per second per worker")
    results.write()


if __name__ == "__main__":   # the workers are spawned processes: they import this file
    main()
