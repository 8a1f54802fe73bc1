"""``lwa4 experiment``: the paper experiment offline (docs/design.md "Interface contract")."""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from pathlib import Path

from .. import metrics_table
from ..core.control.config import (OBJECTIVE_POINTS, load_ros_parameters,
                                   CONTROLLER_NODE)
from ..core.offline.experiment import PAPER_OBJECTIVES, controller_defaults, preset, run_objectives
from ..analysis.governor import sooner
from ..core.safety.governor import GOVERNORS
from ..core.robot.description import add_robot_argument, load_robot
from ..core.control.objectives import OBJECTIVES
from ..errors import InvalidInput
from ..output_paths import prepare_output_dir
from ..core.offline.warmup import warm_up_if_needed
from ..progress import RunsProgress

def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=Path, default=Path("out/experiment"),
                        help="output directory for <objective>/log.npz and metrics.json "
                             "(default: %(default)s)")
    add_robot_argument(parser)
    parser.add_argument("--preset", choices=("default", "paper"), default="default",
                        help="default: 1 kHz, full compensation; paper: 100 Hz, gravity-only")
    parser.add_argument("--objective", nargs="+", choices=sorted(OBJECTIVES), metavar="NAME",
                        default=list(PAPER_OBJECTIVES),
                        help=f"objectives to run (default: {' '.join(PAPER_OBJECTIVES)}; "
                             f"accepted: {', '.join(OBJECTIVES)})")
    parser.add_argument("--duration", type=float, help="simulated seconds (default 20)")
    parser.add_argument("--rate", type=float, help="control rate in Hz (default per preset)")
    parser.add_argument("--params", type=Path,
                        help="a posture_controller ros__parameters YAML overriding the defaults")
    parser.add_argument("--human", type=float, nargs=3, metavar=("X", "Y", "Z"),
                        help="a person standing at X Y Z m in the robot's base frame: u follows "
                             "them and the contact monitor logs the closest pair (docs/design.md)")
    parser.add_argument("--body-region", metavar="NAME",
                        help="the person's body region in config/body_model.yaml "
                             "(default: the controller's human_body_region, chest)")
    parser.add_argument("--objective-point", choices=OBJECTIVE_POINTS,
                        help="where the objective is evaluated: tip (the paper's, default) or "
                             "contact (the closest point of the arm to the person)")
    parser.add_argument("--governor", choices=GOVERNORS,
                        help="speed governor (power and force limiting): off (default) or "
                             "iso_ts_15066 (the path slows so the predicted approach speed stays "
                             "<= safety_factor x v_max; prints the lap-time comparison)")
    parser.add_argument("--path-duration", type=float, metavar="S",
                        help="one lap of the closed curve in s (default: the trajectory config's, 20)")


def format_table(metrics: dict, objectives) -> str:
    """The metrics table and, for a minimise/maximise pair, the comparison line."""
    lines = [metrics_table.format_table(metrics, objectives)]
    comparison = metrics.get("comparison")
    if comparison:
        lines.append("")
        lines.append("uᵀJJᵀu minimise/maximise: higher at every sample after "
                     f"{comparison['compared_after_s']:g} s: "
                     f"{'yes' if comparison['minimize_higher_at_every_sample'] else 'NO'}; "
                     f"smallest ratio {comparison['min_ratio_after']:.4f}, "
                     f"end ratio {comparison['end_ratio']:.4f}")
    return "\n".join(lines)


def format_contact(metrics: dict, objectives) -> str:
    """Per objective: the closest approach, then its ISO/TS 15066 maxima within pfl_distance
    (each at its clearance; the all-samples ones beside them); then what ``minimize_force``
    buys in clamping force against ``none`` and ``maximize_force``."""
    lines = ["contact (estimates in simulation, not a certified safety function):"]
    for name in objectives:
        m = metrics[name]
        if not m.get("contact_samples"):
            lines.append(f"  {name}: no contact evaluated")
            continue
        lines.append(f"  {name}: min distance {m['min_distance_m'] * 1e3:.1f} mm ({m['closest_link']}, "
                     f"{m['body_region']}), min v_max {m['min_permissible_speed']:.3f} m/s")
        lines.append(f"    {metrics_table.format_contact_maxima(m)}")
    clamping = metrics.get("clamping_comparison")
    if clamping:
        lines += [f"  {line}" for line in metrics_table.describe_clamping_comparison(clamping)]
    return "\n".join(lines)


def format_governor(metrics: dict, objectives) -> str:
    """Per objective: lap time, min σ, max v_c/v_max and max F against F_T within
    pfl_distance, the bound's worst margin and whether it held; then the lap-time ratio
    against ``none`` (docs/speed-governor.md)."""
    lines = ["speed governor iso_ts_15066 (estimates in simulation, not a certified safety function):"]
    for name in objectives:
        m = metrics[name]
        lap = m.get("lap_time_s", float("nan"))
        text = (f"  {name}: lap {'not completed' if lap != lap else f'{lap:.2f} s'} "
                f"(τ at the end {m.get('end_path_time_s', float('nan')):.2f} s), "
                f"min σ {m.get('min_speed_scaling', float('nan')):.3f}")
        if m.get("contact_samples_near"):
            text += (f", within pfl_distance max v_c/v_max {m['max_speed_ratio_near']:.3f} at "
                     f"{m['clearance_at_max_speed_ratio_near_m']:.3f} m, max F "
                     f"{m['max_predicted_force_near_N']:.1f} of {m['force_limit_N']:.0f} N")
        if "bound_worst_margin_m_s" in m:
            text += (f"; bound v_c ≤ sf·v_max: worst margin {m['bound_worst_margin_m_s']:+.4f} m/s "
                     f"(settled {m.get('bound_worst_margin_settled_m_s', float('nan')):+.4f}), "
                     f"person within pfl_distance {m['time_within_pfl_distance_s']:.2f} s: "
                     f"{'held' if m.get('bound_held') else 'EXCEEDED'}")
        lines.append(text)
    comparison = metrics.get("lap_comparison")
    if comparison:
        for name, c in comparison.items():
            if isinstance(c, dict):
                lines.append(f"  at the same ISO limit, {name} completes the lap "
                             f"{sooner(c['percent_sooner'])} than none (lap-time ratio "
                             f"none/{name} {c['lap_time_ratio']:.3f})")
    return "\n".join(lines)


def _with_person(config, args):
    """The contact-safety options applied to ``config`` (validated there: InvalidInput)."""
    if args.objective_point is not None:
        if args.objective_point == "contact" and args.human is None:
            raise InvalidInput("--objective-point contact needs a person (--human X Y Z)")
        config = replace(config, controller=config.controller.with_changes(
            objective_point=args.objective_point))
    if getattr(args, "governor", None) is not None:
        config = replace(config, controller=config.controller.with_changes(speed_governor=args.governor))
    if args.body_region is not None and args.human is None:
        raise InvalidInput("--body-region needs a person (--human X Y Z)")
    return replace(config, human=None if args.human is None else tuple(args.human),
                   body_region=args.body_region, path_duration=args.path_duration)


def run(args) -> int:
    overrides = {}
    if args.duration is not None:
        overrides["duration"] = args.duration
    if args.rate is not None:
        overrides["rate"] = args.rate
    robot = load_robot(args.robot)
    config = preset(args.preset, robot, **overrides)
    if args.params is not None:
        params = load_ros_parameters(args.params, CONTROLLER_NODE)
        controller = controller_defaults(robot, params)
        if args.preset == "paper":
            controller = controller.with_changes(compensation="paper")
        config = replace(config, controller=controller)
    config = _with_person(config, args)
    prepare_output_dir(args.out, "--out")   # before the runs, not after them
    warm_up_if_needed(print)                 # a first compile is announced, not silent
    model = robot.build_model()
    start = time.perf_counter()
    progress = RunsProgress(args.objective, config.duration)
    try:
        metrics = run_objectives(config, args.objective, args.out, model, progress=progress)
    finally:
        progress.finish()
    elapsed = time.perf_counter() - start
    print(f"lwa4 experiment: robot {robot.name}, preset {args.preset}, {config.rate:g} Hz, "
          f"{config.controller.compensation} compensation, {config.duration:g} s simulated per "
          f"objective, {elapsed:.1f} s wall")
    print(format_table(metrics, args.objective))
    if config.human is not None:
        print(format_contact(metrics, args.objective))
    if config.controller.speed_governor != "off":
        print(format_governor(metrics, args.objective))
    print(f"wrote {args.out / 'metrics.json'} and {', '.join(str(args.out / n / 'log.npz') for n in args.objective)}")
    return 0
