"""``lwa4 demo``: the ROS 2 system as separate processes, recorded and analysed.

Where ``ros2 launch`` is unavailable (the PyPI install), this starts the same console scripts
as ``launch/demo.launch.py`` does: for each objective, ``recorder`` (if installed),
``human_publisher``, ``posture_controller`` and ``sim_arm`` (with ``duration``), each in its own
process group, with ``--ros-args --params-file <package config> -p ...`` overrides (``--set
NODE.PARAM=VALUE`` adds your own; the demo's settings — recorder output, objective, sim_arm
mode, duration and wait_for_subscribers, the controller's start gate (wait_for_command_subscribers,
wait_for_diagnostics_subscribers), human_publisher use_sim_time and wait_for_subscribers —
take precedence). sim_arm starts only once the controller (and the recorder) logged the
person's first message: human_publisher holds its t = 0 sample until they subscribed, so the
first cycle has the person (bounded by ``STARTUP_GRACE_S``, else a warning). It waits
until ``sim_arm`` has simulated ``--duration`` seconds, stops the others (SIGINT to each group,
SIGKILL after a timeout), then analyses the bags (``lwa4 analyze``) into ``--out``.

Isolation: the processes run on a private ROS_DOMAIN_ID (reserved, ``ros_domain.py``) on
localhost, unless ROS_DOMAIN_ID is set in the environment. Each node's output goes to
``<out>/<objective>/logs/<node>.log``. A node that fails to start is named, with the last
lines of its log, and nothing is left running (also on Ctrl-C).

``--live`` runs one objective in realtime with the Foxglove live view instead, until Ctrl-C or
``--duration`` (``app/live.py``).
"""

from __future__ import annotations

import argparse
import signal
import sys
import time
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path

from .. import resources
from ..core.robot.description import DEFAULT_ROBOT, add_robot_argument, load_robot
from ..nodes import scheduling
from ..core.offline.warmup import warm_up_if_needed
from ..output_paths import prepare_output_dir
from ..progress import ProgressFollower, RunsProgress
from .robot_parameters import parameter_files
from .processes import (DEFAULT_OBJECTIVES, NODES, DemoError, Group, environment, find_executable,
                        have_module, parse_overrides, terminate)
from ..interface import (CLOCK_TOPIC, COMMANDS_TOPIC, CONTACT_TOPIC, DIAGNOSTICS_TOPIC, FORCE_DIRECTION_TOPIC, HUMAN_BODY_POINTS_TOPIC, HUMAN_POSITION_TOPIC, JOINT_STATES_TOPIC, MARKERS_TOPIC, TIP_POSITION_DESIRED_TOPIC, TIP_POSITION_TOPIC)

CONTROLLER_TOPICS = (COMMANDS_TOPIC, TIP_POSITION_TOPIC,
                     TIP_POSITION_DESIRED_TOPIC,
                     FORCE_DIRECTION_TOPIC, DIAGNOSTICS_TOPIC,
                     MARKERS_TOPIC, CONTACT_TOPIC)
RECORDER_SAW_PUBLISHER = "publisher seen on {}\n"   # the recorder's line (nodes/recorder.py)
STARTUP_GRACE_S = 60.0           # sim_arm must report simulated progress within this
PROGRESS_PERIOD_S = 0.25        # wall s between sim_arm's progress lines (the progress line)
LOCKSTEP_COMMAND_TIMEOUT_S = 2.0  # wall time; a loaded 2-core machine must not brake a run
# One message per simulated step: sim_arm's always; in lockstep the controller's too (in
# realtime it answers the newest state only, so it may publish fewer); its auxiliary topics
# are thinned to auxiliary_rate (interface.AUXILIARY_TOPICS).
SIM_STEP_TOPICS = (JOINT_STATES_TOPIC, CLOCK_TOPIC)
CONTROLLER_STEP_TOPICS = (COMMANDS_TOPIC, DIAGNOSTICS_TOPIC)
BAG_COMPLETE_TIMEOUT_S = 30.0    # after sim_arm's exit: the recorder catching up (see below)


#: --governor-scenario: the objectives compared, the face's position [m] (as in docs/speed-governor.md's
#: offline command) and the controller's scenario parameters (on top of its package config)
GOVERNOR_OBJECTIVES = ("none", "minimize_force", "minimize_effective_mass")
GOVERNOR_FACE = (-0.45, -0.35, 0.73)
GOVERNOR_PARAMS = "pfl_scenario.yaml"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=Path, default=None,
                        help="output directory (default out/demo-<timestamp>)")
    parser.add_argument("--duration", type=float, default=None,
                        help="simulated seconds per run (default 20; with --live: until Ctrl-C)")
    parser.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep",
                        help="sim_arm mode (default lockstep: reproducible, as fast as possible)")
    parser.add_argument("--objective", nargs="+", default=list(DEFAULT_OBJECTIVES),
                        metavar="NAME", help="one run per objective (default: minimize_force "
                                             "maximize_force)")
    parser.add_argument("--no-human", action="store_true",
                        help="do not start human_publisher (u = default_direction)")
    parser.add_argument("--timeout", type=float, default=None,
                        help="wall-clock limit per run [s] (default: generous, from --duration)")
    parser.add_argument("--no-analysis", action="store_true",
                        help="record the bags but do not run lwa4 analyze on them")
    add_robot_argument(parser, help_tail="; its joints, rest posture, scene and gains reach the "
                       "nodes as a parameter file in --out")
    parser.add_argument("--set", action="append", default=[], metavar="NODE.PARAM=VALUE",
                        dest="overrides",
                        help="override one node parameter (repeatable), e.g. "
                             "human_publisher.period=10.0 or posture_controller.kp=500.0; VALUE "
                             "is YAML as in -p NAME:=VALUE; the node validates it")
    parser.add_argument("--live", action="store_true",
                        help="realtime with the Foxglove live view (foxglove_server): prints the "
                             "address and the layout, runs until Ctrl-C or --duration; no bag")
    parser.add_argument("--governor-scenario", action="store_true",
                        help="power and force limiting (docs/speed-governor.md): the speed governor on "
                             "config/pfl_scenario.yaml's wide 10 s lap past a face standing at "
                             f"{' '.join(map(str, GOVERNOR_FACE))} m; objectives default to "
                             f"{' '.join(GOVERNOR_OBJECTIVES)}; the summary gives the lap times")
    parser.add_argument("--port", type=int, default=8765,
                        help="--live: the live view's WebSocket port on 127.0.0.1 (default 8765)")


@dataclass
class RunResult:
    objective: str
    wall_s: float
    exit_codes: dict = field(default_factory=dict)
    sim_summary: str = ""
    bag: Path | None = None


def wait_for_log_lines(group: Group, node: str, topics, timeout: float, line: str, what: str,
                       consequence: str) -> None:
    """Wait until ``node`` logs ``line`` (``{}``: the topic) for each of ``topics``. Bounded: a
    node that exits meanwhile is reported by the caller's loop, a slow one by a warning
    ``the <node> has not <what> <topics> after <timeout> s; <consequence>``."""
    process = next(p for p in group.processes if p.name == node)
    deadline = time.monotonic() + timeout
    missing = list(topics)
    while missing and time.monotonic() < deadline:
        if any(p.popen.poll() is not None for p in group.processes):
            return
        text = process.log.read_text(errors="replace")
        missing = [t for t in missing if line.format(t) not in text]
        if missing:
            time.sleep(0.05)
    if missing:
        print(f"lwa4 demo: warning: the {node} has not {what} {', '.join(missing)} after "
              f"{timeout:g} s; {consequence}", file=sys.stderr)


def sim_rate(group: "Group") -> float:
    """sim_arm's state rate [Hz] in this run: a ``--set sim_arm.rate=`` override, else the
    default of its schema (config/sim_arm.yaml holds the same)."""
    override = group.user_overrides.get("sim_arm", {}).get("rate")
    if override is not None:
        return float(override)
    from ..parameters import node_schema
    return node_schema("sim_arm")["rate"].default


def wait_for_complete_bag(bag: Path, expected: dict, timeout: float) -> None:
    """Before stopping the nodes: wait until the recorder's counts (``recorder_counts.json``,
    rewritten at each flush) reach ``expected`` {topic: messages}. On a loaded machine the
    recorder lags, and DDS delivers what it dropped on the way only by resending, which needs
    the publisher alive (until its next heartbeat: 0.1 s with nodes/dds_profile.py): stopping the nodes at once lost
    the last ~0.3 s of several topics. Bounded; a shortfall is a warning."""
    from ..nodes.recorder import received_counts
    deadline = time.monotonic() + timeout
    missing = dict(expected)
    while missing and time.monotonic() < deadline:
        received = received_counts(bag)
        missing = {t: n for t, n in expected.items() if received.get(t, 0) < n}
        if missing:
            time.sleep(0.1)
    if missing:
        print(f"lwa4 demo: warning: after {timeout:g} s the recorder still lacks messages of "
              f"{', '.join(missing)}; the bag may miss the end of the run", file=sys.stderr)


def pinned(cpus) -> dict:
    """The ``cpu_affinity`` parameter for ``cpus`` (nothing when unpinned)."""
    return {"cpu_affinity": list(cpus)} if cpus else {}


def run_once(objective: str, args, env: dict, out: Path, record: bool,
             progress=None) -> RunResult:
    """One run; ``progress(objective, simulated_s)`` is fed from sim_arm's progress lines."""
    run_dir = out / objective
    log_dir = run_dir / "logs"
    log_dir.mkdir(parents=True, exist_ok=True)
    bag = run_dir / "bag"
    if bag.exists():
        raise DemoError(f"{bag} exists already; choose another --out")
    group = Group(env, log_dir, parse_overrides(getattr(args, "overrides", [])))
    robot_files = tuple(getattr(args, "robot_parameter_files", ()))
    result = RunResult(objective, 0.0, bag=bag if record else None)
    started = time.monotonic()
    lockstep = args.mode == "lockstep"
    try:
        readers = 1
        if record:
            group.start("recorder", {**(scheduling.LOCKSTEP_PARAMETERS if lockstep else {}),
                                     **group.user_overrides.get("recorder", {}),
                                     "output": str(bag)})
            readers += 1
        governed = getattr(args, "governor_scenario", False)
        if not args.no_human:
            # the person walks on simulated time, so lockstep runs are reproducible
            person = {"use_sim_time": True}
            if governed:   # the face of config/pfl_scenario.yaml, one point
                person.update(mode="fixed", position=list(GOVERNOR_FACE), body_points=False)
            # its t = 0 sample, held until the controller and the recorder subscribed: they
            # have the person before sim_arm's state 0 (human_publisher's start sample)
            person["wait_for_subscribers"] = 1 + int(record)
            group.start("human_publisher", person, robot_files)
        # the controller subscribes /joint_states only once sim_arm (and the recorder) read
        # its commands and the recorder its diagnostics, so the bag misses none of them
        # realtime: the nodes' own realtime_priority (SCHED_FIFO 50 for the loops, 20 for the
        # recorder: nodes/scheduling.py, config/<node>.yaml), as ros2 run / ros2 launch start
        # them; lockstep has no deadline to keep: normal scheduling (0), unless --set says else
        loop = scheduling.LOCKSTEP_PARAMETERS if lockstep else {}
        # lockstep: each loop on a CPU of its own (cpu_affinity, nodes/scheduling.py), unless
        # --set gives another; the two alternate, so each finds its caches warm
        sim_cpus, controller_cpus = scheduling.loop_cpus() if lockstep else ((), ())
        group.start("posture_controller", {**loop, **pinned(controller_cpus),
                                           **group.user_overrides.get("posture_controller", {}),
                                           "objective": objective,
                                           "wait_for_command_subscribers": 1 + int(record),
                                           "wait_for_diagnostics_subscribers": int(record)},
                    robot_files + ((resources.config_path(GOVERNOR_PARAMS),) if governed else ()))
        person_topics = (() if args.no_human else
                         (HUMAN_POSITION_TOPIC,) if governed else (HUMAN_POSITION_TOPIC, HUMAN_BODY_POINTS_TOPIC))
        if record:
            # sim_arm waits for the recorder's /joint_states subscription only; the topics of
            # the nodes started before it must be subscribed too, or their start is not recorded
            wait_for_log_lines(group, "recorder", CONTROLLER_TOPICS + person_topics,
                               STARTUP_GRACE_S, "recording {} ", "subscribed to",
                               "the bag may miss the start of these topics")
            # the controller's gate counts the recorder's subscriptions its writers matched;
            # the recorder's readers match those writers only once its own discovery saw them
            # (0.7 s later in a loaded run): what is sent before, a volatile reader never gets
            wait_for_log_lines(group, "recorder", CONTROLLER_TOPICS, STARTUP_GRACE_S,
                               RECORDER_SAW_PUBLISHER, "seen the publishers of",
                               "the bag may miss the start of these topics")
        # the person's start sample must have arrived before state 0, or the first cycles
        # lack the person: the controller matched human_publisher ~0.4 s (simulated) after
        # the recorder under load, and a clean-clone run's recorder never saw it in 2 s
        wait_for_log_lines(group, "posture_controller", person_topics, STARTUP_GRACE_S,
                           "first message on {} ", "received",
                           "u may be default_direction and the contact monitor off at the start")
        if record:
            wait_for_log_lines(group, "recorder", person_topics, STARTUP_GRACE_S,
                               "first message on {}", "received",
                               "the bag may miss the person's start")
        # /clock readers: the recorder and the person walking on simulated time
        clock_readers = int(record) + int(not args.no_human)
        sim_overrides = {**loop, **pinned(sim_cpus), **group.user_overrides.get("sim_arm", {}),
                         "mode": args.mode, "duration": float(args.duration),
                         "wait_for_subscribers": readers,
                         "wait_for_clock_subscribers": clock_readers,
                         "progress_period": PROGRESS_PERIOD_S}
        if lockstep:
            sim_overrides["command_timeout"] = LOCKSTEP_COMMAND_TIMEOUT_S
        sim = group.start("sim_arm", sim_overrides, robot_files)
        follower = ProgressFollower(sim.log)
        limit = args.timeout or (STARTUP_GRACE_S + args.duration * (30.0 if lockstep else 1.5))
        while True:
            code = sim.popen.poll()
            for process in group.processes:
                if process is not sim and process.popen.poll() is not None:
                    raise DemoError(f"{process.name} exited early (code {process.popen.returncode}) "
                                    f"in the {objective} run; its log {process.log}:\n{process.tail()}")
            if code is not None:
                if code != 0:
                    raise DemoError(f"sim_arm failed (exit code {code}) in the {objective} run; "
                                    f"its log {sim.log}:\n{sim.tail()}")
                if record:
                    steps = round(args.duration * sim_rate(group))
                    step_topics = SIM_STEP_TOPICS + (CONTROLLER_STEP_TOPICS if lockstep else ())
                    wait_for_complete_bag(bag, dict.fromkeys(step_topics, steps),
                                          BAG_COMPLETE_TIMEOUT_S)
                break
            if time.monotonic() - started > limit:
                raise DemoError(f"the {objective} run did not finish within {limit:.0f} s; "
                                f"sim_arm log {sim.log}:\n{sim.tail()}")
            simulated = follower.poll() if progress is not None else None
            if simulated is not None:
                progress(objective, simulated)
            time.sleep(0.05)
    finally:
        group.stop()
    result.wall_s = time.monotonic() - started
    result.exit_codes = {p.name: p.popen.returncode for p in group.processes}
    for line in sim.log.read_text(errors="replace").splitlines():
        if "summary:" in line:
            result.sim_summary = line.split("summary:", 1)[1].strip()
    for process in group.processes:
        if process.name == "recorder" and process.popen.returncode not in (0, -signal.SIGINT):
            raise DemoError(f"recorder exited with code {process.popen.returncode}; its log "
                            f"{process.log}:\n{process.tail()}")
    return result


def run_analysis(bags: list[Path], out: Path, params: Path | None = None) -> int | None:
    """``lwa4 analyze`` over the bags into ``out`` (None if the analysis is not installed);
    ``params``: the controller's extra parameter file (``lwa4 analyze --params``)."""
    if not have_module("lwa4_posture_control.analysis.cli"):
        return None
    from ..analysis import cli as analysis_cli
    parser = argparse.ArgumentParser(prog="lwa4 analyze")
    analysis_cli.add_arguments(parser)
    args = parser.parse_args([*map(str, bags), "--out", str(out)]
                             + ([] if params is None else ["--params", str(params)]))
    return int(analysis_cli.run(args) or 0)


def run(args) -> int:
    robot = load_robot(getattr(args, "robot", None) or DEFAULT_ROBOT)
    if getattr(args, "governor_scenario", False) and robot.argument != DEFAULT_ROBOT:
        raise DemoError(f"--governor-scenario is the LWA4D's scenario (config/pfl_scenario.yaml); "
                        f"for {robot.name}, run lwa4 experiment --robot {robot.name} --governor "
                        "iso_ts_15066 (docs/robots.md)")
    args.robot_description = robot
    if getattr(args, "live", False):
        from .live import run_live
        return run_live(args)
    if args.duration is None:
        args.duration = 20.0
    if not (args.duration > 0):
        raise DemoError(f"--duration must be > 0 s, got {args.duration}")
    parse_overrides(getattr(args, "overrides", []))   # malformed --set: fail before starting
    governed = getattr(args, "governor_scenario", False)
    if governed and list(args.objective) == list(DEFAULT_OBJECTIVES):
        args.objective = list(GOVERNOR_OBJECTIVES)
    out = prepare_output_dir(args.out or Path("out") / f"demo-{datetime.now():%Y%m%d-%H%M%S}",
                             "--out")
    args.robot_parameter_files = parameter_files(robot, out)
    for name in NODES:
        if name != "recorder":
            find_executable(name)
    record = have_module("lwa4_posture_control.nodes.recorder")
    env = environment()
    previous = signal.signal(signal.SIGTERM, terminate)
    try:
        print(f"lwa4 demo: robot {robot.name}, {args.mode}, {args.duration:g} s simulated per run, "
              "objectives "
              f"{', '.join(args.objective)}; ROS_DOMAIN_ID {env['ROS_DOMAIN_ID']}; output {out}",
              flush=True)
        warm_up_if_needed(print)   # compile once here, announced; the nodes then load
        results = []
        progress = RunsProgress(args.objective, args.duration)
        for index, objective in enumerate(args.objective, 1):
            print(f"run {index}/{len(args.objective)} {objective} …", flush=True)
            try:
                result = run_once(objective, args, env, out, record, progress)
            finally:
                progress.finish()
            results.append(result)
            print(f"  {objective}: done in {result.wall_s:.1f} s wall; sim_arm: {result.sim_summary}",
                  flush=True)
        analyse = record and not getattr(args, "no_analysis", False)
        params = resources.config_path(GOVERNOR_PARAMS) if governed else None
        analysis = run_analysis([r.bag for r in results], out, params) if analyse else None
    finally:
        signal.signal(signal.SIGTERM, previous)
    print_summary(results, out, record, analysis, getattr(args, "no_analysis", False))
    return 0 if analysis in (None, 0) else int(analysis)


def _analysis_metrics(metrics_file: Path) -> dict:
    """The analysis' ``metrics.json`` ({} if missing or unreadable)."""
    import json
    try:
        return json.loads(metrics_file.read_text())
    except (OSError, ValueError):
        return {}


def contact_summary(metrics_file: Path, runs) -> list[str]:
    """Per run, the contact safety recomputed by the analysis (``metrics.json``'s "contact"):
    min distance, min v_max and the body region of the closest approach; the ISO maxima
    within pfl_distance at their clearance, the all-samples ones beside them; then what
    ``minimize_force`` buys in clamping force (``"clamping_comparison"``)."""
    from ..metrics_table import describe_clamping_comparison, format_contact_maxima
    metrics = _analysis_metrics(metrics_file)
    lines = []
    for run in runs:
        contact = (metrics.get(run) or {}).get("contact") or {}
        if contact.get("min_distance_m") is None:
            continue
        lines.append(f"  contact {run}: min distance {contact['min_distance_m']:.3f} m "
                     f"({contact.get('closest_region')}, {contact.get('closest_link')}), min v_max "
                     f"{contact['min_permissible_speed_m_s']:.3f} m/s "
                     "(estimates in simulation, not a certified safety function)")
        lines.append(f"    {format_contact_maxima(contact)}")
    clamping = metrics.get("clamping_comparison")
    if clamping:
        lines += [f"  {line}" for line in describe_clamping_comparison(clamping)]
    return lines


def governor_summary(metrics_file: Path, runs) -> list[str]:
    """Per run, the speed governor from the analysis (``metrics.json``'s "governor": lap time,
    min σ, the bound's worst margin) and the lap-time comparison against ``none``."""
    metrics = _analysis_metrics(metrics_file)
    lines = []
    for run in runs:
        governor = (metrics.get(run) or {}).get("governor")
        if not governor:
            continue
        lap, bound = governor.get("lap_time_s"), governor.get("bound") or {}
        text = (f"  speed governor {run}: lap {'-' if lap is None else f'{lap:.2f} s'}, min σ "
                f"{governor['min_speed_scaling']:.3f}")
        if bound.get("settled_worst_margin_m_s") is not None:
            text += (f", bound v_c ≤ {bound['safety_factor']:g}·v_max "
                     f"{'held' if bound['held'] else 'EXCEEDED'} (worst margin settled "
                     f"{bound['settled_worst_margin_m_s']:+.4f} m/s, all "
                     f"{bound['worst_margin_m_s']:+.4f} m/s)")
        lines.append(text)
    comparison = metrics.get("lap_comparison") or {}
    for name, r in (comparison.get("runs") or {}).items():
        if r.get("percent_sooner") is not None:
            from ..analysis.governor import sooner
            lines.append(f"  at the same ISO limit, {name} completes the lap "
                         f"{sooner(r['percent_sooner'])} than {comparison['baseline']} "
                         "(estimates in simulation, not a certified safety function)")
    return lines


def print_summary(results, out: Path, record: bool, analysis, skipped: bool = False) -> None:
    print("lwa4 demo summary")
    print(f"  {'objective':<26} {'wall [s]':>9}  exit codes")
    for r in results:
        codes = ", ".join(f"{name} {code}" for name, code in r.exit_codes.items())
        print(f"  {r.objective:<26} {r.wall_s:>9.1f}  {codes}")
    if record:
        for r in results:
            print(f"  bag: {r.bag}")
    else:
        print("  recorder not installed: no bags")
    if analysis is None:
        print("  analysis: skipped (--no-analysis)" if record and skipped else
              "  analysis: not available" if record else "  analysis: skipped (no bags)")
    else:
        print(f"  analysis: exit {analysis}; metrics and figures in {out}")
        for line in contact_summary(out / "metrics.json", [r.objective for r in results]):
            print(line)
        for line in governor_summary(out / "metrics.json", [r.objective for r in results]):
            print(line)
    print(f"output: {out}")
