"""``lwa4 validate-contact``: the predicted contact force against simulated collisions of the
whole arm in MuJoCo (docs/contact-validation.md; the ``validation`` extra: mujoco).

    lwa4 validate-contact --out DIR [--samples N] [--controller off|on] [--seed S]
                          [--stress K] [--workers N] [--scheduler ADDRESS]

Cross-checks M and m_R of MuJoCo against Pinocchio first (refuses beyond 1e-9 relative), runs
the real runs whose postures it samples, simulates N collisions (on the sweep's Dask engine
from ``DASK_FROM`` collisions on, or with --workers/--scheduler), with ``--stress K`` K more
per stress case (``validation/stress.py``), with ``--controller on`` the governed approaches
(``validation/governed.py``: the peak at the governor's v_max), and writes
``DIR/results.parquet`` (one row per collision), ``DIR/force_predicted_vs_simulated.png`` and
``DIR/summary.json`` and ``DIR/report.md`` (the targets' table, ``validation/report.py``); the
summary lines go to stdout. Simulated, not measured collisions: not
a certified safety function.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from ..errors import InvalidInput

DEFAULT_SAMPLES = 200
#: collisions from which the campaign runs on the Dask engine by default
DASK_FROM = 100
CROSS_CHECK_TOLERANCE = 1e-9
CROSS_CHECK_POSTURES = 20


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=Path, required=True, help="output directory")
    parser.add_argument("--samples", type=int, default=DEFAULT_SAMPLES,
                        help=f"number of collisions (default {DEFAULT_SAMPLES})")
    parser.add_argument("--controller", choices=("off", "on"), default="off",
                        help="off: the free arm (the ISO/TS 15066 model's); on: the posture "
                             "controller in the loop at 1 kHz, holding its path through the contact")
    parser.add_argument("--seed", type=int, default=0, help="seed of the sampling (default 0)")
    parser.add_argument("--workers", type=int, default=None,
                        help=f"local Dask workers (default: one per core from {DASK_FROM} "
                             "collisions on; 0: run here)")
    parser.add_argument("--scheduler", default=None, help="address of a running Dask scheduler")
    parser.add_argument("--stress", type=int, default=0, metavar="K",
                        help="also K collisions per stress case (sticking, free body, armature, "
                             "joint damping, welded), reported not tuned (default 0)")


def run(args) -> int:
    try:
        import mujoco  # noqa: F401  (the validation extra)
    except ImportError:
        raise InvalidInput("mujoco is not installed: pip install 'lwa4_posture_control[validation]'") from None
    if args.samples < 1:
        raise InvalidInput(f"--samples must be >= 1, got {args.samples}")
    if args.stress < 0:
        raise InvalidInput(f"--stress must be >= 0, got {args.stress}")
    if args.workers is not None and args.workers < 0:
        raise InvalidInput(f"--workers must be >= 0, got {args.workers}")
    import numpy as np
    from ..core.robot.model import ArmModel
    from ..core.safety.body_model import load_body_model
    from ..sweep.progress_bar import ProgressBar
    from ..validation.campaign import grouped, run_cases, summary_lines, write_parquet
    from ..validation.cases import real_run_postures, sample_cases
    from ..validation.figures import FIGURE_NAME, scatter_figure
    from ..validation.governed import governed_lines, governed_rows
    from ..validation.mujoco_model import cross_check
    from ..validation.report import report_text
    from ..validation.stress import stress_cases

    started = time.perf_counter()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    arm, body_model = ArmModel(), load_body_model()
    rng = np.random.default_rng(args.seed)
    check = cross_check(arm, rng.uniform(arm.limits.lower, arm.limits.upper,
                                         (CROSS_CHECK_POSTURES, arm.n)))
    print(f"M MuJoCo vs Pinocchio: {check['mass_matrix_relative']:.2e} relative, "
          f"m_R: {check['reflected_mass_relative']:.2e} ({CROSS_CHECK_POSTURES} postures)")
    if max(check.values()) > CROSS_CHECK_TOLERANCE:
        raise InvalidInput(f"MuJoCo's model of {arm.urdf_path} differs from Pinocchio's by more "
                           f"than {CROSS_CHECK_TOLERANCE:g}: the comparison would not mean anything")
    postures = real_run_postures(arm)
    cases = sample_cases(arm, body_model, postures, args.samples, args.controller, seed=args.seed)
    cases += stress_cases(cases, args.stress)
    print(f"{len(cases)} collisions from {len(postures)} postures of the real runs "
          f"({time.perf_counter() - started:.0f} s so far)")
    bar = ProgressBar(len(cases))
    use_dask = args.scheduler is not None or (args.workers or 0) > 0 or (
        args.workers is None and len(cases) >= DASK_FROM)
    if use_dask:
        from ..sweep.engine import dask_client
        with dask_client(args.scheduler, args.workers, dashboard=False) as client:
            rows = run_cases(cases, client, bar.update)
    else:
        rows = run_cases(cases, None, bar.update)
    bar.close()
    if args.controller == "on":
        rows += governed_rows(arm)
    write_parquet(rows, out / "results.parquet")
    scatter_figure(rows, out / FIGURE_NAME)
    wall = time.perf_counter() - started
    steps = sorted({row["physics_step"] for row in rows if row["status"] == "ok"})
    summary = {"controller": args.controller, "samples": args.samples, "rows": len(rows),
               "seed": args.seed, "stress_per_case": args.stress,
               "cross_check": check, "groups": grouped(rows),
               "groups_motion": grouped(rows, "ratio_motion"), "wall_s": wall,
               "physics_steps_s": steps}
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    title = (f"lwa4 validate-contact --samples {args.samples} --controller {args.controller} "
             f"--seed {args.seed} --stress {args.stress}")
    (out / "report.md").write_text(report_text(rows, check, wall, args.samples, title))
    for line in summary_lines(rows) + governed_lines(rows):
        print(line)
    print("physics step (peak converged to 0.1 %): " + ", ".join(f"{s:g} s" for s in steps))
    print(f"wrote {out / 'results.parquet'}, {out / FIGURE_NAME} in {wall:.0f} s wall. "
          "Simulated, not measured collisions: not a certified safety function.")
    return 0
