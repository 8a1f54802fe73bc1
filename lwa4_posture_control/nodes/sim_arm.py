"""``sim_arm``: the simulated arm behind the ros2_control-style effort interface.

The arm is the ``robot`` parameter's (default ``lwa4d``; nodes/robot_parameter.py); its
``joints`` and ``initial_positions`` are parameters of their own (the LWA4D's by default,
``RobotDescription.node_parameters("sim_arm")`` for another arm). /robot_description is the
model's URDF with the robot description as an XML comment, so a recorded run names its robot.

Subscribes ``/effort_controller/commands`` (Float64MultiArray, one torque per joint in the
``joints`` order, matched to the model by name), integrates ``core.robot.simulator.ArmSimulator``
and publishes ``/joint_states`` (effort = applied torque after saturation), ``/clock`` (the
simulated time) and ``/robot_description`` (transient-local). No dynamics code here.

Modes (parameter ``mode``):

- ``realtime``: a dedicated loop on absolute wall-clock deadlines (``time.perf_counter`` and
  ``sleep``, no executor). At deadline k+1 it takes every queued command, steps the model from
  state k to k+1 with the latest valid one (zero-order hold) and publishes state k+1. A command
  that answers state k in time is therefore applied exactly as in lockstep; ``late`` counts
  the cycles where the applied command answered an older state.
- ``lockstep``: publish state k, wait (wait set, no polling) for the command answering it
  (``state_stamp:`` label equal to state k's stamp, or unlabeled), then advance one control
  period. Stale labels are ignored and counted. Same inputs -> the same trajectory bit for bit,
  equal to ``core.offline.experiment.run_experiment``.

Command timeout (``command_timeout``; simulated time in realtime, wall time in lockstep): the
brakes hold the arm (``sim.brake()``) and a warning is logged once per loss; lockstep
re-publishes the held state every ``command_timeout`` so that a new controller can answer it.
Valid commands release the brakes. Malformed commands (wrong length, non-finite) are rejected
with a rate-limited warning and counted: the command queue is keep-all, so none is overwritten
while this process waits for the CPU, and what is still queued at exit is checked too.
``duration`` > 0: exit 0 after that much simulated time; the node publishes states
k = 0 .. duration·rate − 1 (as many as the offline log rows).
Before exiting (duration reached or a signal) it lingers up to ``EXIT_FLUSH_TIMEOUT_S`` for the
reliable subscribers (e.g. the recorder) to acknowledge the last states and clocks.
``state_log`` (non-empty path): write ``t``, ``q``, ``qd``, ``tau`` (applied over [t_k, t_k+1]),
``joint_names`` to that .npz at exit, one row per control step (the offline log layout); in
realtime also ``publish_wall`` and ``command_latency`` per step (see ``_timing_arrays``).
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from rclpy.duration import Duration
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String

from ..core.robot.simulator import ArmSimulator, physics_substeps
from ..errors import InvalidInput
from ..interface import (CLOCK_TOPIC, COMMANDS_TOPIC, JOINT_STATES_TOPIC, ROBOT_DESCRIPTION_TOPIC,
                         labels_state_stamp)
from ..progress import PROGRESS_PREFIX
from . import cpu_latency, robot_parameter, scheduling, timer_slack
from .parameters import StartupError, declare
from .qos import latched_qos, stream_qos
from .serialized import SerializedMessage, fill_joint_state, parse_command, publish_call
from .spin import run_node, warm_up_kernels

NODE_NAME = "sim_arm"
MODES = ("realtime", "lockstep")

# A realtime loop more than this many periods behind its deadline re-bases its schedule on
# the current time (as ros2_control's controller manager does after an overrun) instead of
# publishing the missed states in a burst: of a burst the controller can answer only the
# newest state, so the others would be applied late. Each re-base counts as an overrun.
MAX_CATCH_UP_PERIODS = 0.5
# At exit, how long to wait for the subscribers to acknowledge the last states (s, wall).
EXIT_FLUSH_TIMEOUT_S = 0.5
DRAIN_LIMIT = 100_000        # commands checked at exit at most (a bound, if a publisher keeps on)


@dataclass(frozen=True)
class Settings:
    mode: str
    rate: float
    physics_dt: float
    urdf_path: Path
    initial_positions: np.ndarray   # model joint order [rad]
    command_timeout: float
    joints: list                    # command/state joint order
    to_model: np.ndarray            # tau_model = command[to_model]
    friction: float | list
    duration: float
    state_log: str
    wait_for_subscribers: int
    wait_for_clock_subscribers: int = 0
    cpu_dma_latency: int = 0
    progress_period: float = 0.0    # wall s between "progress:" lines on stdout (0 = none)
    realtime_priority: int = 0      # SCHED_FIFO priority of the process (0 = normal)
    cpu_affinity: tuple = ()        # CPUs of every thread of the process (() = every CPU)
    robot_description: str = ""     # what /robot_description carries (the URDF, robot annotated)

    @property
    def steps(self) -> int:
        """Control steps until ``duration`` (0 = forever)."""
        return int(round(self.duration * self.rate))


def read_settings(params: dict):
    """Check the schema-validated parameters against each other and the robot model; returns
    (Settings, ArmModel). Raises StartupError."""
    rate, physics_dt = params["rate"], params["physics_dt"]
    try:
        physics_substeps(1.0 / rate, physics_dt)
    except InvalidInput:
        raise StartupError("physics_dt", f"{physics_dt} s does not divide the control "
                           f"period 1/rate = {1.0 / rate} s", "a divisor of 1/rate (s)") from None
    robot, model = robot_parameter.load_arm(params)
    urdf_path = robot.model_file

    joints = params["joints"]
    accepted_joints = "the URDF's joints in any order: " + ", ".join(model.joint_names)
    missing = [name for name in joints if name not in model.joint_names]
    if missing:
        raise StartupError("joints", f"not in {urdf_path.name}: {', '.join(missing)}",
                           accepted_joints)
    if len(joints) != model.n:
        raise StartupError("joints", f"{len(joints)} joints given, the model has {model.n}",
                           accepted_joints)
    to_model = np.array([joints.index(name) for name in model.joint_names])
    q0 = np.array(params["initial_positions"])
    if q0.size != model.n:
        raise StartupError("initial_positions", f"has {q0.size} values, expected {model.n}",
                           f"{model.n} finite numbers (rad, joints order)")
    friction = params["friction"]
    if len(friction) not in (1, model.n):
        raise StartupError("friction", f"has {len(friction)} values, expected 1 or {model.n}",
                           f"1 or {model.n} numbers >= 0 (N·m·s/rad; one for every joint, or one "
                           "per joint in the joints order)")
    friction = friction[0] if len(friction) == 1 else np.array(friction)[to_model].tolist()
    settings = Settings(params["mode"], rate, physics_dt, urdf_path, q0[to_model],
                        params["command_timeout"], joints, to_model, friction, params["duration"],
                        params["state_log"], params["wait_for_subscribers"],
                        params["wait_for_clock_subscribers"], params["cpu_dma_latency"],
                        params["progress_period"], params["realtime_priority"],
                        tuple(params["cpu_affinity"]), robot.annotated_urdf())
    return settings, model


class Counters:
    """What happened to the commands; logged at exit."""

    __slots__ = ("accepted", "rejected", "stale", "timeouts", "late", "overruns", "steps")

    def __init__(self):
        for name in self.__slots__:
            setattr(self, name, 0)

    def summary(self) -> str:
        return ", ".join(f"{name} {getattr(self, name)}" for name in self.__slots__)


def command_qos():
    """Reliable, keep-all: every command the middleware receives stays queued until sim_arm
    takes (and counts) it; a full queue makes the writer resend rather than a sample vanish."""
    return QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)


class CommandInbox:
    """The command subscription read without an executor: a reusable wait set and direct
    takes (an rclpy executor rebuilds its wait set and a task per message: a large part of a
    1 kHz period). Commands are
    taken serialized and read by ``serialized.parse_command`` (labels, data view); anything
    it cannot read is deserialized by rclpy (a message that is not even that is counted as
    rejected by the caller)."""

    def __init__(self, node, qos):
        self._type = Float64MultiArray
        self._parse, self._deserialize = parse_command, deserialize_message
        self.subscription = node.create_subscription(Float64MultiArray, COMMANDS_TOPIC,
                                                     lambda msg: None, qos, raw=True)
        self._handle = self.subscription.handle
        self._wait_set = _rclpy.WaitSet(1, 0, 0, 0, 0, 0, node.context.handle)

    def wait(self, timeout_s: float) -> None:
        """Block until a command is queued or ``timeout_s`` passed."""
        ws = self._wait_set
        ws.clear_entities()
        ws.add_subscription(self._handle)
        ws.wait(max(0, int(timeout_s * 1e9)))

    def take(self):
        """The next queued command as (data, state stamp ns or None), () for a message that
        cannot be read at all, or None when nothing is queued."""
        taken = self._handle.take_message(self._type, True)
        if taken is None:
            return None
        parsed = self._parse(taken[0])
        if parsed is None:
            try:
                msg = self._deserialize(taken[0], self._type)
            except Exception:   # not a Float64MultiArray
                return ()
            parsed = [dim.label for dim in msg.layout.dim], msg.data
        labels, data = parsed
        return data, labels_state_stamp(labels)


class SimArm(Node):
    """The node (module docstring): parameters, the loops, the exit summary."""

    def __init__(self):
        super().__init__(NODE_NAME)
        params = declare(self, NODE_NAME)
        self.settings, self.model = read_settings(params)
        s = self.settings
        warm_up_kernels(self)
        self.sim = ArmSimulator(self.model, s.initial_positions, dt=s.physics_dt,
                                friction=s.friction)
        self.sim.brake()   # held (at rest) until the first valid command
        self.n = self.model.n
        self.period = 1.0 / s.rate
        self.counters = Counters()
        self.k = 0
        self._from_model = np.argsort(s.to_model)  # joints-order view of a model-order vector
        self._zeros = np.zeros(self.n)
        self._tau = self._zeros             # latest valid command, model order
        self._tau_stamp = None              # stamp (ns) it answers; None = unlabeled
        self._lost = True                   # no valid command yet / since the timeout
        self._ever_commanded = False
        self._log = [] if s.state_log else None
        self._progress_due = 0.0            # perf_counter of the next progress line

        self.state_pub = self.create_publisher(JointState, JOINT_STATES_TOPIC,
                                               stream_qos())
        self.clock_pub = self.create_publisher(Clock, CLOCK_TOPIC, stream_qos())
        self.description_pub = self.create_publisher(String, ROBOT_DESCRIPTION_TOPIC,
                                                     latched_qos())
        # keep-all: a command the middleware received is kept until taken and counted;
        # keep-last 1000 overwrote untaken ones while this process was starved
        self.inbox = CommandInbox(self, command_qos())
        # serialized templates (nodes/serialized.py): patched in place, no conversion per publish
        state = JointState()
        state.header.frame_id = ""
        state.name = list(s.joints)
        self._state_msg = SerializedMessage(state, fill_joint_state, (self.n,) * 3)
        self._clock_msg = SerializedMessage(Clock(), lambda msg, runs: None, (),
                                            stamp_of=lambda msg: msg.clock)
        self._send_state = publish_call(self.state_pub, self._state_msg)
        self._send_clock = publish_call(self.clock_pub, self._clock_msg)
        self.cpu_latency = cpu_latency.hold(self, s.cpu_dma_latency)   # last: nothing half-starts
        # after every DDS entity (and its threads) exists, so all of them get the priority
        self.priority = scheduling.hold(self, s.realtime_priority, why_off=(
            "lockstep: no deadline to keep" if s.mode == "lockstep" else ""))
        self.affinity = scheduling.hold_affinity(self, s.cpu_affinity)
        self.description_pub.publish(String(data=s.robot_description or s.urdf_path.read_text()))
        self.get_logger().info(
            f"{s.mode} at {s.rate:g} Hz, physics dt {s.physics_dt:g} s, command timeout "
            f"{s.command_timeout:g} s ({'wall' if s.mode == 'lockstep' else 'simulated'} time)"
            + (f", duration {s.duration:g} s" if s.duration else "")
            + f"; waiting for commands on {COMMANDS_TOPIC}")

    # ------------------------------------------------------------------ helpers
    def stamp_ns(self, k: int) -> int:
        return int(round(k * 1e9 / self.settings.rate))

    def publish_state(self) -> None:
        sec, nanosec = divmod(self.stamp_ns(self.k), 1_000_000_000)
        state, clock = self._state_msg, self._clock_msg
        position, velocity, effort = state.runs
        order = self._from_model
        np.take(self.sim.q, order, out=position)
        np.take(self.sim.qd, order, out=velocity)
        np.take(self._zeros if self.sim.braked else self.sim.tau_applied, order, out=effort)
        state.set_stamp(sec, nanosec)
        self._send_state(state.payload())
        clock.set_stamp(sec, nanosec)
        self._send_clock(clock.payload())

    def validate(self, command):
        """Model-order torques of a valid command (``CommandInbox.take``), else None
        (counted, warned)."""
        if not command:
            self.counters.rejected += 1
            self.get_logger().warning("rejected command: not a std_msgs/Float64MultiArray "
                                      f"({self.counters.rejected} rejected so far)",
                                      throttle_duration_sec=2.0)
            return None
        data = command[0]
        if type(data) is not np.ndarray:       # rclpy's array.array (the fallback path)
            data = np.frombuffer(data, dtype=float) if len(data) else np.empty(0)
        if data.size != self.n:
            reason = f"{data.size} values, expected {self.n} ({', '.join(self.settings.joints)})"
        elif not np.isfinite(data).all():
            reason = "non-finite values"
        else:
            return data[self.settings.to_model]
        self.counters.rejected += 1
        self.get_logger().warning(f"rejected command: {reason} ({self.counters.rejected} "
                                  "rejected so far)", throttle_duration_sec=2.0)
        return None

    def commands_resumed(self) -> None:
        if self._lost:
            self._lost = False
            if self.sim.braked:
                self.sim.release()
            self.get_logger().info("commands received" if not self._ever_commanded
                                   else "commands resumed: brakes released")
            self._ever_commanded = True

    def commands_lost(self, last_command_t: float) -> None:
        """Brakes on; the warning names the simulated time [s] at which the last valid
        command was received (the arm's state then), what ``command_timeout`` counts from."""
        if not self._lost:
            self._lost = True
            self.counters.timeouts += 1
            self.get_logger().warning(
                f"no valid command for {self.settings.command_timeout:g} s (the last received "
                f"at simulated t = {last_command_t:.6f} s): brakes engaged, holding the arm "
                "until commands return")
        if not self.sim.braked:
            self.sim.brake()

    def advance(self, tau) -> None:
        q, qd = self.sim.q, self.sim.qd   # the simulator rebinds, never mutates, them
        self.sim.step(tau, self.period)
        if self._log is not None:
            self._log.append((self.stamp_ns(self.k) / 1e9, q, qd,
                              self._zeros if self.sim.braked else self.sim.tau_applied))
        self.k += 1
        self.counters.steps += 1
        if self.settings.progress_period and time.perf_counter() >= self._progress_due:
            self.print_progress()

    def print_progress(self) -> None:
        """``progress: <simulated s>`` on stdout (not the ROS log, so not in a bag), for a
        parent process such as ``lwa4 demo`` to show; at most every ``progress_period``."""
        self._progress_due = time.perf_counter() + self.settings.progress_period
        try:
            print(f"{PROGRESS_PREFIX}{self.k * self.period:.3f}", flush=True)
        except (OSError, ValueError):   # stdout closed: stop reporting
            self._progress_due = float("inf")

    def finished(self) -> bool:
        steps = self.settings.steps
        return steps > 0 and self.k >= steps

    # ------------------------------------------------------------------ loops
    def run(self, stop) -> int:
        if not self._wait_for_subscribers(stop):
            return 0
        if self.settings.mode == "lockstep":
            self._run_lockstep(stop)
        else:
            self._run_realtime(stop)
        if self.finished():
            self.get_logger().info(f"duration {self.settings.duration:g} s reached")
        self.flush_publishers()
        self.drain_commands()
        return 0

    def drain_commands(self) -> None:
        """Before the summary: check what is still queued (it arrived after the last step
        or during the linger), so every malformed command received is counted. Nothing
        more is applied. Bounded, in case a publisher keeps sending."""
        for _ in range(DRAIN_LIMIT):
            msg = self.inbox.take()
            if msg is None:
                return
            self.validate(msg)

    def flush_publishers(self) -> None:
        """Before exit: give reliable readers, e.g. a slower recorder, a bounded moment to
        receive the last states; destroying the writers at once drops the samples still
        in flight or unrepaired. Readers acknowledge on the writer's heartbeat (0.1 s with
        the package's profile, nodes/dds_profile.py; 3 s with Fast DDS's default, when the
        bound ends it first): a linger, not a guarantee."""
        deadline = time.monotonic() + EXIT_FLUSH_TIMEOUT_S
        for pub in (self.state_pub, self.clock_pub):
            remaining = max(0.0, deadline - time.monotonic())
            if not pub.wait_for_all_acked(Duration(seconds=remaining)):
                self.get_logger().debug(f"{pub.topic_name}: not all acknowledged at exit")
                return

    def _wait_for_subscribers(self, stop) -> bool:
        """Hold state 0 until ``wait_for_subscribers`` readers of /joint_states (e.g. a
        recorder, a controller) and ``wait_for_clock_subscribers`` readers of /clock (e.g.
        a node on use_sim_time) matched."""
        wanted = self.settings.wait_for_subscribers
        wanted_clock = self.settings.wait_for_clock_subscribers

        def ready():
            return self.state_pub.get_subscription_count() >= wanted and \
                self.clock_pub.get_subscription_count() >= wanted_clock
        if not ready():
            self.get_logger().info(f"waiting for {wanted} subscriber(s) of "
                                   f"{JOINT_STATES_TOPIC} and {wanted_clock} of "
                                   f"{CLOCK_TOPIC}")
            while not ready():
                if stop.wait(0.01):
                    return False
        return True

    def _run_lockstep(self, stop) -> None:
        timeout = self.settings.command_timeout
        perf = time.perf_counter
        inbox, counters = self.inbox, self.counters
        while not stop.is_set() and not self.finished():
            self.publish_state()
            current = self.stamp_ns(self.k)
            published = perf()
            answer = None
            while answer is None and not stop.is_set():
                msg = inbox.take()
                if msg is None:
                    remaining = published + timeout - perf()
                    if remaining <= 0:
                        # the last valid command answered the state before this one
                        self.commands_lost(max(self.k - 1, 0) * self.period)
                        self.publish_state()   # the held state, for a new controller
                        published = perf()
                        continue
                    inbox.wait(min(remaining, 0.1))
                    continue
                tau = self.validate(msg)
                if tau is None:
                    continue
                label = msg[1]
                if label is not None and label != current:
                    counters.stale += 1
                    continue
                counters.accepted += 1
                answer = tau
            if answer is None:
                break
            self.commands_resumed()
            self.advance(answer)

    def _run_realtime(self, stop) -> None:
        """Commands are taken as they arrive (wait set until the next deadline); the model
        steps at each deadline with the latest valid one."""
        period, timeout = self.period, self.settings.command_timeout
        perf = time.perf_counter
        inbox, counters = self.inbox, self.counters
        # timing log (with state_log): wall time state k was published; latency until the
        # first command labelled k arrived
        timing = self._log is not None
        self._pub_wall, self._latency = [], {}
        rate = self.settings.rate
        last_command_t = None     # simulated time of the latest valid command
        self.publish_state()
        published = deadline = perf()
        if timing:
            self._pub_wall.append(published)
        while not stop.is_set() and not self.finished():
            deadline += period
            state_stamp = self.stamp_ns(self.k)
            now_t = self.k * period
            while True:
                msg = inbox.take()
                if msg is not None:
                    tau = self.validate(msg)
                    if tau is not None:
                        counters.accepted += 1
                        self._tau, self._tau_stamp = tau, msg[1]
                        last_command_t = now_t
                        if timing and self._tau_stamp is not None:
                            j = int(round(self._tau_stamp * rate / 1e9))
                            if 0 <= j < len(self._pub_wall) and j not in self._latency:
                                self._latency[j] = perf() - self._pub_wall[j]
                        self.commands_resumed()
                    continue
                remaining = deadline - perf()
                if remaining <= 0:
                    break
                inbox.wait(remaining)
            if remaining < -MAX_CATCH_UP_PERIODS * period:
                counters.overruns += 1
                deadline = perf()
            if last_command_t is None or now_t - last_command_t > timeout + 1e-12:
                if last_command_t is not None:
                    self.commands_lost(last_command_t)
                self.advance(self._zeros)
            else:
                if self._tau_stamp is not None and self._tau_stamp != state_stamp:
                    counters.late += 1
                self.advance(self._tau)
            if not self.finished():
                self.publish_state()
                if timing:
                    self._pub_wall.append(perf())

    def on_shutdown(self) -> None:
        v = self.sim.violations
        self.get_logger().info(
            f"summary: {self.counters.summary()}; simulated {self.k * self.period:.3f} s; "
            f"limit violations: position {v.position}, velocity {v.velocity}, "
            f"effort clamped {v.effort_clamped}")
        if self._log is not None:
            self.write_state_log()

    def _timing_arrays(self) -> dict:
        """Realtime only: wall time [s, perf_counter] each state was published and the
        latency [s] until the first command answering it arrived (NaN: none arrived)."""
        wall = getattr(self, "_pub_wall", None)
        if not wall:
            return {}
        latency = np.full(len(wall), np.nan)
        for j, value in self._latency.items():
            latency[j] = value
        return {"publish_wall": np.array(wall), "command_latency": latency}

    def write_state_log(self) -> None:
        path = Path(self.settings.state_log)
        path.parent.mkdir(parents=True, exist_ok=True)
        rows = self._log
        n = self.n
        np.savez(path,
                 t=np.array([r[0] for r in rows]),
                 q=np.array([r[1] for r in rows]).reshape(-1, n),
                 qd=np.array([r[2] for r in rows]).reshape(-1, n),
                 tau=np.array([r[3] for r in rows]).reshape(-1, n),
                 joint_names=np.array(self.model.joint_names),
                 counters=np.array([getattr(self.counters, f) for f in Counters.__slots__]),
                 counter_names=np.array(Counters.__slots__),
                 **self._timing_arrays())
        self.get_logger().info(f"state log ({len(rows)} rows) written to {path}")


def main(args=None) -> int:
    code = run_node(SimArm, NODE_NAME, args,
                           timer_slack_ns=timer_slack.LOOP_SLACK_NS)
    sys.exit(code)


if __name__ == "__main__":
    main()
