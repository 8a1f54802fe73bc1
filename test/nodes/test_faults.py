"""Faults and bad inputs with real processes (docs/faults.md, the README's "Safety behaviour").

Each test starts the nodes it needs as real processes in their own process groups on this
run's private ROS_DOMAIN_ID (localhost only), waits with bounds and stops everything it
started (SIGINT, then SIGKILL), also on failure. Lockstep where only the sequence matters
(sim_arm restart, command burst, the demo); realtime where the fault is about wall time
(controller killed, human stalled, recorder killed). Times asserted are simulated times (the
joint-state stamps), never wall-clock performance.
"""

import math
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from ros_helpers import (RosProbe, domain_id, executable, group_alive, log_records,  # noqa: E402
                         node_lines, processes_with_env, ros_env, signal_group, sim_summary, start_node,
                         stop_process, wait_until)

from lwa4_posture_control.core.offline.experiment import PAPER_Q0, preset, run_experiment  # noqa: E402
from lwa4_posture_control.core.robot.model import ArmModel  # noqa: E402
from lwa4_posture_control.interface import (COMMANDS_TOPIC, JOINT_STATES_TOPIC,  # noqa: E402
                                            command_state_stamp)
from lwa4_posture_control.nodes.qos import stream_qos  # noqa: E402
from lwa4_posture_control.nodes.stamps import label_command, stamp_to_nanoseconds  # noqa: E402
from lwa4_posture_control.nodes import scheduling  # noqa: E402

JOINTS = [f"arm_{i}_joint" for i in range(1, 8)]
WAIT = 90.0                 # s: bound of every wait for a process to come up / react (a start under load takes tens of s)
COMMAND_TIMEOUT = 0.1       # s (simulated, realtime): sim_arm's default
RATE = 1000.0               # Hz: sim_arm's default state rate
MIN_BURST_STEPS = 200       # lockstep steps the malformed-command run covers at least
# The first command of a new episode (after a restart, or from a new controller) is the
# gravity torque of the posture it starts from, up to this fraction of each effort limit.
GRAVITY_CONTINUITY = 0.01


@pytest.fixture(scope="module")
def model():
    return ArmModel()


@pytest.fixture
def probe():
    with RosProbe(domain_id(), name="lwa4_faults_probe") as p:
        yield p


NORMAL_PRIORITY_NODES = ("sim_arm", "posture_controller", "recorder")


class Processes:
    """Processes started by one test; ``stop_all`` ends them in reverse order of start."""

    def __init__(self, tmp_path):
        self.tmp_path, self.started = tmp_path, []

    def start(self, name, params=None, log="", **kw):
        if name in NORMAL_PRIORITY_NODES:
            # the probe runs at normal priority in this process: next to the loops at their
            # SCHED_FIFO default a loaded machine starved it, and it missed the states and
            # commands these tests read (the first braked state seen 3-12 ms late)
            params = {"realtime_priority": scheduling.OFF, **(params or {})}
        proc = start_node(name, params, domain=domain_id(),
                          log_dir=self.tmp_path / (log or f"{name}{len(self.started)}"), **kw)
        self.started.append(proc)
        return proc

    def ready(self):
        """Wait (STARTUP_WAIT) until every process started so far is up; the tests' WAIT
        bounds then cover what they test, not the start-up on a loaded machine."""
        for proc in self.started:
            proc.wait_ready()

    def stop_all(self):
        for proc in reversed(self.started):
            stop_process(proc)
        left = [p.name for p in self.started if group_alive(p.pgid)]
        assert not left, f"process groups left running: {left}"


@pytest.fixture
def procs(tmp_path):
    p = Processes(tmp_path)
    try:
        yield p
    finally:
        p.stop_all()


def _ns(msg) -> int:
    return stamp_to_nanoseconds(msg.header.stamp)


def _warnings(proc) -> list[str]:
    return [m for level, _, m in log_records(proc.stderr + proc.stdout) if level in ("WARN", "ERROR")]


def _infos(proc) -> list[str]:
    return [m for level, _, m in log_records(proc.stderr + proc.stdout) if level == "INFO"]


def _diag(msg) -> dict:
    return dict(zip(msg.name, msg.position))


def _assert_gravity_continuous(tau, q, model, what):
    tau = np.asarray(tau)
    effort = model.limits.effort
    assert np.all(np.isfinite(tau)) and np.all(np.abs(tau) <= effort), (what, tau)
    jump = np.abs(tau - model.gravity_torque(np.asarray(q))) / effort
    assert jump.max() <= GRAVITY_CONTINUITY, (what, jump)


def _last_command_received_ns(sim) -> int:
    """Simulated time [ns] of sim_arm's newest brake warning: when it last received a valid
    command (``... (the last received at simulated t = <s> s): brakes engaged ...``)."""
    warnings = [w for w in _warnings(sim) if "brakes engaged" in w]
    assert warnings, sim.output()
    text = warnings[-1].split("the last received at simulated t = ", 1)[1].split(" s)", 1)[0]
    return round(float(text) * 1e9)


def _moving(states):
    return bool(states.messages) and any(abs(v) > 1e-6 for v in states.messages[-1].velocity)


# --------------------------------------------------------------------- controller killed

def test_controller_killed_arm_brakes_within_timeout_then_new_controller_resumes(probe, procs, model):
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray
    qos = stream_qos(1000)
    states = probe.subscribe(JOINT_STATES_TOPIC, JointState, qos)
    commands = probe.subscribe(COMMANDS_TOPIC, Float64MultiArray, qos)
    diagnostics = probe.subscribe("/posture_controller/diagnostics", JointState, qos)
    sim = procs.start("sim_arm", {"mode": "realtime", "command_timeout": COMMAND_TIMEOUT})
    first = procs.start("posture_controller", log="first")
    procs.ready()
    wait_until(lambda: _moving(states), WAIT, f"the controller moving the arm\n{sim.output()}\n"
               f"{first.output()}")
    commands.wait_for(300, WAIT, "the probe receiving the controller's commands")
    brakes = sim.stderr.count("brakes engaged")   # a loaded machine may have braked before
    signal_group(first, signal.SIGKILL)          # kill -9: no goodbye, no last message
    assert first.popen.wait(5) == -signal.SIGKILL
    wait_until(lambda: sim.stderr.count("brakes engaged") > brakes, 10,
               f"the brake warning\n{sim.output()}")

    def states_after_the_last_command():
        # The promise is about what sim_arm received: it holds the last valid command for
        # command_timeout of simulated time from when that command arrived, then brakes. Its
        # warning names that time. (Not the command's label: under load the last command
        # answers an older state, up to ~0.1 s older in one run.) The newest warning once the
        # arm stays braked is this loss's: a load-induced episode before the kill may precede it.
        log = sim.stderr
        if log.rfind("commands resumed") > log.rfind("brakes engaged"):
            return None
        received_ns = _last_command_received_ns(sim)
        by_stamp = {_ns(m): m for m in states.messages}
        after = [by_stamp[k] for k in sorted(by_stamp) if k > received_ns]
        braked = [m for m in after if not any(m.velocity) and not any(m.effort)]
        # the probe may lag sim_arm on a loaded machine: wait for some braked states to arrive
        return (received_ns, after, braked) if len(braked) >= 50 else None

    received_ns, after, braked = wait_until(states_after_the_last_command, 10, "braked states "
                                            f"at the probe (never braked?)\n{sim.output()}")
    # held while command_timeout has not passed since the receipt; the brakes engage in the
    # first cycle beyond it (+1 period) and show in the state published after it (+1 period).
    # Checked on every state the probe got, not on the first braked one it got: a loaded probe
    # may miss single states of the stream.
    timeout_ns = received_ns + round(COMMAND_TIMEOUT * 1e9)
    brake_by_ns = timeout_ns + round(2e9 / RATE)
    assert _ns(braked[0]) > timeout_ns, ("braked before the timeout", _ns(braked[0]) - received_ns)
    assert all(any(m.effort) for m in after if _ns(m) < _ns(braked[0])), "braked before the timeout"
    late = [m for m in after if _ns(m) > brake_by_ns]
    assert late and all(not any(m.velocity) and not any(m.effort) for m in late), \
        ("not braked within command_timeout + 2 periods", [_ns(m) for m in after[:5]])
    held = [m for m in after if _ns(m) >= _ns(braked[0])]
    assert all(not any(m.velocity) and not any(m.effort) for m in held)
    np.testing.assert_array_equal(np.array([m.position for m in held]),
                                  np.tile(held[0].position, (len(held), 1)))

    # a new controller takes over from the held posture: its first command is g(q_held)
    commands.clear()
    diagnostics.clear()
    resumes = sim.stderr.count("commands resumed")
    second = procs.start("posture_controller", log="second")
    second.wait_ready()
    wait_until(lambda: sim.stderr.count("commands resumed") > resumes, WAIT,
               f"control to resume\n{second.output()}\n{sim.output()}")
    wait_until(lambda: _moving(states), 10, "the arm moving again")
    diagnostics.wait_for(500, WAIT, f"diagnostics of the new controller\n{second.output()}")
    firsts = sorted(commands.messages, key=command_state_stamp)
    resumed = firsts[0]
    by_stamp = {_ns(m): m for m in states.messages}
    q = by_stamp.get(command_state_stamp(resumed), held[-1]).position
    _assert_gravity_continuous(resumed.data, q, model, "first command of the new controller")
    tip_errors = [_diag(m)["tip_error_norm"] for m in diagnostics.messages]
    assert max(tip_errors) < 0.005, max(tip_errors)   # its trajectory starts at the held tip

    code = stop_process(sim)  # first, so that it sees no second loss of commands
    assert code == 0, sim.output()
    counters = sim_summary(sim.stderr)
    assert counters["timeouts"] >= 1 and counters["rejected"] == 0, counters
    assert sum("brakes engaged" in w for w in _warnings(sim)) == counters["timeouts"]
    assert stop_process(second) == 0, second.output()


# --------------------------------------------------------------------- sim_arm restarted

def test_sim_arm_restart_controller_waits_warns_once_and_resumes_without_torque_spike(
        probe, procs, model, tmp_path):
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray
    qos = stream_qos(1000)
    states = probe.subscribe(JOINT_STATES_TOPIC, JointState, qos)
    commands = probe.subscribe(COMMANDS_TOPIC, Float64MultiArray, qos)
    controller = procs.start("posture_controller")
    controller.wait_ready()
    probe.wait_for_publishers(commands, 1, WAIT)   # so that none of the 500 commands is missed
    lockstep = {"mode": "lockstep", "command_timeout": 5.0, "wait_for_subscribers": 2}
    sim = procs.start("sim_arm", {**lockstep, "duration": 0.5}, log="sim_a")
    sim.wait_ready()
    assert sim.wait(60) == 0, sim.output() + controller.output()
    # sim_arm had every answer when it exited; the probe, another reader, may still be taking
    # them (CI once had 255 of 300 at this point): wait for them, then count exactly
    commands.wait_for(500, WAIT, f"commands of the first run at the probe\n{controller.output()}")
    before = len(commands)
    assert before == 500 and np.any(np.array(states.messages[-1].position) != PAPER_Q0)

    time.sleep(1.0)                               # no simulator: the controller waits
    assert controller.poll() is None, controller.output()
    assert len(commands) == before, "commands without joint states"

    q_restart = np.array(PAPER_Q0) + [0.3, 0.2, -0.2, -0.3, 0.2, 0.3, 0.1]
    log = tmp_path / "restart.npz"
    sim = procs.start("sim_arm", {**lockstep, "duration": 0.3, "initial_positions": q_restart.tolist(),
                                  "state_log": str(log)}, log="sim_b")
    sim.wait_ready()
    assert sim.wait(60) == 0, sim.output() + controller.output()
    commands.wait_for(before + 300, WAIT, f"commands (with the restart's) at the probe\n"
                                          f"{controller.output()}")
    assert len(commands) == before + 300
    counters = sim_summary(sim.stderr)
    assert counters["accepted"] == 300 and counters["timeouts"] == 0 and counters["rejected"] == 0
    after = commands.messages[before:]
    assert command_state_stamp(after[0]) == 0
    _assert_gravity_continuous(after[0].data, q_restart, model, "first command after the restart")
    # and the following ones stay close: no spike while the new episode starts
    taus = np.array([c.data for c in after[:50]])
    assert np.all(np.abs(taus) <= model.limits.effort)
    assert (np.abs(np.diff(taus, axis=0)) / model.limits.effort).max() < 0.01
    applied = np.load(log)["tau"]
    np.testing.assert_array_equal(applied[0], after[0].data)   # applied as sent: no clamping

    assert controller.poll() is None, controller.output()
    warnings = _warnings(controller)
    assert sum("time went back" in w for w in warnings) == 1, warnings
    assert len(warnings) == 1, warnings
    assert stop_process(controller) == 0, controller.output()


# --------------------------------------------------------------------- human stalls

def test_human_topic_stalls_and_returns_across_a_real_sim_arm(probe, procs, model):
    """human_publisher is frozen with SIGSTOP (its participant stays, nothing is published)
    and thawed with SIGCONT; sim_arm runs in realtime so that the stall lasts in simulated
    time."""
    from sensor_msgs.msg import JointState
    qos = stream_qos(1000)
    diagnostics = probe.subscribe("/posture_controller/diagnostics", JointState, qos)
    human_at = np.array([0.0, 1.0, 0.9])
    timeout = 0.5
    human = procs.start("human_publisher", {"mode": "fixed", "position": human_at.tolist(),
                                            "rate": 50.0})
    controller = procs.start("posture_controller", {"human_timeout": timeout,
                                                    "direction_time_constant": 0.1})
    sim = procs.start("sim_arm", {"mode": "realtime"})
    procs.ready()

    def latest():   # u and the tip of one cycle: the diagnostics carry both (layout)
        if not diagnostics.messages:
            return None
        d = diagnostics.messages[-1]
        values = _diag(d)
        u = np.array([values[f"force_direction_{axis}"] for axis in "xyz"])
        x = np.array([values[f"tip_{axis}"] for axis in "xyz"])
        return _ns(d) / 1e9, values["direction_from_human"], u, x

    def following():
        s = latest()
        if s is None or s[1] != 1.0:
            return False
        want = (human_at - s[3]) / np.linalg.norm(human_at - s[3])
        return float(s[2] @ want) > 0.999

    wait_until(following, WAIT, f"u toward the human\n{controller.output()}\n{sim.output()}")
    signal_group(human, signal.SIGSTOP)
    t_stop = latest()[0]
    wait_until(lambda: latest()[1] == 0.0, 10, "the fallback to default_direction")
    t_fallback = next(_ns(m) / 1e9 for m in diagnostics.messages
                      if _ns(m) / 1e9 > t_stop and _diag(m)["direction_from_human"] == 0.0)
    # not before human_timeout of silence (the last message may be 1/50 s before the stop);
    # t_stop is the newest stamp the probe had, which lags the system when the probe falls
    # behind its 3 kHz of messages (1.5 s once in a full-suite run): a generous upper bound
    # here, the exact timing is test/core/control/test_force_direction.py's
    assert timeout - 0.05 <= t_fallback - t_stop <= timeout + 3.0, t_fallback - t_stop
    wait_until(lambda: float(latest()[2] @ [1.0, 0.0, 0.0]) > 0.999, 10, "u = default_direction")
    signal_group(human, signal.SIGCONT)
    wait_until(following, 10, f"u toward the human again\n{controller.output()}")
    time.sleep(0.3)

    errors = [_diag(m)["tip_error_norm"] for m in diagnostics.messages if _ns(m) / 1e9 > 1.0]
    assert errors and max(errors) < 0.005, max(errors)   # u steers the self-motion only
    assert human.poll() is None and controller.poll() is None and sim.poll() is None
    warnings = _warnings(controller)
    # one stall: u falls back once; the contact monitor pauses too (its person input, position
    # and body points, may also go stale once more on a loaded machine: not what this tests)
    stall_warnings = ("falls back to default_direction", "no valid person input")
    assert sum(stall_warnings[0] in w for w in warnings) == 1, warnings
    assert sum(stall_warnings[1] in w for w in warnings) >= 1, warnings
    assert all(any(text in w for text in stall_warnings) for w in warnings), warnings
    assert sum("human position received" in i for i in _infos(controller)) == 2, controller.output()


# --------------------------------------------------------------------- malformed commands

def _malformed(i: int, stamp_ns: int | None):
    from std_msgs.msg import Float64MultiArray
    kind = i % 6
    data = [[], [0.0] * 6, [0.0] * 8, [math.nan] * 7, [0.0, 0.0, math.inf, 0.0, 0.0, 0.0, 0.0],
            [-math.inf, 1e300, 0.0, 0.0, 0.0, 0.0, math.nan]][kind]
    msg = Float64MultiArray(data=data)
    if stamp_ns is not None and i % 2:
        label_command(msg, stamp_ns, 7)   # labelled as an answer to the current state
    return msg


def test_burst_of_malformed_commands_is_rejected_and_does_not_change_the_motion(probe, procs,
                                                                               tmp_path):
    """Lockstep, so that 'unaffected' is exact: the states equal the offline run's.

    Every malformed command sim_arm receives is counted, also while sim_arm gets no CPU: the
    last ``stopped_part`` of the burst is sent while it is stopped (SIGSTOP), as a loaded
    machine may do to it for a while. (Its command queue used to be keep-last 1000, which overwrote untaken commands
    then: 1000 of 1200 counted.) The run is ended (SIGINT) only once sim_arm acknowledged the
    whole burst, so every command was received before the end; commands still queued then are
    checked and counted at exit."""
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray
    from rclpy.duration import Duration
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    total, batch = 1200, 20
    # Sent while sim_arm is stopped: fewer than Fast DDS's shared-memory port queue holds (512
    # messages by default), so that the stop itself does not make the middleware drop
    # deliveries to sim_arm.
    stopped_part = 400
    # The lockstep command timeout (wall time) is 30 s, not 5: under the flood a command of the
    # controller was delivered only after more than 5 s twice (timeouts 1 and stale 1: sim_arm
    # braked, then the late answer came), once with 600 commands sent during the stop and once
    # on an idle machine with 400, before the stop (at simulated 0.475 s). A reliable sample
    # the middleware dropped is resent after a heartbeat (Fast DDS: 3 s by default) or later.
    # That recovery time is not what this test examines (counting, and the motion unchanged);
    # lockstep has no deadline, and a dead controller is the controller-killed test's.
    lockstep_timeout = 30.0
    states = probe.subscribe(JOINT_STATES_TOPIC, JointState, stream_qos(1000))
    bad = probe.publisher(COMMANDS_TOPIC, Float64MultiArray,
                          QoSProfile(depth=total, reliability=ReliabilityPolicy.RELIABLE))
    log = tmp_path / "burst.npz"
    controller = procs.start("posture_controller")
    sim = procs.start("sim_arm", {"mode": "lockstep", "state_log": str(log),
                                  "command_timeout": lockstep_timeout, "wait_for_subscribers": 2})
    procs.ready()
    probe.wait_for_subscribers(bad, 1, WAIT)      # sim_arm
    states.wait_for(10, WAIT, f"the run to start\n{sim.output()}")
    sent = 0
    try:
        while sent < total:                       # bursts of 20 back to back, ~2 kHz on average
            if sent == total - stopped_part:
                signal_group(sim, signal.SIGSTOP)   # starved: nothing is taken meanwhile
            stamp = _ns(states.messages[-1])
            for _ in range(batch):
                bad.publish(_malformed(sent, stamp))
                sent += 1
            time.sleep(0.01)
    finally:
        signal_group(sim, signal.SIGCONT)
    # Fast DDS acknowledges on its writer's heartbeat: this can take a few seconds
    assert bad.wait_for_all_acked(Duration(seconds=WAIT)), \
        f"sim_arm did not acknowledge the burst within {WAIT} s\n{sim.output()}"
    assert sim.poll() is None, sim.output()
    # enough motion to compare with the offline run: how far lockstep got during the burst
    # depends on the CPU it had (98 steps once under load), so wait for it, not for the clock
    wait_until(lambda: _ns(states.messages[-1]) >= MIN_BURST_STEPS * 1_000_000, WAIT,
               f"{MIN_BURST_STEPS} lockstep steps\n{sim.output()}")
    signal_group(sim, signal.SIGINT)
    assert sim.wait(90) == 0, sim.output() + controller.output()
    counters = sim_summary(sim.stderr)
    assert counters["rejected"] == total, counters
    assert counters["accepted"] == counters["steps"] >= MIN_BURST_STEPS, counters
    assert counters["stale"] == 0 and counters["timeouts"] == 0, counters
    warned = [w for w in _warnings(sim) if "rejected command" in w]
    # rate-limited (one per 2 s); the run lasts until the acknowledgement, at most ~WAIT s
    assert 1 <= len(warned) <= 30, warned
    assert set(_warnings(sim)) <= set(warned), _warnings(sim)
    q = np.load(log)["q"]
    assert len(q) == counters["steps"], (len(q), counters)
    offline = run_experiment(preset("default", duration=len(q) / 1000.0))
    assert q.shape == offline["q"].shape
    assert np.abs(q - offline["q"]).max() <= 1e-9
    # it did move, so the comparison above means something: at least as far as the offline run
    # moves in the MIN_BURST_STEPS it was given (the path starts at rest with a quintic ramp,
    # so a run ended right after them moves less than 1e-4 rad)
    moved_at_least = np.abs(offline["q"][MIN_BURST_STEPS - 1] - offline["q"][0]).max()
    assert moved_at_least > 1e3 * 1e-9
    assert np.abs(q[-1] - q[0]).max() >= moved_at_least


# --------------------------------------------------------------------- recorder killed

def test_recorder_killed_then_restarted_first_bag_readable_up_to_the_kill(probe, procs, tmp_path):
    from lwa4_posture_control.analysis.bag import read_bag
    from sensor_msgs.msg import JointState
    import json
    states = probe.subscribe(JOINT_STATES_TOPIC, JointState, stream_qos(1000))
    first_bag, second_bag = tmp_path / "first", tmp_path / "second"
    topics = ["/joint_states", "/effort_controller/commands", "/posture_controller/diagnostics"]
    sim = procs.start("sim_arm", {"mode": "realtime"})
    procs.start("posture_controller")
    first = procs.start("recorder", {"output": str(first_bag), "topics": topics}, log="rec1")
    procs.ready()
    wait_until(lambda: _moving(states), WAIT, f"the arm moving\n{sim.output()}")
    # subscribed is not yet receiving on a loaded machine (discovery): wait for every topic's
    # first message, then for flushed data on disk
    wait_until(lambda: all(f"first message on {t}" in first.stderr for t in topics), WAIT,
               f"the recorder receiving every topic\n{first.output()}")

    from lwa4_posture_control.nodes.recorder import received_counts as flushed

    # flushed, not just received: a second of states and some commands on disk (an event of the
    # recorder, not a sleep, so a lagging recorder on a loaded machine just takes longer)
    wait_until(lambda: flushed(first_bag).get("/joint_states", 0) >= 1000
               and flushed(first_bag).get("/effort_controller/commands", 0) > 100, WAIT,
               f"the first recorder flushing data\n{first.output()}")
    before_kill = flushed(first_bag)
    signal_group(first, signal.SIGKILL)
    assert first.popen.wait(5) == -signal.SIGKILL
    second = procs.start("recorder", {"output": str(second_bag), "topics": topics}, log="rec2")
    second.wait_ready()
    wait_until(lambda: all(f"first message on {t}" in second.stderr for t in topics), WAIT,
               f"the second recorder receiving every topic\n{second.output()}")
    wait_until(lambda: flushed(second_bag).get("/joint_states", 0) >= 1000, WAIT,
               f"the second recorder flushing data\n{second.output()}")
    assert stop_process(second) == 0, second.output()

    def contiguous_states(contents):
        stamps = np.array(sorted(_ns(m) for m in contents.messages("/joint_states")))
        assert stamps.size > 500, ({t: r.count for t, r in contents.topics.items()},
                                   contents.warnings)
        # DDS may skip a few samples while the subscription is being matched: count from
        # 0.1 s into the bag on
        steady = stamps[stamps >= stamps[0] + 100_000_000]
        gaps = np.diff(steady) // 1_000_000 - 1
        assert not gaps.any(), f"{gaps.sum()} joint states missing inside the bag"
        return stamps

    killed = read_bag(first_bag, decode=("/joint_states",))
    assert killed.reader == "mcap-stream" and killed.warnings, killed.warnings
    stamps = contiguous_states(killed)
    # everything the recorder had flushed before the kill is in the bag (what it received in
    # the last flush period, 0.5 s, may be lost: the promise of nodes/recorder.py)
    for topic in topics:
        assert killed.topics[topic].count >= before_kill[topic], (topic, before_kill)
    assert stamps.size >= before_kill["/joint_states"]

    closed = read_bag(second_bag, decode=("/joint_states",))
    assert closed.reader == "rosbags" and not closed.warnings, closed.warnings
    contiguous_states(closed)
    counts = json.loads((second_bag / "recorder_counts.json").read_text())
    for topic in topics:
        assert counts["topics"][topic]["received"] == closed.topics[topic].count, topic
    assert sim.poll() is None, "sim_arm must not notice the recorders"


# --------------------------------------------------------------------- bad start-up parameters

def _urdf_without_arm_joints(tmp_path) -> Path:
    """A loadable URDF with the arm's base and tip frames but none of its joints."""
    urdf = tmp_path / "other.urdf"
    urdf.write_text(
        '<robot name="other"><link name="arm_base_link"/><link name="l1"><inertial>'
        '<mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/>'
        '</inertial></link><link name="arm_ee_link"/>'
        '<joint name="gripper_joint" type="revolute"><parent link="arm_base_link"/>'
        '<child link="l1"/><axis xyz="0 0 1"/>'
        '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
        '<joint name="tip" type="fixed"><parent link="l1"/><child link="arm_ee_link"/>'
        '<origin xyz="0 0 0.3"/></joint></robot>')
    return urdf


# (node, parameters, parameter named, text of the accepted values). Cases already covered by
# another node's own test file are not repeated here: test_posture_controller.py (kp < 0,
# unknown objective, kv of the wrong type, joints) and test_human_publisher.py (rate 0, mode,
# position, radii).
BAD_PARAMETERS = {
    "sim_rate_0": ("sim_arm", {"rate": 0.0}, "rate", "> 0"),
    "sim_mode": ("sim_arm", {"mode": "fast"}, "mode", "realtime, lockstep"),
    "sim_urdf_missing": ("sim_arm", {"robot_description_file": "/nonexistent/arm.urdf"},
                         "robot_description_file", "URDF"),
    "sim_urdf_without_joints": ("sim_arm", {"robot_description_file": "{other_urdf}"},
                                "joints", "gripper_joint"),
    "sim_joints": ("sim_arm", {"joints": ["arm_1_joint", "gripper_joint"]}, "joints", "arm_7_joint"),
    "sim_initial_positions": ("sim_arm", {"initial_positions": [0.0, 0.1]}, "initial_positions",
                              "7 finite numbers"),
    "sim_physics_dt": ("sim_arm", {"physics_dt": 0.0003}, "physics_dt", "divisor of 1/rate"),
    "sim_cpu_latency": ("sim_arm", {"cpu_dma_latency": -2}, "cpu_dma_latency", ">= -1"),
    "controller_kn_negative": ("posture_controller", {"kn": -1.0}, "kn", ">= 0"),
    "controller_cpu_latency": ("posture_controller", {"cpu_dma_latency": 1.5}, "cpu_dma_latency",
                               "type integer"),
    "controller_urdf_missing": ("posture_controller",
                                {"robot_description_file": "/nonexistent/arm.urdf"},
                                "robot_description_file", "URDF"),
    "controller_urdf_without_joints": ("posture_controller",
                                       {"robot_description_file": "{other_urdf}"},
                                       "joints", "gripper_joint"),
    "human_period_0": ("human_publisher", {"period": 0.0}, "period", "> 0"),
    "recorder_flush_period_0": ("recorder", {"flush_period": 0.0, "output": "{bag}"},
                                "flush_period", "> 0"),
    "recorder_topics_relative": ("recorder", {"topics": ["joint_states"], "output": "{bag}"},
                                 "topics", "absolute names"),
}


@pytest.fixture(scope="module")
def bad_startups(tmp_path_factory):
    """Every case of BAD_PARAMETERS started at once (they only parse and exit)."""
    root = tmp_path_factory.mktemp("bad_parameters")
    other = _urdf_without_arm_joints(root)
    started = {}
    try:
        for case, (node, params, _, _) in BAD_PARAMETERS.items():
            values = {k: (v.format(other_urdf=other, bag=root / case / "bag")
                          if isinstance(v, str) else v) for k, v in params.items()}
            started[case] = start_node(node, values, domain=domain_id(), log_dir=root / case)
        results = {}
        for case, proc in started.items():
            results[case] = (proc.wait(120), proc)
        yield root, results
    finally:
        for proc in started.values():
            stop_process(proc)


@pytest.mark.parametrize("case", list(BAD_PARAMETERS))
def test_bad_startup_parameter_exits_2_with_one_line_and_nothing_started(bad_startups, case):
    root, results = bad_startups
    node, _, parameter, accepted = BAD_PARAMETERS[case]
    code, proc = results[case]
    lines = node_lines(proc.stderr)   # Fast DDS may add its own (ros_helpers.node_lines)
    assert code == 2, proc.output()
    assert len(lines) == 1 and not node_lines(proc.stdout), proc.output()   # no start-up log line
    line = lines[0]
    assert line.startswith(f"{node}: error: parameter {parameter}: "), line
    assert "; accepted: " in line and accepted in line.split("; accepted: ", 1)[1], line
    assert "Traceback" not in proc.stderr
    assert not group_alive(proc.pgid)
    assert not (root / case / "bag").exists(), "the recorder created its bag anyway"


# --------------------------------------------------------------------- person close to the arm

# Warnings a demo run may log (node -> substrings); anything else fails the test. A person
# walking past the tip at 0.25 m triggers none of the controller's documented warnings
# (too-close positions are below min_human_distance = 0.05 m; the walk never stops, so u
# never falls back). Empty sets: the list is explicit, not a blanket filter.
ALLOWED_DEMO_WARNINGS = {
    "sim_arm": (),
    "posture_controller": (),
    "human_publisher": (),
    "recorder": (),
}
APPROACH = {"period": 10.0, "phase": 0.44, "approach_phase": 0.5}   # closest at t = 0.6 s
DEMO_DURATION = 2.0   # s: room for the checks after the controller's first person message


def test_demo_with_a_person_walking_close_to_the_arm(tmp_path, model):
    from lwa4_posture_control.analysis.bag import load_run
    out = tmp_path / "demo"
    marker = uuid.uuid4().hex
    argv = [executable("lwa4"), "demo", "--duration", str(DEMO_DURATION), "--out", str(out),
            "--no-analysis",
            *(f"--set=human_publisher.{k}={v!r}" for k, v in APPROACH.items())]
    result = subprocess.run(argv, env=ros_env(domain_id(), {"LWA4_TEST_FAULTS_MARKER": marker}),
                            capture_output=True, text=True, timeout=240, stdin=subprocess.DEVNULL,
                            cwd=tmp_path)
    wait_until(lambda: not processes_with_env("LWA4_TEST_FAULTS_MARKER", marker), 5,
               "no processes left from lwa4 demo")
    assert result.returncode == 0, result.stdout + result.stderr

    runs = {}
    for objective in ("minimize_force", "maximize_force"):
        logs = out / objective / "logs"
        for node, allowed in ALLOWED_DEMO_WARNINGS.items():
            text = (logs / f"{node}.log").read_text(errors="replace")
            unexpected = [m for level, _, m in log_records(text) if level in ("WARN", "ERROR")
                          and not any(a in m for a in allowed)]
            assert not unexpected, (objective, node, unexpected)
            assert "Traceback" not in text, (objective, node)
        run = load_run(out / objective / "bag", model.joint_names)
        steps = int(DEMO_DURATION * 1000)
        for series in (run.q, run.tip, run.force_direction, run.diagnostics):
            assert len(series) == steps, (objective, len(series))   # nothing lost by the recorder
        tip_at = dict(zip(run.tip.stamp_ns.tolist(), run.tip.values))
        u_at = dict(zip(run.force_direction.stamp_ns.tolist(), run.force_direction.values))
        # the person's positions are stamped in simulated time (use_sim_time): pair each with
        # the controller's tip and u of the same cycle
        pairs = [(s, h, tip_at[s], u_at[s]) for s, h in zip(run.human.stamp_ns.tolist(),
                                                             run.human.values)
                 if s in tip_at and s in u_at]
        assert len(pairs) > 20, len(pairs)
        distance = np.array([np.linalg.norm(h - x) for _, h, x, _ in pairs])
        assert distance.min() < 0.3, distance.min()           # the person passed close
        # The demo's start gate: sim_arm starts once the controller has human_publisher's
        # t = 0 sample, so u comes from the person from the first cycle (before the gate, under
        # load the controller got the person ~0.4 s simulated after the recorder did, u still
        # pointing away); u then turns from default_direction with its 0.1 s filter.
        names = run.diagnostic_names
        diag = run.diagnostics.values
        first = int(run.diagnostics.stamp_ns[0])
        assert first == 0 and diag[0, names.index("direction_from_human")] == 1.0, (
            f"the controller did not have the person at the first cycle ({objective}, first "
            f"diagnostics at {first / 1e9} s)")
        toward = np.array([float(u @ ((h - x) / np.linalg.norm(h - x))) for s, h, x, u in pairs
                           if s > first + 0.4e9])
        # u keeps following, within the lag of its 0.1 s filter while the person walks past
        assert toward.min() > math.cos(math.radians(30)), toward.min()
        assert np.median(toward) > math.cos(math.radians(10)), np.median(toward)
        assert np.all(diag[run.diagnostics.stamp_ns >= first,
                           names.index("direction_from_human")] == 1.0)
        assert np.all(np.isfinite(diag))
        runs[objective] = (run, first)
    # The objective keeps working. f = u'JJ'u is the inverse squared force transmission ratio
    # (core/control/objectives.py): minimize_force ASCENDS it, maximize_force descends it. u changes
    # with the walking person, so the self-motion's effect is measured at frozen u: the change
    # of f(q, u(t)) over the next 20 ms of the run's own motion.
    def rates(run, first):
        q, u = run.q.values, run.force_direction.values
        assert np.array_equal(run.q.stamp_ns, run.force_direction.stamp_ns)

        def f(k, at):
            J = model.state(q[k], np.zeros(7)).J
            return float(u[at] @ J @ J.T @ u[at])
        begin = int(np.searchsorted(run.q.stamp_ns, first + 400_000_000))
        return np.array([(f(k + 20, k) - f(k, k)) / 0.02 for k in range(begin, len(q) - 20, 20)])
    up, down = (rates(*runs["minimize_force"]), rates(*runs["maximize_force"]))
    assert up.mean() > 0 > down.mean(), (up, down)
    assert np.mean(up > 0) >= 0.8 and np.mean(down < 0) >= 0.8, (up, down)
