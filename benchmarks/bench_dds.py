"""DDS figures of the sim_arm <-> posture_controller loop (prints a table, asserts nothing).

    python benchmarks/bench_dds.py [--seconds 60] [--lockstep-seconds 5] [--pingpong-seconds 5]
                                   [--rounds 3]
                                   [--body-points 15 [--body-rate 30]] [--live-view]

1. Baseline, measured in the same run: a bare rclpy ping-pong of the same message types
   between two Python processes (JointState -> Float64MultiArray, plain rclpy idiom: a
   subscription callback that publishes; the pinger spins until the answer arrives).
2. Lockstep: sim_arm (mode lockstep) + posture_controller processes; cycles per wall second
   between sim_arm's "commands received" and "duration reached" log lines; ratio to (1).
   (1) and (2) alternate ``--rounds`` times; the ratio printed is the median of each lockstep
   run against the ping-pong run of the same round (issue 13's target: >= 150 %). Each round
   also runs the same round trip the nodes' way with nothing computed (serialized messages, a
   reusable wait set, direct takes): the floor of lockstep's transport path, so the bench
   prints how much of the lockstep cycle is the two nodes' own work. Every one of these runs
   twice per round: pinned, one CPU per process (``cpu_affinity`` from
   ``scheduling.loop_cpus``, as ``lwa4 demo`` runs lockstep), and unpinned. The target row
   is lwa4 demo's lockstep against the plain idiom's ping-pong; the pinned ping-pong is
   printed too, so the share of the gain that is pinning shows.
3. Realtime at 1 kHz for --seconds: sim_arm's own timing log (state_log: wall time of each
   published state, latency until the command answering it arrived) -> control period and
   state->command latency (p50, p99, max) and the fraction of cycles whose command came late
   (the applied command did not answer the current state).
   With ``--body-points N`` (issue 8 target: realtime with 15 body points at 30 Hz, still
   ≥ 99 % of commands within one period) a person process publishes N body points on
   /human/body_points at ``--body-rate`` Hz (wall clock) during the lockstep and realtime
   runs, and the controller gets N regions and radii (``body_point_regions``/``_radii``): its
   contact monitor then evaluates every cycle and publishes /posture_controller/contact.
4. With --live-view: the realtime run once more with foxglove_server and one WebSocket client
   subscribed to what the Foxglove app asks for with config/foxglove_layout.json (every topic
   the layout names, and the link frames on /tf), so the two realtime rows compare in the same
   run (issue 11: still >= 99 % of commands within one period).

Every process runs in its own group on a private ROS_DOMAIN_ID on localhost. The nodes hold a
CPU wake-up latency request (``cpu_dma_latency``, nodes/cpu_latency.py); so that the baseline
runs under the same machine state, this script holds the same request (``--cpu-latency``)
for the whole run, ping-pong included, and prints whether it was granted.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))
from ros_helpers import start_command, start_node, stop_process  # noqa: E402
sys.path.insert(0, str(Path(__file__).resolve().parent))
from results import Results  # noqa: E402

from lwa4_posture_control import resources  # noqa: E402
from lwa4_posture_control.app.demo import pinned as demo_pinned  # noqa: E402
from lwa4_posture_control.nodes import scheduling  # noqa: E402
from lwa4_posture_control.nodes.cpu_latency import CpuLatencyRequest  # noqa: E402

DOMAIN = 1 + (12345 + __import__("os").getpid()) % 101

# The scripts of the two round trips share their set-up: the CPU (``BENCH_CPU``, pinned runs),
# rclpy, the message types, a reliable QoS of depth 100 (run as ``python -c SCRIPT``).
_ROUND_TRIP_SETUP = r'''
import os, sys, time
if os.environ.get("BENCH_CPU"):     # pinned before rclpy starts the middleware's threads
    os.sched_setaffinity(0, {int(c) for c in os.environ["BENCH_CPU"].split(",")})
import rclpy
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
rclpy.init()
qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
STATE = JointState(name=[f"arm_{i}_joint" for i in range(1, 8)], position=[0.1] * 7,
                   velocity=[0.0] * 7, effort=[0.0] * 7)
'''

# The pinger's measurement: once ``pub`` and ``sub`` have matched their peers (discovery runs
# in the middleware's threads, so plain sleeps do), 200 warm-up round trips, then counted ones
# (``round_trip()`` is defined after this part).
_ROUND_TRIP_MATCH = r'''
while pub.get_subscription_count() < 1 or sub.get_publisher_count() < 1:
    time.sleep(0.05)
time.sleep(0.5)
'''

_ROUND_TRIP_COUNT = r'''
for _ in range(200):
    round_trip()
n, start = 0, time.perf_counter()
while time.perf_counter() - start < float(sys.argv[1]):
    round_trip()
    n += 1
print(f"ROUNDTRIPS {n} {time.perf_counter() - start}")
'''

PONG = _ROUND_TRIP_SETUP + r'''
node = rclpy.create_node("pong")
pub = node.create_publisher(Float64MultiArray, "/bench/commands", qos)
def answer(msg):
    pub.publish(Float64MultiArray(data=list(msg.effort)))
node.create_subscription(JointState, "/bench/joint_states", answer, qos)
try:
    rclpy.spin(node)
except BaseException:
    pass
'''

PING = _ROUND_TRIP_SETUP + r'''
node = rclpy.create_node("ping")
pub = node.create_publisher(JointState, "/bench/joint_states", qos)
got = []
sub = node.create_subscription(Float64MultiArray, "/bench/commands", lambda m: got.append(1), qos)
''' + _ROUND_TRIP_MATCH + r'''
def round_trip():
    got.clear()
    pub.publish(STATE)
    while not got:
        rclpy.spin_once(node, timeout_sec=1.0)
''' + _ROUND_TRIP_COUNT

# The same round trip the way our nodes do it (serialized messages, a reusable wait set and
# direct takes, no executor) with nothing computed: the floor of the transport path that
# lockstep runs on, so that lockstep's own share of its cycle shows.
RAW_PONG = _ROUND_TRIP_SETUP + r'''
node = rclpy.create_node("raw_pong")
pub = node.create_publisher(Float64MultiArray, "/bench/raw_commands", qos)
sub = node.create_subscription(JointState, "/bench/raw_joint_states", lambda m: None, qos, raw=True)
answer = serialize_message(Float64MultiArray(data=[0.0] * 7))
wait_set = _rclpy.WaitSet(1, 0, 0, 0, 0, 0, node.context.handle)
try:
    while True:
        if sub.handle.take_message(JointState, True) is None:
            wait_set.clear_entities()
            wait_set.add_subscription(sub.handle)
            wait_set.wait(100_000_000)
            continue
        pub.publish(answer)
except BaseException:
    pass
'''

RAW_PING = _ROUND_TRIP_SETUP + r'''
node = rclpy.create_node("raw_ping")
pub = node.create_publisher(JointState, "/bench/raw_joint_states", qos)
sub = node.create_subscription(Float64MultiArray, "/bench/raw_commands", lambda m: None, qos,
                               raw=True)
''' + _ROUND_TRIP_MATCH + r'''
state = serialize_message(STATE)
wait_set = _rclpy.WaitSet(1, 0, 0, 0, 0, 0, node.context.handle)
def round_trip():
    pub.publish(state)
    while sub.handle.take_message(Float64MultiArray, True) is None:
        wait_set.clear_entities()
        wait_set.add_subscription(sub.handle)
        wait_set.wait(1_000_000_000)
''' + _ROUND_TRIP_COUNT

PERSON = r'''
import sys
import numpy as np
import rclpy
from geometry_msgs.msg import Pose, PoseArray
count, rate = int(sys.argv[1]), float(sys.argv[2])
rclpy.init()
node = rclpy.create_node("bench_person")
pub = node.create_publisher(PoseArray, "/human/body_points", 10)
rng = np.random.default_rng(0)
centre = np.array([-0.45, 0.45, 0.75])          # beside the rest tip
msg = PoseArray()
msg.header.frame_id = "arm_base_link"
msg.poses = [Pose() for _ in range(count)]
def tick():
    for pose, p in zip(msg.poses, centre + rng.uniform(-0.25, 0.25, size=(count, 3))):
        pose.position.x, pose.position.y, pose.position.z = (float(v) for v in p)
    pub.publish(msg)
node.create_timer(1.0 / rate, tick)
try:
    rclpy.spin(node)
except BaseException:
    pass
'''

BODY_REGIONS = ("hands_fingers", "lower_arms_wrists", "chest", "face", "upper_arms_elbows")


def person_parameters(count: int) -> dict:
    """The controller's body_point_regions/radii for ``count`` body points (0: the defaults)."""
    if count <= 0:
        return {}
    return {"body_point_regions": [BODY_REGIONS[i % len(BODY_REGIONS)] for i in range(count)],
            "body_point_radii": [0.06] * count}


_STAMP = re.compile(r"\[(\d+\.\d+)\] \[sim_arm\]: (.*)")


def pingpong(seconds: float, log_dir: Path, raw: bool = False, pinned: bool = False) -> float:
    """Round trips per second of the bare rclpy ping-pong (``raw``: the raw wait-set floor);
    ``pinned``: the pinger on sim_arm's CPU, the echo on the controller's (``BENCH_CPU``)."""
    name = "raw_" if raw else ""
    ping_cpus, pong_cpus = scheduling.loop_cpus() if pinned else ((), ())
    pong = start_command([sys.executable, "-c", RAW_PONG if raw else PONG], f"{name}pong",
                         domain=DOMAIN, log_dir=log_dir, env=_cpu_env(pong_cpus))
    ping = start_command([sys.executable, "-c", RAW_PING if raw else PING, str(seconds)],
                         f"{name}ping", domain=DOMAIN, log_dir=log_dir, env=_cpu_env(ping_cpus))
    try:
        ping.wait(seconds + 60)
    finally:
        stop_process(ping)
        stop_process(pong)
    match = re.search(r"ROUNDTRIPS (\d+) ([\d.]+)", ping.stdout)
    if not match:
        raise RuntimeError(ping.output())
    return int(match.group(1)) / float(match.group(2))


def _cpu_env(cpus) -> dict:
    return {"BENCH_CPU": ",".join(map(str, cpus))}


def _sim_log_times(text: str) -> dict:
    times = {}
    for line in text.splitlines():
        m = _STAMP.search(line)
        if m:
            text_ = m.group(2)
            key = "duration" if text_.startswith("duration") and "reached" in text_ else text_
            times.setdefault(key, float(m.group(1)))
    return times


def _summary(text: str) -> str:
    for line in text.splitlines():
        if "summary:" in line:
            return line.split("summary:", 1)[1].strip()
    return ""


def _counter(summary: str, name: str) -> int:
    m = re.search(rf"\b{name} (\d+)", summary)
    return int(m.group(1)) if m else -1


PRIORITY = 0   # --priority: realtime_priority of sim_arm and the controller (0: normal)


def closed_loop(mode: str, seconds: float, log_dir: Path, cpu_latency: int,
                body_points: int = 0, body_rate: float = 30.0, pinned: bool = False):
    """One sim_arm + posture_controller run; ``pinned``: each loop on a CPU of its own
    (``cpu_affinity`` from ``scheduling.loop_cpus``, as ``lwa4 demo`` sets them)."""
    state_log = log_dir / f"{mode}.npz"
    loop = {"cpu_dma_latency": cpu_latency, "realtime_priority": PRIORITY}
    sim_cpus, controller_cpus = scheduling.loop_cpus() if pinned else ((), ())
    params = {"mode": mode, "duration": float(seconds), "state_log": str(state_log),
              "wait_for_subscribers": 1, **loop, **demo_pinned(sim_cpus)}
    if mode == "lockstep":
        params["command_timeout"] = 5.0
    sim = start_node("sim_arm", params, domain=DOMAIN, log_dir=log_dir / mode)
    controller = start_node("posture_controller", {**loop, **person_parameters(body_points),
                                                   **demo_pinned(controller_cpus)},
                            domain=DOMAIN, log_dir=log_dir / mode)
    person = None
    if body_points > 0:
        person = start_command([sys.executable, "-c", PERSON, str(body_points), str(body_rate)],
                               "person", domain=DOMAIN, log_dir=log_dir / mode)
    try:
        sim.wait(seconds * (40 if mode == "lockstep" else 3) + 90)
    finally:
        stop_process(sim)
        stop_process(controller)
        if person is not None:
            stop_process(person)
    return sim.stderr, np.load(state_log), controller.stderr


def layout_strings(node) -> set[str]:
    """Every string in the Foxglove layout, keys too (topics and message paths among them)."""
    if isinstance(node, dict):
        return set(node).union(*(layout_strings(v) for v in node.values()))
    if isinstance(node, list):
        return set().union(*(layout_strings(v) for v in node)) if node else set()
    return {node} if isinstance(node, str) else set()


class LiveViewer:
    """foxglove_server on a free 127.0.0.1 port (its config file, ``params`` on top, ``env``
    for the process) and one client subscribed to the channels the layout uses (and /tf), or
    with ``subscribe_all`` to every channel the server advertises, counting what it receives,
    in a background thread (``websockets``)."""

    def __init__(self, log_dir: Path, subscribe_all: bool = False, params=None, env=None):
        import socket
        import threading
        with socket.socket() as sock:
            sock.bind(("127.0.0.1", 0))
            self.port = sock.getsockname()[1]
        self.server = start_node("foxglove_server", {"port": self.port, **(params or {})},
                                 params_file=resources.config_path("foxglove_server.yaml"),
                                 domain=DOMAIN, env=env, log_dir=log_dir / "live_view")
        self.messages = self.channels = 0
        layout = json.loads(resources.config_path("foxglove_layout.json").read_text())
        strings = layout_strings(layout)
        self.wanted = (lambda topic: True) if subscribe_all else (lambda topic: topic == "/tf" or any(
            s == topic or s.startswith(topic + ".") for s in strings))
        self.error = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._watch, daemon=True)
        self._thread.start()

    def _watch(self):
        import asyncio
        import websockets

        async def watch():
            for _ in range(600):          # the server needs a few seconds to start
                try:
                    ws = await websockets.connect(f"ws://127.0.0.1:{self.port}",
                                                  subprotocols=["foxglove.sdk.v1"], max_size=None)
                    break
                except OSError:
                    await asyncio.sleep(0.1)
            else:
                raise RuntimeError("foxglove_server did not accept a connection within 60 s")
            async with ws:
                subscribed = set()
                while not self._stop.is_set():
                    try:
                        message = await asyncio.wait_for(ws.recv(), 0.5)
                    except asyncio.TimeoutError:
                        continue
                    if isinstance(message, bytes):
                        self.messages += 1
                        continue
                    op = json.loads(message)
                    if op.get("op") == "advertise":
                        new = [c["id"] for c in op["channels"]
                               if c["id"] not in subscribed and self.wanted(c["topic"])]
                        subscribed.update(new)
                        self.channels = len(subscribed)
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                            {"id": cid, "channelId": cid} for cid in new]}))
        try:
            asyncio.run(watch())
        except Exception as exc:  # reported in the table, the benchmark goes on
            self.error = f"{type(exc).__name__}: {exc}"

    def close(self):
        self._stop.set()
        self._thread.join(5.0)
        stop_process(self.server)


def live_view_run(args, log_dir: Path, person=()) -> tuple[list[tuple[str, str]], float | None]:
    """The realtime run again with the live view watched by one client: table rows and the
    fraction of commands within one period (None without a client)."""
    viewer = LiveViewer(log_dir)
    try:
        deadline = time.monotonic() + 60.0
        while viewer.channels == 0 and viewer.error is None and time.monotonic() < deadline:
            time.sleep(0.1)
        if viewer.channels == 0:
            return [("live view", f"no client: {viewer.error or 'timed out'}")], None
        text, log, _ = closed_loop("realtime", args.seconds, log_dir / "live_view", args.cpu_latency,
                                   *person)
        received = viewer.messages
    finally:
        viewer.close()
    summary = _summary(text)
    latency = log["command_latency"]
    on_time = np.count_nonzero(np.nan_to_num(latency, nan=np.inf) < 1e-3) / max(1, latency.size)
    steps, late = _counter(summary, "steps"), _counter(summary, "late")
    wall = log["publish_wall"]
    return [("+ live view: channels, messages to client", f"{viewer.channels}, {received}"),
            ("+ live view: realtime rate (Hz)", f"{(len(wall) - 1) / (wall[-1] - wall[0]):.1f}"),
            ("+ live view: within one period (>= 99 %)", f"{100 * on_time:.2f}%"),
            ("+ live view: late cycles, brakes",
             f"{late} ({100 * late / max(1, steps):.2f} %), {_counter(summary, 'timeouts')}")], on_time


def _pct(values, unit=1e3):
    values = np.asarray(values)
    if values.size == 0:
        return "n/a"
    p50, p99, pmax = np.percentile(values, [50, 99, 100]) * unit
    return f"p50 {p50:7.3f}  p99 {p99:7.3f}  max {pmax:8.3f}"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=60.0, help="realtime run [s] (default 60)")
    parser.add_argument("--lockstep-seconds", type=float, default=5.0,
                        help="simulated seconds of the lockstep run (default 5)")
    parser.add_argument("--pingpong-seconds", type=float, default=5.0)
    parser.add_argument("--rounds", type=int, default=3,
                        help="alternating ping-pong and lockstep runs; the ratio is the median "
                             "of each lockstep run against the ping-pong run before it "
                             "(default 3)")
    parser.add_argument("--cpu-latency", type=int, default=0,
                        help="µs of CPU wake-up latency held for the whole run and passed to the "
                             "nodes as cpu_dma_latency (-1: system setting; default 0)")
    parser.add_argument("--live-view", action="store_true",
                        help="repeat the realtime run with foxglove_server and one WebSocket "
                             "client subscribed to every channel")
    parser.add_argument("--body-points", type=int, default=0,
                        help="body points of a person published during the closed-loop runs "
                             "(0: no person, the default; the issue 8 target uses 15)")
    parser.add_argument("--body-rate", type=float, default=30.0,
                        help="rate of the body points [Hz] (default 30)")
    parser.add_argument("--priority", type=int, default=0,
                        help="realtime_priority (SCHED_FIFO) of sim_arm and the controller in "
                             "the closed-loop runs; `lwa4 demo --mode realtime` uses 50 "
                             "(default 0: normal scheduling)")
    args = parser.parse_args(argv)
    results = Results("bench_dds", argv=None if argv is None else [sys.argv[0], *argv])
    global PRIORITY
    PRIORITY = args.priority
    person = (args.body_points, args.body_rate)
    log_dir = Path(tempfile.mkdtemp(prefix="lwa4-bench-dds-"))
    print(f"ROS_DOMAIN_ID {DOMAIN}; logs in {log_dir}", flush=True)
    held = CpuLatencyRequest(args.cpu_latency)
    print(held.describe(), flush=True)
    print(f"sim_arm and posture_controller: realtime_priority {PRIORITY}"
          + (" (normal scheduling)" if PRIORITY == 0 else " (SCHED_FIFO)"), flush=True)

    if args.body_points > 0:
        print(f"person: {args.body_points} body points at {args.body_rate:g} Hz on "
              "/human/body_points (contact monitor on)", flush=True)
    # Ping-pong and lockstep alternate (--rounds): on a shared VM the rate of either drifts
    # by tens of % within a minute, so each lockstep run is compared with the ping-pong run
    # right before it, and the median of those ratios is the figure.
    # Each figure pinned (one CPU per process, as lwa4 demo runs lockstep: sim_arm / the pinger
    # on the first, the controller / the echo on the second) and unpinned, in the same round.
    cpus = scheduling.loop_cpus()
    print("pinned: " + (f"sim_arm and the pinger on CPU {cpus[0][0]}, the controller and the "
                        f"echo on CPU {cpus[1][0]} (cpu_affinity)" if cpus[0] else
                        "fewer CPUs than processes, so the 'pinned' runs are unpinned"), flush=True)
    baselines = {True: [], False: []}    # bare rclpy ping-pong round trips/s
    floors = {True: [], False: []}       # raw wait-set echo round trips/s
    rates = {True: [], False: []}        # lockstep cycles/s
    ctl_timing = []
    for round_ in range(args.rounds):
        for pinned in (True, False):
            name = "pinned" if pinned else "unpinned"
            baselines[pinned].append(pingpong(args.pingpong_seconds, log_dir, pinned=pinned))
            floors[pinned].append(pingpong(args.pingpong_seconds, log_dir, raw=True, pinned=pinned))
            print(f"round {round_ + 1}/{args.rounds}: {name}: bare rclpy ping-pong "
                  f"{baselines[pinned][-1]:.0f} round trips/s; raw wait-set echo (the transport "
                  f"floor) {floors[pinned][-1]:.0f}", flush=True)
        for pinned in (True, False):
            name = "pinned" if pinned else "unpinned"
            text, _, ctl_text = closed_loop("lockstep", args.lockstep_seconds,
                                            log_dir / f"round{round_ + 1}-{name}", args.cpu_latency,
                                            *person, pinned=pinned)
            times = _sim_log_times(text)
            summary = _summary(text)
            steps = _counter(summary, "steps")
            wall = times.get("duration", np.nan) - times.get("commands received", np.nan)
            rates[pinned].append(steps / wall if wall > 0 else float("nan"))
            print(f"round {round_ + 1}/{args.rounds}: lockstep {name}: {steps} cycles in "
                  f"{wall:.2f} s -> {rates[pinned][-1]:.0f} cycles/s "
                  f"({100 * rates[pinned][-1] / baselines[False][-1]:.1f} % of this round's "
                  f"ping-pong); {summary}", flush=True)
            ctl_timing += [f"{name}: " + line.split("]: ", 1)[1] for line in ctl_text.splitlines()
                           if "callback" in line]
    baselines, floors, rates = ({k: np.array(v) for k, v in d.items()}
                                for d in (baselines, floors, rates))

    text, log, ctl_text_rt = closed_loop("realtime", args.seconds, log_dir, args.cpu_latency,
                                         *person)
    summary_rt = _summary(text)
    wall = log["publish_wall"]
    latency = log["command_latency"]
    period = np.diff(wall)
    answered = latency[np.isfinite(latency)]
    steps_rt = _counter(summary_rt, "steps")
    late = _counter(summary_rt, "late")
    timeouts = _counter(summary_rt, "timeouts")
    # on time: the command answering state k arrived before state k+1 was due
    on_time = np.count_nonzero(np.nan_to_num(latency, nan=np.inf) < 1e-3) / max(1, latency.size)
    ctl_timing_rt = [line.split("]: ", 1)[1] for line in ctl_text_rt.splitlines() if "callback" in line]
    live_rows, live_on_time = live_view_run(args, log_dir, person) if args.live_view else ([], None)

    print()
    print("=" * 78)
    print(f"{'figure':<44} {'value':>32}")
    print("-" * 78)
    def spread(label, values, fmt="{:.0f}", prefix=""):
        values = np.asarray(values)
        text = (f"{prefix}{fmt.format(np.median(values))} ("
                + ", ".join(f"{v:.0f}" for v in values) + ")")
        print(f"{label:<44} {text:>32}")

    spread("bare rclpy ping-pong (round trips/s)", baselines[False], prefix="median ")
    spread("  the same pinned", baselines[True], prefix="median ")
    spread("raw wait-set echo / ping-pong (the floor)", 100 * floors[False] / baselines[False],
           "{:.1f}%", "median ")
    spread("  the same pinned (/ pinned ping-pong)", 100 * floors[True] / baselines[True],
           "{:.1f}%", "median ")
    for pinned, name in ((True, "pinned, as lwa4 demo"), (False, "unpinned")):
        spread(f"lockstep {name} (/s)", rates[pinned], prefix="median ")
        spread(f"  / ping-pong{' (target >= 150 %)' if pinned else ''}",
               100 * rates[pinned] / baselines[False], "{:.1f}%", "median ")
        if pinned:
            spread("  / pinned ping-pong", 100 * rates[True] / baselines[True], "{:.1f}%", "median ")
        spread("  cycle beyond the floor, same pinning (µs)",
               1e6 * (1 / rates[pinned] - 1 / floors[pinned]), prefix="median ")
    print(f"{'realtime run: cycles, rate (Hz)':<44} "
          f"{f'{steps_rt}, {(len(wall) - 1) / (wall[-1] - wall[0]):.1f}':>32}")
    print(f"{'realtime control period (ms)':<44} {_pct(period):>32}")
    print(f"{'state->command latency (ms, all answers)':<44} {_pct(answered):>32}")
    print(f"{'commands within one period (target >= 99 %)':<44} {100 * on_time:>31.2f}%")
    print(f"{'cycles applying an older command (late)':<44} "
          f"{f'{late} ({100 * late / max(1, steps_rt):.2f} %)':>32}")
    print(f"{'command timeouts (brakes)':<44} {timeouts:>32}")
    contact = "off" if args.body_points <= 0 else (
        "on" if "person known" in ctl_text_rt else "NO person received")
    print(f"{'body points, rate, contact monitor':<44} "
          f"{f'{args.body_points}, {args.body_rate:g} Hz, {contact}':>32}")
    for label, value in live_rows:
        print(f"{label:<44} {value:>32}")
    print("=" * 78)
    for label, lines in (("lockstep", ctl_timing), ("realtime", ctl_timing_rt)):
        for line in lines:
            print(f"posture_controller ({label}): {line}")
    setting = (f"realtime_priority {PRIORITY}, {args.body_points} body points"
               + (", live view" if args.live_view else ""))
    results.add("pingpong_per_s", np.median(baselines[False]), "1/s",
                label="bare rclpy ping-pong round trips/s, median of the rounds")
    results.add("pingpong_pinned_per_s", np.median(baselines[True]), "1/s", label="the same, pinned")
    for pinned, name in ((True, "pinned"), (False, "unpinned")):
        results.add(f"lockstep_{name}_per_s", np.median(rates[pinned]), "1/s",
                    label=f"lockstep sim_arm ↔ posture_controller, {name}, cycles/s")
        results.add(f"lockstep_{name}_percent", np.median(100 * rates[pinned] / baselines[False]), "%",
                    label=f"lockstep {name} / the round's ping-pong, median",
                    target=">= 150" if pinned else None)
    results.add("realtime_rate_hz", (len(wall) - 1) / (wall[-1] - wall[0]), "Hz",
                label=f"realtime rate ({setting})", digits=4)
    results.add("realtime_period_p99_ms", np.percentile(period, 99) * 1e3, "ms", label="control period, p99")
    if answered.size:
        results.add("latency_p50_ms", np.percentile(answered, 50) * 1e3, "ms", label="state → command latency, p50")
        results.add("latency_p99_ms", np.percentile(answered, 99) * 1e3, "ms", label="state → command latency, p99")
    results.add("realtime_on_time_percent", 100 * on_time, "%",
                label=f"realtime commands within one period ({setting})", target=">= 99", digits=4)
    results.add("realtime_late_percent", 100 * late / max(1, steps_rt), "%", label="cycles applying an older command")
    results.add("realtime_brakes", timeouts, "", label="command timeouts (brakes)", target="<= 0")
    if live_on_time is not None:
        results.add("live_view_on_time_percent", 100 * live_on_time, "%",
                    label="the realtime run with the live view: commands within one period",
                    target=">= 99", digits=4)
    results.write()
    return 0


if __name__ == "__main__":
    sys.exit(main())
