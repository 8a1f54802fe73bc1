"""``lwa4 sweep --out DIR --scenarios FILE.yaml [--scheduler ADDRESS] [--workers N]``:
a grid of offline experiments on Dask, collected into ``DIR/results.parquet`` and safety
maps (docs/sweep.md)."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from ..core.offline.warmup import warm_up_if_needed
from ..core.robot.description import DEFAULT_ROBOT, add_robot_argument, load_robot
from ..errors import InvalidInput, SweepError
from .scenario import experiment_config
from .spec import load_spec, scenario_id
from .store import ResultStore

# engine (Dask) and figures (matplotlib) are imported when a sweep runs, not whenever
# `lwa4` builds its parser: importing distributed alone takes about a second.

FIGURE_DIR = "figures"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=Path, required=True,
                        help="output directory (spec.json, scenarios/<id>.json, results.parquet, "
                             "figures/); an existing one with the same spec is resumed")
    parser.add_argument("--scenarios", type=Path, required=True,
                        help="scenario file (YAML; see config/sweep_example.yaml)")
    add_robot_argument(parser, default=None, help_tail="; replaces the scenario file's robot")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="an existing Dask scheduler, e.g. tcp://127.0.0.1:8786 "
                             "(default: a local cluster on 127.0.0.1)")
    parser.add_argument("--workers", type=int,
                        help="local worker processes, one thread each (default: one per core); "
                             "ignored with --scheduler")
    parser.add_argument("--connect-timeout", type=float,
                        help="seconds to wait for --scheduler (default: 10)")
    parser.add_argument("--no-dashboard", action="store_true",
                        help="do not start the local cluster's dashboard")
    parser.add_argument("--no-figures", action="store_true", help="write no figures")


def run(args) -> int:
    spec = load_spec(args.scenarios, args.robot)
    scenarios = spec.scenarios()
    for settings in scenarios:   # a setting the core refuses: one line, before any work
        try:
            experiment_config(settings)
        except InvalidInput as exc:
            raise InvalidInput(f"{args.scenarios}: scenario {settings['objective']} at "
                               f"({settings['human_x']:g}, {settings['human_y']:g}, "
                               f"{settings['human_z']:g}) m: {exc}") from None
    if args.workers is not None and args.workers < 1:
        raise SweepError(f"--workers must be >= 1, got {args.workers}")
    store = ResultStore(args.out)
    store.claim(spec.canonical())         # a different spec is refused before a cluster starts
    if args.scheduler and args.workers is not None:
        print("lwa4 sweep: note: --workers is ignored with --scheduler")
    from .engine import run_sweep
    started = time.perf_counter()
    if {scenario_id(settings) for settings in scenarios} <= store.finished_ids():
        print(f"lwa4 sweep: all {len(scenarios)} scenarios have rows in {store.scenario_dir}; "
              "nothing to run, no cluster started")
        outcome = run_sweep(spec, store, client=None)
    else:
        outcome = _run_on_cluster(args, spec, store)
        if outcome is None:
            return 130
    elapsed = time.perf_counter() - started
    print(f"lwa4 sweep: {outcome.ran} run now, {outcome.skipped} done before, "
          f"{outcome.failed_total} failed of {outcome.total}, {elapsed:.1f} s wall; "
          f"wrote {store.results_path}")
    if not args.no_figures:
        import pyarrow.parquet as pq

        from . import figures
        table = pq.read_table(store.results_path)
        base_frame = load_robot(spec.shared.get("robot", DEFAULT_ROBOT), check=False).base_frame
        paths = figures.make_figures(table, spec.objectives, store.root / FIGURE_DIR, base_frame)
        print(f"lwa4 sweep: figures in {store.root / FIGURE_DIR}: "
              f"{', '.join(p.name for p in paths)}")
        for objective in spec.objectives[1:]:
            print("lwa4 sweep: " + figures.summary_line(table, spec.objectives[0], objective))
            print("lwa4 sweep: " + figures.lap_time_line(table, spec.objectives[0], objective))
        if spec.shared.get("governor") != "off":
            for objective in spec.objectives:
                print("lwa4 sweep: " + figures.bound_line(table, objective))
    return 0


def _run_on_cluster(args, spec, store):
    """``run_sweep`` on the local or the given cluster; None after Ctrl-C (rows kept)."""
    from .engine import CONNECT_TIMEOUT_S, dashboard_link, dask_client, run_sweep
    scenarios = spec.scenarios()
    where = args.scheduler or "a local cluster on 127.0.0.1"
    if args.scheduler is None:   # compile once here, announced; the local workers then load
        warm_up_if_needed(lambda notice: print(f"lwa4 sweep: {notice}", flush=True))
    print(f"lwa4 sweep: {len(scenarios)} scenarios; connecting to {where} (each worker loads "
          "the compiled kernels first)", flush=True)
    timeout = CONNECT_TIMEOUT_S if args.connect_timeout is None else args.connect_timeout
    with dask_client(args.scheduler, args.workers, dashboard=not args.no_dashboard,
                     connect_timeout=timeout) as client:
        workers = len(client.scheduler_info().get("workers", {}))
        print(f"lwa4 sweep: {len(scenarios)} scenarios on {where} with {workers} "
              f"worker{'s' if workers != 1 else ''}", flush=True)
        if workers == 0:
            print("lwa4 sweep: note: the scheduler has no workers yet; the scenarios wait for "
                  "them (start `dask worker ADDRESS`)", flush=True)
        link = dashboard_link(client) if args.scheduler or not args.no_dashboard else None
        if link:
            print(f"lwa4 sweep: dashboard {link}")
        try:
            return run_sweep(spec, store, client, progress_stream=sys.stderr)
        except KeyboardInterrupt:
            kept = len(store.finished_ids())
            print(f"lwa4 sweep: interrupted; {kept} finished scenarios kept in "
                  f"{store.scenario_dir}; rerun the same command to resume", file=sys.stderr)
            return None
