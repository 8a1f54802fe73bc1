"""``lwa4 demo --live``: the system in real time with the Foxglove live view, until Ctrl-C.

Starts, each in its own process group on the demo's private ROS_DOMAIN_ID (``processes.Group``):
``foxglove_server`` (first: a port in use stops here with its one line), ``human_publisher``
(unless ``--no-human``), ``posture_controller`` (the first ``--objective``) and ``sim_arm``
(realtime; ``--duration`` simulated seconds, or until Ctrl-C/SIGTERM without it). It prints
the address to open in the Foxglove app and the layout file, then waits. A node that exits
early is named with the tail of its log; every process group is stopped at the end (SIGINT,
then SIGKILL), whatever ended the run. No bag is recorded (run ``recorder`` beside it for one:
the same layout opens the bag). Logs: ``<out>/logs/<node>.log``.
"""

from __future__ import annotations

import re
import signal
import time
from datetime import datetime
from pathlib import Path

from .processes import (DEFAULT_OBJECTIVES, DemoError, Group, environment, find_executable,
                        parse_overrides, terminate)
from ..core.offline.warmup import warm_up_if_needed
from ..output_paths import prepare_output_dir
from .robot_parameters import foxglove_layout, parameter_files

LIVE_NODES = ("foxglove_server", "human_publisher", "posture_controller", "sim_arm")
SERVER_START_S = 60.0         # the server's "serving ... on ws://..." line within this
_URL = re.compile(r"on (ws://\S+) \(read-only\)")


def _wait_for_url(group: Group, server, timeout: float) -> str:
    """The ws:// address from the server's log (bounded; DemoError if it exits first)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        match = _URL.search(server.log.read_text(errors="replace"))
        if match:
            return match.group(1)
        if server.popen.poll() is not None:
            raise DemoError(f"foxglove_server exited (code {server.popen.returncode}); its log "
                            f"{server.log}:\n{server.tail()}")
        time.sleep(0.05)
    raise DemoError(f"foxglove_server did not start serving within {timeout:g} s; its log "
                    f"{server.log}:\n{server.tail()}")


def run_live(args) -> int:
    """Run until Ctrl-C, SIGTERM or ``--duration`` simulated seconds; 0 on a clean stop."""
    if list(args.objective) == list(DEFAULT_OBJECTIVES):   # not given: the first
        args.objective = [DEFAULT_OBJECTIVES[0]]
    if len(args.objective) != 1:
        raise DemoError(f"--live runs one objective, got {len(args.objective)}: "
                        f"{' '.join(args.objective)} (give --objective NAME)")
    duration = 0.0 if args.duration is None else float(args.duration)
    if duration < 0 or (args.duration is not None and duration == 0):
        raise DemoError(f"--duration must be > 0 s, got {args.duration}")
    overrides = parse_overrides(getattr(args, "overrides", []))
    for name in LIVE_NODES:
        find_executable(name)
    out = prepare_output_dir(args.out or Path("out") / f"live-{datetime.now():%Y%m%d-%H%M%S}",
                             "--out")
    log_dir = out / "logs"
    log_dir.mkdir(parents=True, exist_ok=True)
    env = environment()
    group = Group(env, log_dir, overrides)
    files = parameter_files(getattr(args, "robot_description", None), out)   # the robot's
    previous = signal.signal(signal.SIGTERM, terminate)
    objective = args.objective[0]
    try:
        warm_up_if_needed(print)   # compile the kernels once here, announced; the nodes load
        server = group.start("foxglove_server", {"port": int(args.port)}, files)
        url = _wait_for_url(group, server, SERVER_START_S)
        if not args.no_human:
            group.start("human_publisher", {"use_sim_time": True}, files)
        group.start("posture_controller", {"objective": objective,
                                           "wait_for_command_subscribers": 1}, files)
        sim = group.start("sim_arm", {"mode": "realtime", "duration": duration,
                                      "wait_for_subscribers": 1,
                                      "wait_for_clock_subscribers": int(not args.no_human)}, files)
        print(f"lwa4 demo --live: {objective}, realtime, "
              + (f"{duration:g} s simulated" if duration else "until Ctrl-C")
              + f"; ROS_DOMAIN_ID {env['ROS_DOMAIN_ID']}; logs {log_dir}", flush=True)
        print(f"  open {url} in the Foxglove app (Open connection > Foxglove WebSocket)", flush=True)
        layout = foxglove_layout(getattr(args, "robot_description", None), out)
        print(f"  layout: {layout} (Layouts > Import from file)",
              flush=True)
        while sim.popen.poll() is None:
            for process in group.processes:
                if process is not sim and process.popen.poll() is not None:
                    raise DemoError(f"{process.name} exited early (code "
                                    f"{process.popen.returncode}); its log {process.log}:\n"
                                    f"{process.tail()}")
            time.sleep(0.1)
        if sim.popen.returncode != 0:
            raise DemoError(f"sim_arm failed (exit code {sim.popen.returncode}); its log "
                            f"{sim.log}:\n{sim.tail()}")
    except KeyboardInterrupt:
        print("lwa4 demo --live: stopping", flush=True)
    finally:
        group.stop()
        signal.signal(signal.SIGTERM, previous)
    print(f"lwa4 demo --live: stopped; logs {log_dir}", flush=True)
    return 0
