#!/usr/bin/env python3
"""The whole realtime system as a user starts it, and where its CPU time goes (issue 13).

    python benchmarks/bench_system.py [--seconds 60] [--runs 1] [--defaults]
                                      [--live-view [--subscribe-all]]
                                      [--set NODE.PARAM=VALUE ...] [--tree DIR]

Started like ``lwa4 demo --mode realtime`` (config/<node>.yaml defaults): the recorder with
its default topics, human_publisher walking on /clock with its body points (the controller's
contact monitor evaluates them every cycle), posture_controller with the default objective and
the start gate set for the recorder, sim_arm realtime at 1 kHz with the start gate set for the
controller and the recorder, and with ``--live-view`` foxglove_server with one WebSocket
client on the layout's channels (``bench_dds.LiveViewer``), with ``--subscribe-all`` on
every channel the server advertises (a Raw Messages panel on each topic). Without
``--defaults`` the loops' and the recorder's ``realtime_priority`` are given explicitly
(``--priority`` 50, ``--recorder-priority`` 20); ``--defaults`` gives nothing of the kind: every
node runs with its config file and nothing else but what the run needs (output, duration,
start gates, the state log), as a user starts it. Figures, not pass/fail:

- per process, CPU µs per control cycle (utime + stime of /proc/<pid>/stat, all threads,
  between a sample ``--warmup`` s after the first command and one just before the stop,
  divided by the cycles sim_arm stepped in that window, from its state log); the controller
  split into the core's ``ControlSession.step`` (thread CPU), the rest of its callback
  (message parsing and publishing) and the rest of the process (executor, DDS threads); the
  recorder per message it received in the window (``recorder_counts.json``);
- the fraction of steps applying a command that answers the current state (1 - late/steps,
  sim_arm's counters) and of commands arriving within one period (sim_arm's timing log),
  overruns, brake episodes, messages lost by the recorder (published vs stored in the bag).

``--runs N`` repeats the run (for three runs in a row); ``--set`` overrides a node parameter
(A/B of a setting); ``--tree DIR`` runs the nodes from another checkout of the package (its
``lwa4_posture_control`` first on PYTHONPATH: A/B of a code change in the same conditions).
Every process runs in its own group on a private ROS_DOMAIN_ID on localhost.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "test"))
sys.path.insert(0, str(HERE))
from ros_helpers import (executable, log_records, ros_args, sim_summary, start_command,  # noqa: E402
                         start_node, stop_process)
from results import Results  # noqa: E402

from lwa4_posture_control import interface, resources  # noqa: E402
from lwa4_posture_control.app.demo import RECORDER_SAW_PUBLISHER, wait_for_complete_bag  # noqa: E402
from lwa4_posture_control.app.processes import parse_overrides  # noqa: E402
from lwa4_posture_control.app.ros_domain import reserve_domain_id  # noqa: E402
from lwa4_posture_control.parameters.schema import node_schema  # noqa: E402

STARTUP_S = 180.0
CATCH_UP_S = 30.0   # s the recorder may take to write what it lags behind after the run
TICKS = os.sysconf("SC_CLK_TCK")
#: the topics the recorder must hold one message of per step, per cycle, or per auxiliary
#: message the controller published (its exit line: the thinned topics, interface.AUXILIARY_TOPICS)
STEP_TOPICS = (interface.JOINT_STATES_TOPIC, interface.CLOCK_TOPIC)
CYCLE_TOPICS = interface.EVERY_CYCLE_TOPICS
AUXILIARY_TOPICS = interface.AUXILIARY_TOPICS


def parse_args(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=60.0, help="realtime run [s] (60)")
    parser.add_argument("--runs", type=int, default=1, help="runs in a row (1)")
    parser.add_argument("--warmup", type=float, default=3.0,
                        help="s after the first command before the CPU window opens (3)")
    parser.add_argument("--live-view", action="store_true",
                        help="also foxglove_server with one client on the layout's channels")
    parser.add_argument("--subscribe-all", action="store_true",
                        help="with --live-view: the client subscribes to every advertised channel")
    parser.add_argument("--defaults", action="store_true",
                        help="the nodes with their config files only: no --priority, "
                             "--recorder-priority or --set")
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        metavar="NODE.PARAM=VALUE", help="override a node parameter")
    parser.add_argument("--tree", type=Path, default=None,
                        help="run the nodes from this checkout (A/B of a code change)")
    parser.add_argument("--out", type=Path, default=None, help="keep bags and logs here")
    parser.add_argument("--priority", type=int, default=None,
                        help="realtime_priority of sim_arm and posture_controller (SCHED_FIFO, "
                             "ros2_control's default 50; 0: normal scheduling)")
    parser.add_argument("--recorder-priority", type=int, default=None,
                        help="realtime_priority of the recorder (20: below the loops; 0: normal)")
    parser.add_argument("--wrap", action="append", default=[], metavar="NODE=COMMAND",
                        help="start NODE under COMMAND, e.g. sim_arm='chrt -f 50' or "
                             "recorder='nice -n 10' (A/B of scheduling from outside)")
    args = parser.parse_args(argv)
    if args.subscribe_all and not args.live_view:
        parser.error("--subscribe-all needs --live-view")
    if args.defaults and (args.priority is not None or args.recorder_priority is not None
                          or args.overrides or args.wrap):
        parser.error("--defaults runs the nodes with their config files only: no --priority, "
                     "--recorder-priority, --set or --wrap")
    if not args.defaults:
        # the nodes' own defaults (their schemas) unless given
        if args.priority is None:
            args.priority = node_schema("sim_arm").defaults()["realtime_priority"]
        if args.recorder_priority is None:
            args.recorder_priority = node_schema("recorder").defaults()["realtime_priority"]
    return args


def priority(value) -> dict:
    """The ``realtime_priority`` parameter to give (nothing with ``--defaults``)."""
    return {} if value is None else {"realtime_priority": value}


def cpu_seconds(pid: int) -> float | None:
    """utime + stime of every thread of ``pid`` [s] (/proc/<pid>/stat), None if gone."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / TICKS


def thread_cpu_seconds(pid: int) -> dict[str, float]:
    """utime + stime [s] of each thread of ``pid`` grouped by thread name (digits dropped:
    the middleware names its threads after ports and ids, e.g. ``dds.rx.7411``); {} if gone.
    A thread that ended before the second sample is missing from it (its share shows only
    in the process total)."""
    import re
    found: dict[str, float] = {}
    try:
        tasks = list(Path(f"/proc/{pid}/task").iterdir())
    except OSError:
        return found
    for task in tasks:
        try:
            head, tail = (task / "stat").read_text().rsplit(")", 1)
        except OSError:
            continue
        name = re.sub(r"[0-9]+", "#", head.split("(", 1)[1])
        fields = tail.split()
        found[name] = found.get(name, 0.0) + (int(fields[11]) + int(fields[12])) / TICKS
    return found


def received_total(bag: Path) -> int | None:
    """Messages the recorder received so far (its live ``recorder_counts.json``); None before
    it wrote one."""
    from lwa4_posture_control.nodes.recorder import received_counts
    counts = received_counts(bag)
    return sum(counts.values()) if counts else None


def wait_for(predicate, procs, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        dead = [n for n, p in procs.items() if p.poll() is not None]
        if dead:
            raise RuntimeError(f"{', '.join(dead)} exited while waiting for {what}:\n"
                               + "\n".join(procs[n].output()[-3000:] for n in dead))
        if time.monotonic() > deadline:
            raise RuntimeError(f"timed out after {timeout:g} s waiting for {what}")
        time.sleep(0.05)


class System:
    """The nodes of one run, started in the demo's order with its start gates."""

    def __init__(self, args, out: Path):
        self.args, self.out, self.bag = args, out, out / "bag"
        self.domain = reserve_domain_id()
        self.overrides = parse_overrides(args.overrides)
        self.env = None
        if args.tree is not None:
            self.env = {"PYTHONPATH": os.pathsep.join(
                [str(args.tree.resolve())] + [p for p in [os.environ.get("PYTHONPATH")] if p])}
        self.procs, self.viewer = {}, None

    def start(self, name: str, params: dict):
        params = {**params, **self.overrides.get(name, {})}
        params_file = resources.config_path(f"{name}.yaml")
        wrap = [w.split("=", 1)[1].split() for w in self.args.wrap if w.startswith(name + "=")]
        if wrap:
            argv = wrap[0] + [executable(name), *ros_args(params, params_file)]
            self.procs[name] = start_command(argv, name, domain=self.domain, env=self.env,
                                             log_dir=self.out / "logs")
        else:
            self.procs[name] = start_node(name, params, params_file=params_file,
                                          domain=self.domain, env=self.env,
                                          log_dir=self.out / "logs")
        return self.procs[name]

    def launch(self) -> None:
        recorder = self.start("recorder", {"output": str(self.bag),
                                           **priority(self.args.recorder_priority)})
        self.start("human_publisher", {"use_sim_time": True})
        self.start("posture_controller", {"wait_for_command_subscribers": 2,
                                          "wait_for_diagnostics_subscribers": 1,
                                          **priority(self.args.priority)})
        wanted = CYCLE_TOPICS + AUXILIARY_TOPICS + (interface.HUMAN_POSITION_TOPIC,
                                                   interface.HUMAN_BODY_POINTS_TOPIC)
        wait_for(lambda: all(f"recording {t} " in recorder.stderr for t in wanted), self.procs,
                 STARTUP_S, "the recorder's subscriptions")
        mine = CYCLE_TOPICS + AUXILIARY_TOPICS     # the demo's gate (app/demo.py)
        wait_for(lambda: all(RECORDER_SAW_PUBLISHER.format(t) in recorder.stderr for t in mine),
                 self.procs, STARTUP_S, "the recorder's discovery of the controller's publishers")
        if self.args.live_view:
            import bench_dds
            bench_dds.DOMAIN = self.domain
            self.viewer = bench_dds.LiveViewer(self.out / "logs", self.args.subscribe_all,
                                               self.overrides.get("foxglove_server"), self.env)
            self.procs["foxglove_server"] = self.viewer.server
            wait_for(lambda: self.viewer.channels > 0 or self.viewer.error is not None,
                     self.procs, STARTUP_S, "the live-view client's subscriptions")
            if self.viewer.error:
                raise RuntimeError(f"live view: {self.viewer.error}")
        self.state_log = self.out / "state_log.npz"
        sim = self.start("sim_arm", {"mode": "realtime", "duration": self.args.seconds,
                                     "state_log": str(self.state_log),
                                     "wait_for_subscribers": 2, "wait_for_clock_subscribers": 2,
                                     **priority(self.args.priority)})
        wait_for(lambda: "commands received" in sim.stderr, self.procs, STARTUP_S,
                 "the controller's first command")

    def stop(self) -> dict:
        """Stop every node; the recorder last, once it has caught up (it may lag: bounded)."""
        codes = {}
        if self.viewer is not None:
            self.viewer.close()
            self.procs.pop("foxglove_server", None)
        sim = self.procs.get("sim_arm")
        if sim is not None:
            codes["sim_arm"] = stop_process(sim, timeout=20.0)
            steps = sim_summary(sim.stderr).get("steps")
            if steps and "recorder" in self.procs:
                wait_for_complete_bag(self.bag, dict.fromkeys(STEP_TOPICS, steps), CATCH_UP_S)
        for name in ("posture_controller", "human_publisher"):
            if name in self.procs:
                codes[name] = stop_process(self.procs[name], timeout=20.0)
        if "recorder" in self.procs:
            self.wait_recorder_idle()
            codes["recorder"] = stop_process(self.procs["recorder"], timeout=20.0)
        return codes

    def wait_recorder_idle(self) -> None:
        """Until the recorder's live count stops growing for two flush periods (bounded)."""
        deadline, last, still = time.monotonic() + CATCH_UP_S, None, 0
        while time.monotonic() < deadline and still < 3:
            now = received_total(self.bag)
            still = still + 1 if now == last else 0
            last = now
            time.sleep(0.5)


def run_once(args, out: Path) -> dict:
    """One run; returns its figures."""
    system = System(args, out)
    try:
        system.launch()
        sim = system.procs["sim_arm"]
        time.sleep(args.warmup)
        pids = {n: p.popen.pid for n, p in system.procs.items()}
        if system.viewer is not None:
            pids["foxglove_server"] = system.viewer.server.popen.pid
        t0, cpu0, rec0 = time.monotonic(), {n: cpu_seconds(p) for n, p in pids.items()}, \
            received_total(system.bag)
        threads0 = {n: thread_cpu_seconds(p) for n, p in pids.items()}
        end = t0 + args.seconds - args.warmup - 2.0
        while time.monotonic() < end and sim.poll() is None:
            time.sleep(0.2)
        t1, cpu1, rec1 = time.monotonic(), {n: cpu_seconds(p) for n, p in pids.items()}, \
            received_total(system.bag)
        threads1 = {n: thread_cpu_seconds(p) for n, p in pids.items()}
        sim.wait(3 * args.seconds + 60.0)   # simulated time lags wall time under overruns
        viewer_messages = system.viewer.messages if system.viewer is not None else None
    finally:
        codes = system.stop()
    result = figures(system, (t0, t1), cpu0, cpu1, (rec0, rec1), codes, viewer_messages)
    cycles = max(result["cycles_in_window"], 1)
    result["threads_us"] = {
        n: {t: 1e6 * (s - threads0[n].get(t, 0.0)) / cycles
            for t, s in sorted(threads1[n].items(), key=lambda item: -item[1])
            if s - threads0[n].get(t, 0.0) > 0}
        for n in threads1 if threads0.get(n)}
    return result


def controller_timing(text: str) -> dict:
    """The medians in posture_controller's exit line (callback wall, thread CPU, core CPU)."""
    import re
    found = {}
    for _, _, message in log_records(text):
        if message.startswith("control callback over the last"):
            for key, pattern in (("cycles", r" of (\d+) cycles"),
                                 ("auxiliary", r"(\d+) messages on each auxiliary topic"),
                                 ("callback_wall_us", r"median (\d+) us, p99"),
                                 ("callback_cpu_us", r"thread CPU time median (\d+) us"),
                                 ("core_cpu_us", r"core step CPU median (\d+) us")):
                m = re.search(pattern, message)
                if m:
                    found[key] = int(m.group(1))
            # per topic (each on its own phase): "auxiliary topics (auxiliary_rate): /t N, ..."
            each = re.findall(r"(/\S+) (\d+)", message.split("auxiliary topics", 1)[-1])
            if "auxiliary topics" in message and each:
                found["auxiliary"] = {topic: int(n) for topic, n in each}
    return found


def figures(system, window, cpu0, cpu1, received, codes, viewer_messages) -> dict:
    from lwa4_posture_control.analysis.bag import read_bag
    sim_text = system.procs["sim_arm"].stderr
    counters = sim_summary(sim_text)
    log = np.load(system.state_log)
    wall = log["publish_wall"]
    cycles = int(np.count_nonzero((wall >= window[0]) & (wall <= window[1])))
    latency = log["command_latency"]
    per_cycle = {n: 1e6 * (cpu1[n] - cpu0[n]) / max(cycles, 1)
                 for n in cpu0 if cpu0[n] is not None and cpu1.get(n) is not None}
    ctl = controller_timing(system.procs["posture_controller"].stderr)
    steps = counters.get("steps", 0)
    contents = read_bag(system.bag, decode=tuple(PHASE_TOPICS.values()))
    stored = {t: r.count for t, r in contents.topics.items()}
    published = {t: steps for t in STEP_TOPICS}   # with a duration: states 0 .. steps - 1
    published.update({t: ctl.get("cycles") for t in CYCLE_TOPICS})
    auxiliary = ctl.get("auxiliary")   # one count for all (older controllers) or per topic
    published.update({t: auxiliary.get(t) if isinstance(auxiliary, dict) else auxiliary
                      for t in AUXILIARY_TOPICS})
    lost = {t: (None if published[t] is None else published[t] - stored.get(t, 0))
            for t in published}
    warnings = sum(1 for p in system.procs.values()
                   for level, _, _ in log_records(p.stderr) if level in ("WARN", "ERROR"))
    scheduling = {name: message.split(" (", 1)[0].removeprefix("scheduling: ")
                  for name, p in system.procs.items()
                  for _, _, message in log_records(p.stderr) if message.startswith("scheduling:")}
    rec_msgs = (received[1] - received[0]) if None not in received else None
    events = {name: np.asarray(contents.topics[t].log_times, dtype=float) / 1e9
              for name, t in PHASE_TOPICS.items() if t in contents.topics}
    period = 1.0 / node_schema("sim_arm").defaults()["rate"]
    return {"late_clusters": late_clusters(latency, wall),
        "late_phases": late_phases(latency, wall, period, clock_offset(), events),
        "late_offsets": late_offsets(latency, {name: header_stamps(contents, t)
                                               for name, t in PHASE_TOPICS.items()}, period),
        "cycles_in_window": cycles, "window_s": window[1] - window[0], "per_cycle_us": per_cycle,
        "controller": ctl, "recorder_messages": rec_msgs,
        "recorder_us_per_message": (1e6 * (cpu1["recorder"] - cpu0["recorder"]) / rec_msgs
                                    if rec_msgs else None),
        "steps": steps, "late": counters.get("late", 0), "overruns": counters.get("overruns", 0),
        "brakes": counters.get("timeouts", 0), "rejected": counters.get("rejected", 0),
        "on_time": float(np.count_nonzero(~late_mask(latency)) / max(1, latency.size)),
        "rate_hz": (len(wall) - 1) / (wall[-1] - wall[0]) if len(wall) > 1 else float("nan"),
        "lost": lost, "warnings": warnings, "exit_codes": codes, "scheduling": scheduling,
        "viewer_messages": viewer_messages, "load": os.getloadavg(),
    }


def late_clusters(latency, wall) -> dict:
    """Runs of consecutive late answers, and the share of them that start in the busiest tenth
    of the 30 Hz wall-clock phase (the controller's marker timer; the person's 30 Hz is on
    simulated time, so it drifts against it): a cause that shows in the timing log."""
    starts = late_starts(latency)
    if starts.size == 0:
        return {"clusters": 0, "at_30hz_phase": 0}
    bins = np.histogram(((wall[starts] - wall[0]) * 30.0) % 1.0, bins=10, range=(0, 1))[0]
    return {"clusters": int(starts.size), "at_30hz_phase": int(bins.max()),
            "other_bins_mean": float(np.delete(bins, bins.argmax()).mean())}


def late_mask(latency) -> np.ndarray:
    """Per state: not answered within one period (1 ms), or not answered at all (NaN)."""
    return ~(np.nan_to_num(latency, nan=np.inf) < 1e-3)


def late_starts(latency) -> np.ndarray:
    """Indices of the states that start a run of consecutive late (or unanswered) states."""
    late = np.flatnonzero(late_mask(latency))
    return late[np.r_[True, np.diff(late) > 1]] if late.size else late


#: the 30 Hz (and 10 Hz) work of the system, each on its own clock (``late_phases``)
PHASE_CLOCKS = ("sim_30hz", "epoch_30hz")
PHASE_TOPICS = {"body_points": interface.HUMAN_BODY_POINTS_TOPIC,
                "markers": interface.MARKERS_TOPIC,
                "tip_position": interface.TIP_POSITION_TOPIC}
PHASE_BINS = 10


def late_phases(latency, wall, period_s: float, epoch_minus_wall: float,
                events: dict) -> dict:
    """Which periodic work the late answers follow: per source, the histogram (``PHASE_BINS``
    bins) of the phase at which each run of late answers starts, and its ``lift`` (busiest bin
    over the mean bin; 1 = no relation). Sources:

    - ``sim_30hz``: state k at simulated time k·period (human_publisher's timer, on /clock);
    - ``epoch_30hz``: the system clock's 1/30 s slots (foxglove_server's rate limit and link
      frames: ``SlotRateLimit`` on the DDS receive time); ``wall`` is perf_counter (CLOCK_MONOTONIC),
      ``epoch_minus_wall`` maps it to the system clock;
    - each topic of ``events`` ({name: receive times [s, system clock]} from the bag): the
      time since that topic's last message, over its median interval.

    Two sources on one clock show the same peak; sources on different clocks separate, since
    their relative phase is random from run to run.
    """
    starts = late_starts(latency)
    if starts.size == 0:
        return {}
    found = {}

    def add(name, phase, interval):
        bins = np.histogram(phase, bins=PHASE_BINS, range=(0, 1))[0]
        found[name] = {"bins": bins.tolist(), "interval_ms": 1e3 * interval,
                       "lift": float(bins.max() / max(bins.mean(), 1e-9)),
                       "busiest_ms": 1e3 * interval * (bins.argmax() + 0.5) / PHASE_BINS}

    add("sim_30hz", (starts * period_s * 30.0) % 1.0, 1 / 30)
    add("epoch_30hz", ((wall[starts] + epoch_minus_wall) * 30.0) % 1.0, 1 / 30)
    late_epoch = wall[starts] + epoch_minus_wall
    for name, times in events.items():
        times = np.sort(np.asarray(times, dtype=float))
        if times.size < 10:
            continue
        interval = float(np.median(np.diff(times)))
        at = np.searchsorted(times, late_epoch, side="right") - 1
        ok = (at >= 0) & (at < times.size - 1)
        since = late_epoch[ok] - times[at[ok]]
        add(name, np.clip(since / interval, 0.0, 1.0 - 1e-9), interval)
    return found


OFFSETS = range(-3, 9)   # cycles around a stamped event (``late_offsets``)


def late_offsets(latency, events: dict, period_s: float) -> dict:
    """How often the states around each stamped 30 Hz / 10 Hz event are late, over the base
    rate: for each topic of ``events`` ({name: header stamps [ns]}), the event's state index
    k = stamp / period (the person: the /clock it read; the markers: the state they show; an
    auxiliary topic: the state of its cycle) and, for each offset d in ``OFFSETS``, the share
    of states k + d that were late divided by the share of all states that were late
    (1 = no relation). Unlike ``late_phases`` this needs no receive times (which lag under
    load): it names the cycle a cost lands in."""
    late = late_mask(latency)
    base = float(late.mean()) if late.size else 0.0
    found = {}
    for name, stamps in events.items():
        k0 = np.unique(np.rint(np.asarray(stamps, dtype=float) * 1e-9 / period_s).astype(int))
        if k0.size < 10 or base == 0.0:
            continue
        ratio = []
        for d in OFFSETS:
            k = k0 + d
            k = k[(k >= 0) & (k < late.size)]
            ratio.append(float(late[k].mean() / base) if k.size else float("nan"))
        found[name] = {"offsets": list(OFFSETS), "late_over_base": ratio, "events": int(k0.size),
                       "base_late": base}
    return found


def header_stamps(contents, topic: str) -> list:
    """header.stamp [ns] of the decoded messages of ``topic`` (the markers: of the first)."""
    stamps = []
    for m in contents.messages(topic):
        if hasattr(m, "markers") and not m.markers:
            continue
        header = m.markers[0].header if hasattr(m, "markers") else m.header
        stamps.append(header.stamp.sec * 1_000_000_000 + header.stamp.nanosec)
    return stamps


def clock_offset() -> float:
    """time.time() - time.perf_counter() [s], from the closest of a few paired reads."""
    best = None
    for _ in range(20):
        a = time.perf_counter()
        epoch = time.time()
        b = time.perf_counter()
        if best is None or b - a < best[0]:
            best = (b - a, epoch - 0.5 * (a + b))
    return best[1]


def report(result: dict, live_view: bool) -> None:
    f = result
    steps = max(f["steps"], 1)
    answered = 1.0 - f["late"] / steps
    print("=" * 78)
    print(f"load average before/after: {f['load_before'][0]:.2f} / {f['load'][0]:.2f}; CPU window "
          f"{f['window_s']:.1f} s, {f['cycles_in_window']} cycles")
    print("-" * 78)
    print(f"{'per-process CPU per control cycle':<52} {'µs':>10}")
    ctl = f["controller"]
    for name, us in f["per_cycle_us"].items():
        print(f"  {name:<50} {us:>10.1f}")
        if name == "posture_controller" and "callback_cpu_us" in ctl:
            core = ctl.get("core_cpu_us")
            callback = ctl["callback_cpu_us"]
            if core is not None:
                print(f"    {'core maths (ControlSession.step, median)':<48} {core:>10}")
                print(f"    {'message handling in the callback (median)':<48} {callback - core:>10}")
            else:
                print(f"    {'callback (thread CPU, median)':<48} {callback:>10}")
            print(f"    {'executor, DDS threads, rest (mean - median cb)':<48} "
                  f"{us - callback:>10.1f}")
        threads = f.get("threads_us", {}).get(name, {})
        if threads:
            print("      threads: " + ", ".join(f"{t} {v:.0f}" for t, v in threads.items()))
    if f["recorder_us_per_message"] is not None:
        print(f"  {'recorder per message received':<50} {f['recorder_us_per_message']:>10.1f}"
              f"   ({f['recorder_messages']} messages)")
    print("-" * 78)
    print(f"{'steps applying a command that answers the state':<52} {100 * answered:>9.2f}%"
          "   (target >= 99 %)")
    print(f"{'commands within one period (timing log)':<52} {100 * f['on_time']:>9.2f}%")
    c = f["late_clusters"]
    if c["clusters"]:
        print(f"{'runs of late answers; in the busiest 30 Hz phase':<52} {c['clusters']:>10}; "
              f"{c['at_30hz_phase']} (other tenths {c['other_bins_mean']:.0f} each)")
    for source, h in f.get("late_phases", {}).items():
        print(f"    {source:<20} lift {h['lift']:4.2f} at {h['busiest_ms']:5.1f} of "
              f"{h['interval_ms']:5.1f} ms: " + " ".join(f"{b:>4}" for b in h["bins"]))
    offsets = f.get("late_offsets", {})
    if offsets:
        first = next(iter(offsets.values()))
        print(f"    late share / base ({100 * first['base_late']:.1f} %) at the stamp's state k"
              " + d, d = " + " ".join(f"{d:>4}" for d in OFFSETS))
        for source, h in offsets.items():
            print(f"    {source:<20} ({h['events']:>4})" + " " * 22
                  + " ".join(f"{r:4.1f}" for r in h["late_over_base"]))
    print(f"{'steps, rate (Hz)':<52} {f['steps']:>10}, {f['rate_hz']:.1f}")
    print(f"{'overruns (re-based schedule)':<52} {f['overruns']:>10}   "
          f"({100 * f['overruns'] / steps:.2f} %, target <= 1 %)")
    print(f"{'brake episodes (command timeouts)':<52} {f['brakes']:>10}   (target 0)")
    lost = [v for v in f["lost"].values() if v is not None]
    print(f"{'messages lost by the recorder':<52} {sum(lost):>10}   (target 0; "
          + ", ".join(f"{t.rsplit('/', 1)[1]} {v}" for t, v in f["lost"].items() if v) + ")")
    print(f"{'warnings logged, exit codes':<52} {f['warnings']:>10}   {f['exit_codes']}")
    print(f"{'scheduling':<52} " + "; ".join(f"{n} {s}" for n, s in f["scheduling"].items()))
    if live_view:
        print(f"{'live view: messages to the client':<52} {f['viewer_messages']:>10}")
    print("=" * 78, flush=True)


def add_results(results: Results, runs: list[dict], live_view: bool) -> None:
    """The runs' figures: per run, and the worst run against the targets."""
    answered, overruns = [], []
    for k, f in enumerate(runs, 1):
        steps = max(f["steps"], 1)
        answered.append(100.0 * (1.0 - f["late"] / steps))
        overruns.append(100.0 * f["overruns"] / steps)
        results.add(f"run{k}.on_time_percent", answered[-1], "%",
                    label=f"run {k}: steps applying a command that answers the state", digits=4)
        results.add(f"run{k}.overruns_percent", overruns[-1], "%", label=f"run {k}: overruns")
        for name, us in f["per_cycle_us"].items():
            results.add(f"run{k}.cpu_us.{name}", us, "µs", label=f"run {k}: {name} CPU per control cycle")
    scope = ", live view" if live_view else ""
    results.add("on_time_percent", min(answered), "%",
                label=f"steps applying a command that answers the state, worst of {len(runs)} runs{scope}",
                target=">= 99", digits=4)
    results.add("overruns_percent", max(overruns), "%", label="overruns, worst run", target="<= 0.5")
    results.add("brakes", sum(f["brakes"] for f in runs), "", label="brake episodes, all runs", target="<= 0")
    results.add("lost", sum(v for f in runs for v in f["lost"].values() if v is not None), "",
                label="messages lost by the recorder, all runs", target="<= 0")


def main(argv=None) -> int:
    args = parse_args(argv)
    # one results file per way of starting the system, so the configurations sit side by side
    name = ("bench_system" + ("_defaults" if args.defaults else "")
            + ("_live_view" if args.live_view else "") + ("_subscribe_all" if args.subscribe_all else ""))
    results = Results(name, argv=None if argv is None else [sys.argv[0], *argv])
    runs = []
    root = args.out or Path(tempfile.mkdtemp(prefix="lwa4-bench-system-"))
    print(f"bench_system: {args.runs} x {args.seconds:g} s at 1 kHz realtime"
          + (", nodes with their defaults" if args.defaults else
             f", realtime_priority {args.priority} (loops) / {args.recorder_priority} (recorder)")
          + (", live view" if args.live_view else "")
          + (" subscribed to every channel" if args.subscribe_all else "")
          + (f", nodes from {args.tree}" if args.tree else "")
          + (f", overrides {args.overrides}" if args.overrides else "") + f"; output {root}",
          flush=True)
    for run in range(args.runs):
        out = root / f"run{run}"
        out.mkdir(parents=True, exist_ok=False)
        load_before = os.getloadavg()
        result = run_once(args, out)
        result["load_before"] = load_before
        (out / "figures.json").write_text(json.dumps(result, indent=2, default=str) + "\n")
        print(f"\nrun {run + 1} of {args.runs}")
        report(result, args.live_view)
        runs.append(result)
    add_results(results, runs, args.live_view)
    results.write()
    return 0


if __name__ == "__main__":
    sys.exit(main())
