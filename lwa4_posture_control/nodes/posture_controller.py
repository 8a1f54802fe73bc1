"""posture_controller: the self-motion posture controller (paper eq. (2)–(4)) as a ROS 2 node.

An adapter: the parameters (``posture_controller_parameters``) give a ``ControllerConfig``;
each /joint_states message -> one core step (``ControlSession.step``) -> one torque command,
labelled with the state's stamp, and the diagnostics. No control mathematics lives here. The
topics, the diagnostics layout and the behaviour on bad input: docs/posture_controller.md;
the parameters: docs/parameters.md; the markers: ``posture_controller_markers``.

The hot path, and why:
- /joint_states is subscribed keep-last 1 (``JOINT_STATE_DEPTH``): the controller always
  answers the NEWEST state; a stall leaves no backlog to answer late one by one. In lockstep
  only one state is in flight, so nothing is lost.
- Messages are read and written in serialized form (``serialized``): rclpy's conversions
  cost more than the control maths at 1 kHz. Each cycle publishes the command FIRST (sim_arm
  waits for it), then the diagnostics, the contact (while a person is fresh) and, on the first
  state of each 1/``auxiliary_rate`` slot of state stamps, an auxiliary topic: each topic on
  its own phase of the slot (``auxiliary_phase``), one per cycle, not all four in one (each
  publish is a DDS write per reader).
- The gap after a control callback takes at most one piece of other work (``_after_cycle``):
  the person's new messages, checked and placed together (``ControlSession.offer_person``, at
  the time of the state just answered), else one stage of the markers. A person message that
  arrives while states come at a 1 kHz pace (the last callback less than ``PERSON_DEFER_S``
  ago) waits for the end of the next callback, so the 30 Hz person work never starts just
  before a state, and /human/position and /human/body_points of one tick cost one offer, not
  two; the person is used one cycle later (≤ 1 ms). Otherwise (no loop running) it is offered
  at once. The next cycle does not pay for either.
- Nothing is logged on the hot path unless a warning fires; those are gated on a monotonic
  clock before the (costly) rclpy logger is called.
- /joint_states is subscribed only once the outputs have ``wait_for_*_subscribers`` readers
  (the start gate), so a recorder misses nothing; the first in-frame message of each person
  topic is logged once (``lwa4 demo`` waits for that line before it starts sim_arm).

On exit the node logs the control callback's duration (median, p99, max; wall clock) and its
median thread CPU time (wall ≫ CPU: the process waited for a core).
"""

from __future__ import annotations

import sys
import time

import numpy as np
from geometry_msgs.msg import PointStamped, PoseArray, Vector3Stamped
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray, MultiArrayDimension

from ..core.control.control_output import output_layout
from ..core.control.force_direction import HUMAN
from ..core.control.session import ControlSession
from ..core.safety.person import PERSON_FRESH, PERSON_STALE
from ..errors import InvalidInput
from ..interface import (AUXILIARY_TOPICS, COMMANDS_TOPIC, CONTACT_NAMES, CONTACT_TOPIC,
                         DIAGNOSTICS_TOPIC, FORCE_DIRECTION_TOPIC, HUMAN_BODY_POINTS_TOPIC,
                         HUMAN_POSITION_TOPIC, JOINT_STATES_TOPIC, SPEED_SCALING_TOPIC,
                         STATE_STAMP_PREFIX, TIP_POSITION_DESIRED_TOPIC, TIP_POSITION_TOPIC)
from ..interface import DIAGNOSTIC_NAMES as _DIAGNOSTIC_NAMES
from . import cpu_latency, scheduling, timer_slack
from .auxiliary_phase import AuxiliaryPhases
from .posture_controller_markers import FRAME, ControllerMarkers  # noqa: F401 (FRAME: tests)
from .posture_controller_parameters import NODE_NAME, on_set_parameters, read_startup
from .qos import stream_qos
from .serialized import (SerializedMessage, fill_data, fill_point, fill_position, fill_vector,
                         parse_joint_state, parse_point_stamped, parse_pose_array, publish_call,
                         set_label)
from .spin import run_node, warm_up_kernels

DIAGNOSTIC_NAMES = list(_DIAGNOSTIC_NAMES)
#: diagnostics copied from the core's packed output (name -> ControlOutput field[, element]);
#: the others (direction_from_human, speed_scaling, path_time) are the session's
DIAGNOSTICS_FROM_OUTPUT = {
    "objective": "objective", "force_measure": "force_measure",
    "force_transmission_ratio": "force_transmission_ratio", "effective_mass": "effective_mass",
    "tip_error_norm": "tip_error_norm", "subtask_error_norm": "subtask_error_norm",
    "sigma_min": "sigma_min", "damping_squared": "damping_squared",
    "saturated_joints": "saturated_count", "null_space_scale": "null_space_scale",
    "task_exceeds_speed_limit": "task_exceeds_speed_limit",
    **{f"tip_{a}": ("x", i) for i, a in enumerate("xyz")},
    **{f"tip_desired_{a}": ("x_desired", i) for i, a in enumerate("xyz")},
    **{f"force_direction_{a}": ("u", i) for i, a in enumerate("xyz")}}
_FROM_PERSON = DIAGNOSTIC_NAMES.index("direction_from_human")
_SIGMA = DIAGNOSTIC_NAMES.index("speed_scaling")     # σ, then path_time τ


def diagnostics_gather(n: int):
    """(destination, source) index arrays: ``diagnostics[destination] = output.values[source]``
    fills every ``DIAGNOSTICS_FROM_OUTPUT`` entry in one numpy call (``output_layout(n)``)."""
    layout = output_layout(n)
    destination, source = [], []
    for name, field in DIAGNOSTICS_FROM_OUTPUT.items():
        field, element = (field, None) if isinstance(field, str) else field
        at = layout[field]
        destination.append(DIAGNOSTIC_NAMES.index(name))
        source.append(at if element is None else at.start + element)
    return np.array(destination), np.array(source)


JOINT_STATE_DEPTH = 1   # keep-last 1: always answer the newest state (module docstring)
WARNING_PERIOD = 2.0    # s (wall), rate limit of the per-cycle condition warnings
PERSON_DEFER_S = 0.002  # s (wall): a person message this soon after a callback waits for the next
GATE_POLL_PERIOD = 0.01   # s (wall) between checks of the start gate's subscriber counts
TIMING_SAMPLES = 20000


def _fill_float64(msg, values) -> None:
    msg.data = float(values[0])


class PostureControllerNode(Node):
    """See the module docstring."""

    def __init__(self):
        super().__init__(NODE_NAME)
        startup = read_startup(self)
        self._params, self.config, self.model = startup.params, startup.config, startup.model
        self.frame = self.model.base_frame   # of every published point, marker and person input
        self.joints, gate = startup.joints, startup.gate
        # the phase of each auxiliary topic (interface.AUXILIARY_TOPICS order) and its count
        self._auxiliary_phases = AuxiliaryPhases(startup.auxiliary_period_ns,
                                                 len(AUXILIARY_TOPICS))
        # command order (joints parameter) -> model order
        self._model_to_command = np.array([self.model.joint_names.index(j) for j in self.joints])
        self._identity_order = bool(np.array_equal(self._model_to_command, np.arange(self.model.n)))
        warm_up_kernels(self)
        self.session = ControlSession(self.model, self.config)
        self.controller = self.session.controller

        # episode state (the trajectory, u filter and restarts live in the core session)
        self._last_stamp_ns = None
        self._pending_person = None      # latest frame-valid human point, offered next cycle
        self._pending_body_points = None  # latest frame-valid body points (N×3), next cycle
        self._person_point = None        # latest accepted point, for the marker
        self._body_points = None        # latest accepted body points, for the marker
        self._contact = None            # this cycle's core Contact (None: no fresh person)
        self._person = None             # core.person status of the last cycle
        self._governor = (1.0, 0.0)     # this cycle's (speed_scaling σ, path_time τ [s])
        self._source = None
        self._names = None              # names of the last joint state (match cache)
        self._names_cache = {}          # raw name bytes -> names (parse_joint_state)
        self._index = None              # positions in msg arrays of the model's joints
        self._latest = None             # (ArmState, ControlOutput, stamp, Contact) for the markers
        self._timings = np.zeros(TIMING_SAMPLES)
        self._cpu_timings = np.zeros(TIMING_SAMPLES)   # thread CPU time of the same cycles
        self._core_cpu_timings = np.zeros(TIMING_SAMPLES)   # of it: the core step (_compute)
        self._cycles = 0
        self._next_singular_warning = 0.0   # time.monotonic() gates of the per-cycle warnings
        self._last_cycle_wall = 0.0         # time.monotonic() of the last control cycle
        self._next_speed_warning = 0.0

        qos = stream_qos()
        self._command_pub = self.create_publisher(Float64MultiArray, COMMANDS_TOPIC, qos)
        self._tip_pub = self.create_publisher(PointStamped, TIP_POSITION_TOPIC, qos)
        self._desired_pub = self.create_publisher(PointStamped, TIP_POSITION_DESIRED_TOPIC, qos)
        self._direction_pub = self.create_publisher(Vector3Stamped, FORCE_DIRECTION_TOPIC, qos)
        self._diagnostics_pub = self.create_publisher(JointState, DIAGNOSTICS_TOPIC, qos)
        self._contact_pub = self.create_publisher(JointState, CONTACT_TOPIC, qos)
        self._speed_scaling_pub = self.create_publisher(Float64, SPEED_SCALING_TOPIC, qos)
        self._preallocate_messages()

        # /joint_states is subscribed once the outputs have their readers (the start gate)
        self._wanted_readers = [(self._command_pub, gate[0])] + [
            (pub, gate[1]) for pub in (self._tip_pub, self._desired_pub, self._direction_pub,
                                       self._diagnostics_pub, self._contact_pub,
                                       self._speed_scaling_pub)]
        self._gate_timer = None
        self._person_topics_heard = set()   # person topics whose first message was logged
        self.create_subscription(PointStamped, HUMAN_POSITION_TOPIC, self._on_person_position, 10,
                                 raw=True)
        self.create_subscription(PoseArray, HUMAN_BODY_POINTS_TOPIC, self._on_body_points,
                                 10, raw=True)
        self.add_on_set_parameters_callback(lambda params: on_set_parameters(self, params))
        self.markers = ControllerMarkers(self)
        # last, so nothing half-starts; every DDS thread exists by now and gets the priority
        self.cpu_latency = cpu_latency.hold(self, self._params["cpu_dma_latency"])
        self.priority = scheduling.hold(self, self._params["realtime_priority"])
        self.affinity = scheduling.hold_affinity(self, self._params["cpu_affinity"])
        if not self._open_gate():
            wanted = ", ".join(f"{n} of {pub.topic_name}" for pub, n in self._wanted_readers)
            self.get_logger().info(f"waiting for subscribers ({wanted}) before subscribing to "
                                   f"{JOINT_STATES_TOPIC}")
            self._gate_timer = self.create_timer(GATE_POLL_PERIOD, self._open_gate,
                                                 clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(
            f"objective {self.config.objective}, compensation {self.config.compensation}, "
            f"joints {', '.join(self.joints)}; waiting for {JOINT_STATES_TOPIC}")
        monitor = self.session.contact_monitor
        self.get_logger().info(
            f"contact monitor: body model {self.session.body_model.path} (body_region index: "
            f"{', '.join(self.session.body_model.names)}); contact_link index: "
            f"{', '.join(monitor.link_names)}; /human/position = {self.config.human_radius:g} m "
            f"{self.config.human_body_region}; /human/body_points = "
            + ", ".join(f"{r} {d:g} m" for r, d in zip(self.config.body_point_regions,
                                                        self.config.body_point_radii)))

    # --- start-up ------------------------------------------------------------------------
    #: taken first after each wake-up (run_node's spin): the state before the person
    spin_first_topics = (JOINT_STATES_TOPIC,)

    def _open_gate(self) -> bool:
        """Subscribe /joint_states once every output has its wanted readers; True when open."""
        if any(pub.get_subscription_count() < n for pub, n in self._wanted_readers):
            return False
        self.create_subscription(JointState, JOINT_STATES_TOPIC, self._on_joint_state,
                                 stream_qos(depth=JOINT_STATE_DEPTH), raw=True)
        if self._gate_timer is not None:
            self.destroy_timer(self._gate_timer)
            self._gate_timer = None
            self.get_logger().info(f"subscribers matched: subscribed to {JOINT_STATES_TOPIC}")
        return True

    def _preallocate_messages(self) -> None:
        """Serialized templates of the five per-cycle messages (``SerializedMessage``)."""
        n = self.model.n
        self._command = Float64MultiArray()
        self._command.layout.dim = [MultiArrayDimension(label="", size=n, stride=n)]
        self._command.layout.data_offset = 0
        self._commands = {}       # label length -> SerializedMessage (the length grows with sec)
        tip, desired, direction, diagnostics = (PointStamped(), PointStamped(), Vector3Stamped(),
                                                JointState())
        diagnostics.name = list(DIAGNOSTIC_NAMES)
        contact = JointState()
        contact.name = list(CONTACT_NAMES)
        for msg in (tip, desired, direction, diagnostics, contact):
            msg.header.frame_id = self.frame
        self._tip_msg = SerializedMessage(tip, fill_point, 3)
        self._desired_msg = SerializedMessage(desired, fill_point, 3)
        self._direction_msg = SerializedMessage(direction, fill_vector, 3)
        self._diagnostics = SerializedMessage(diagnostics, fill_position, len(DIAGNOSTIC_NAMES))
        self._diagnostics_to, self._diagnostics_from = diagnostics_gather(n)
        self._contact_msg = SerializedMessage(contact, fill_position, len(CONTACT_NAMES))
        self._speed_scaling_msg = SerializedMessage(Float64(), _fill_float64, 1, stamp_of=None)
        # the publish calls of the per-cycle messages (serialized.publish_call)
        self._send_command = publish_call(self._command_pub, self._command_message(
            f"{STATE_STAMP_PREFIX}0.{0:09d}".encode()))   # the label of state 0 (any would do)
        self._send_diagnostics = publish_call(self._diagnostics_pub, self._diagnostics)
        self._send_contact = publish_call(self._contact_pub, self._contact_msg)
        # interface.AUXILIARY_TOPICS order: tip, desired tip, u (ControlOutput fields) and σ
        self._auxiliary = [(message, publish_call(publisher, message), field)
                           for message, publisher, field in (
            (self._tip_msg, self._tip_pub, "x"), (self._desired_msg, self._desired_pub,
                                                  "x_desired"),
            (self._direction_msg, self._direction_pub, "u"),
            (self._speed_scaling_msg, self._speed_scaling_pub, None))]

    def _command_message(self, label: bytes) -> SerializedMessage:
        command = self._commands.get(len(label))
        if command is None:
            command = self._commands[len(label)] = SerializedMessage(
                self._command, fill_data, self.model.n, stamp_of=None, text=set_label,
                text_length=len(label))
        command.set_text(label)
        return command

    # --- human ---------------------------------------------------------------------------
    def _person_message(self, data, parse, kind, topic: str):
        """A person message taken raw: ``parse(data)`` (frame, values), or rclpy's
        deserialization for anything the reader does not take (None: undecodable, warned)."""
        parsed = parse(data) if isinstance(data, bytes) else None
        if parsed is not None:
            return parsed
        try:
            msg = deserialize_message(data, kind) if isinstance(data, bytes) else data
        except Exception as exc:   # not a message of this type at all
            self.get_logger().warning(f"undecodable message on {topic} ({exc}): ignored",
                                      throttle_duration_sec=2.0)
            return None
        if kind is PointStamped:
            return msg.header.frame_id, (msg.point.x, msg.point.y, msg.point.z)
        return msg.header.frame_id, np.array(
            [(p.position.x, p.position.y, p.position.z) for p in msg.poses], dtype=float).reshape(-1, 3)

    def _on_person_position(self, data) -> None:
        message = self._person_message(data, parse_point_stamped, PointStamped,
                                       HUMAN_POSITION_TOPIC)
        if message is None:
            return
        frame, point = message
        if not frame:  # its own call site, so it is not throttled together with other frames
            self.get_logger().warning(
                f"/human/position with an empty frame_id ignored: it must be {self.frame!r} (no tf "
                "is used); u keeps its last value", throttle_duration_sec=2.0)
            return
        if frame != self.frame:
            self.get_logger().warning(
                f"/human/position in frame {frame!r} ignored: it must be {self.frame!r} (no tf is "
                "used); u keeps its last value", throttle_duration_sec=2.0)
            return
        if HUMAN_POSITION_TOPIC not in self._person_topics_heard:
            self._log_first_person_message(HUMAN_POSITION_TOPIC)
        self._pending_person = point
        self._person_arrived()

    def _on_body_points(self, data) -> None:
        """Positions of a PoseArray (orientations ignored), offered at the next cycle; the
        core checks count, finiteness and range (``core.safety.person``)."""
        message = self._person_message(data, parse_pose_array, PoseArray,
                                       HUMAN_BODY_POINTS_TOPIC)
        if message is None:
            return
        frame, points = message
        if frame != self.frame:
            self.get_logger().warning(
                f"{HUMAN_BODY_POINTS_TOPIC} in frame {frame!r} ignored: it must be "
                f"{self.frame!r} (no tf is used); the previous body points are kept",
                throttle_duration_sec=2.0)
            return
        if HUMAN_BODY_POINTS_TOPIC not in self._person_topics_heard:
            self._log_first_person_message(HUMAN_BODY_POINTS_TOPIC)
        self._pending_body_points = points
        self._person_arrived()

    def _log_first_person_message(self, topic: str) -> None:
        """Once per person topic, for its first message in frame: ``lwa4 demo`` waits for
        this line before it starts sim_arm, so the first cycle has the person."""
        self._person_topics_heard.add(topic)
        self.get_logger().info(f"first message on {topic} (used from the next cycle, or the "
                               "one after while states arrive)")

    # --- control cycle -------------------------------------------------------------------
    def _match(self, names) -> np.ndarray | None:
        lookup = {name: i for i, name in enumerate(names)}
        try:
            return np.array([lookup[j] for j in self.model.joint_names])
        except KeyError:
            return None

    def _on_joint_state(self, msg) -> None:
        """One control cycle for a JointState: serialized bytes (the subscription is raw) or
        a message object."""
        started, cpu_started = time.perf_counter(), time.thread_time()
        parsed = parse_joint_state(msg, self._names_cache) if isinstance(msg, bytes) else None
        if parsed is None:
            if isinstance(msg, bytes):
                try:
                    msg = deserialize_message(msg, JointState)
                except Exception as exc:   # not a JointState at all
                    self.get_logger().warning(f"undecodable joint state ({exc}): no command",
                                              throttle_duration_sec=2.0)
                    return
            stamp = msg.header.stamp
            parsed = stamp.sec, stamp.nanosec, msg.name, msg.position, msg.velocity
        sec, nanosec, names, position, velocity = parsed
        if names != self._names:
            self._names = list(names)
            self._index = self._match(names)
        index = self._index
        if index is None:
            missing = sorted(set(self.model.joint_names) - set(names))
            self.get_logger().warning(f"joint state lacks joints {missing}: no command",
                                      throttle_duration_sec=2.0)
            return
        if len(position) != len(names) or len(velocity) != len(names):
            self.get_logger().warning(
                f"joint state has {len(names)} names but {len(position)} positions and "
                f"{len(velocity)} velocities: no command", throttle_duration_sec=2.0)
            return
        q = np.asarray(position)[index]
        qd = np.asarray(velocity)[index]
        stamp_ns = sec * 1_000_000_000 + nanosec   # stamp_to_nanoseconds
        core_started = time.thread_time()
        try:
            out = self._compute(q, qd, stamp_ns)
        except InvalidInput as exc:
            self.get_logger().warning(f"state refused ({exc}): no command", throttle_duration_sec=2.0)
            return
        slot = self._cycles % TIMING_SAMPLES
        self._core_cpu_timings[slot] = time.thread_time() - core_started
        self._publish(out, stamp_ns)
        self._timings[slot] = time.perf_counter() - started
        self._cpu_timings[slot] = time.thread_time() - cpu_started
        self._cycles += 1
        self._last_cycle_wall = time.monotonic()
        self._after_cycle()   # after the timing sample: not the callback's cost
        if out.sigma_min < self.controller.damping.sigma_threshold or out.task_exceeds_speed_limit:
            self._warn_conditions(out)

    def _compute(self, q, qd, stamp_ns: int):
        """One core step (``core.control.session``); the node only logs what happened. The
        person inputs pending before the first state go into the first step; later ones are
        offered in the gap after a callback (``_after_cycle``), not in the cycle."""
        human = body_points = None
        if not self._cycles:
            human, self._pending_person = self._pending_person, None
            body_points, self._pending_body_points = self._pending_body_points, None
        step = self.session.step(q, qd, stamp_ns / 1e9, human, body_points)
        if step.restarted:
            if self._last_stamp_ns is not None:
                self.get_logger().warning(
                    f"joint-state time went back from {self._last_stamp_ns / 1e9:.3f} s to "
                    f"{stamp_ns / 1e9:.3f} s (sim_arm restarted?): trajectory and force direction "
                    "restart at the current tip")
            self._source = None
        self._last_stamp_ns = stamp_ns
        if human is not None or body_points is not None:
            self._person_checks(human, step.human, body_points, step.body_points)
        if self.session.direction.source != self._source:
            self._log_source_change(self.session.direction.source)
        if step.person != self._person:
            self._log_person_change(step.person)
        self._contact = step.contact
        self._governor = (step.speed_scaling, step.path_time)
        self._latest = (step.state, step.output, stamp_ns, step.contact)
        return step.output

    def _person_checks(self, human, check, body_points, points_check) -> None:
        """Warnings (rate-limited) for refused person inputs; the accepted ones for the markers."""
        if check is not None:
            if check.accepted:
                self._person_point = human
            elif "finite" in check.reason:  # one call site (throttle) per reason
                self.get_logger().warning(f"human position ignored: {check.reason}; u keeps its "
                                          "last valid value", throttle_duration_sec=2.0)
            else:
                self.get_logger().warning(f"human position ignored: {check.reason}; u keeps its "
                                          "last valid value", throttle_duration_sec=2.0)
        if points_check is not None:
            if points_check.accepted:
                self._body_points = body_points
            else:
                self.get_logger().warning(f"{points_check.reason}; the previous body points "
                                          "are kept", throttle_duration_sec=2.0)

    def _person_arrived(self) -> None:
        """A person message in frame: offered now if no 1 kHz loop is running, else at the
        end of the next control callback (module docstring, ``PERSON_DEFER_S``)."""
        if not self._cycles or time.monotonic() - self._last_cycle_wall >= PERSON_DEFER_S:
            self._offer_pending_person()

    def _after_cycle(self) -> None:
        """The gap after a control callback: the pending person inputs, else one stage of
        the markers (at most one piece of work per gap)."""
        if self._pending_person is not None or self._pending_body_points is not None:
            self._offer_pending_person()
        elif self.markers.pending:
            self.markers.step()

    def _offer_pending_person(self) -> None:
        """The pending person inputs, checked and their spheres placed now
        (``ControlSession.offer_person``), at the last answered state's time, so the next
        state's callback does not pay for them (late answers clustered at the person's 30 Hz
        phase otherwise). Before the first state they stay pending and the first cycle takes
        them."""
        human, body_points = self._pending_person, self._pending_body_points
        checks = self.session.offer_person(human, body_points)
        if checks is None:       # before the first cycle: the next step takes them
            return
        self._pending_person = self._pending_body_points = None
        self._person_checks(human, checks[0], body_points, checks[1])

    def _log_person_change(self, person: str) -> None:
        if person == PERSON_FRESH:
            self.get_logger().info(f"person known: contact monitor on ({CONTACT_TOPIC})")
        elif person == PERSON_STALE:
            self.get_logger().warning(
                f"no valid person input for {self.config.human_timeout} s (human_timeout): no "
                f"contact evaluated or published on {CONTACT_TOPIC} until it is back")
        self._person = person

    def _log_source_change(self, source: str) -> None:
        if source == HUMAN:
            self.get_logger().info("human position received: u points from the tip to the human")
        elif self._source == HUMAN:
            self.get_logger().warning(
                f"no valid human position for {self.config.human_timeout} s: u falls back to "
                f"default_direction {self.session.direction.default_direction.tolist()}")
        else:
            self.get_logger().info("no human position yet: u = default_direction "
                                   f"{self.session.direction.default_direction.tolist()}")
        self._source = source

    def _publish(self, out, stamp_ns: int) -> None:
        """The command first (it is what the simulator waits for), then the diagnostics."""
        sec, nanosec = divmod(stamp_ns, 1_000_000_000)
        command = self._command_message(f"{STATE_STAMP_PREFIX}{sec}.{nanosec:09d}".encode())
        command.values[:] = out.tau if self._identity_order else out.tau[self._model_to_command]
        self._send_command(command.payload())

        diagnostics = self._diagnostics
        values = diagnostics.values
        values[self._diagnostics_to] = out.values[self._diagnostics_from]
        values[_FROM_PERSON] = 1.0 if self.session.direction.source == HUMAN else 0.0
        values[_SIGMA], values[_SIGMA + 1] = self._governor     # σ, path_time τ [s]
        diagnostics.set_stamp(sec, nanosec)
        self._send_diagnostics(diagnostics.payload())
        if self._contact is not None:
            contact = self._contact_msg
            contact.values[:] = self._contact.values
            contact.set_stamp(sec, nanosec)
            self._send_contact(contact.payload())
        for i in self._auxiliary_phases.due(stamp_ns):   # the first state of a topic's slot
            self._publish_auxiliary(i, out, sec, nanosec)

    def _publish_auxiliary(self, i: int, out, sec: int, nanosec: int) -> None:
        """Auxiliary topic i (interface.AUXILIARY_TOPICS: tip, desired tip, u, σ), thinned to
        ``auxiliary_rate`` on its own phase (``auxiliary_phase``)."""
        message, send, field = self._auxiliary[i]
        if field is None:
            message.values[0] = self._governor[0]
        else:
            message.set_stamp(sec, nanosec)
            message.values[:] = getattr(out, field)
        send(message.payload())

    def _warn_conditions(self, out) -> None:
        """Rate-limited warnings of the limit conditions. Gated here on a monotonic clock
        before the logger is called: a throttled rclpy log call still inspects its caller, far
        too costly to pay every cycle of a long near-singular stretch."""
        now = time.monotonic()
        threshold = self.controller.damping.sigma_threshold
        if out.sigma_min < threshold and now >= self._next_singular_warning:
            self._next_singular_warning = now + WARNING_PERIOD
            self.get_logger().warning(
                f"near-singular posture: sigma_min of J {out.sigma_min:.4g} m is below the "
                f"damping threshold {threshold:.4g} m (damping_sigma_threshold): J+ is damped, "
                f"lambda^2 {out.damping_squared:.3g} m^2; tip tracking degrades",
                throttle_duration_sec=WARNING_PERIOD)
        if out.task_exceeds_speed_limit and now >= self._next_speed_warning:
            self._next_speed_warning = now + WARNING_PERIOD
            fraction = self.controller.limits.speed_limit_fraction
            self.get_logger().warning(
                "the main task alone exceeds the joint speed limits (speed_limit_fraction "
                f"{fraction:g} x URDF velocity): self-motion scaled to {out.null_space_scale:.3g}; "
                "slow the trajectory down", throttle_duration_sec=WARNING_PERIOD)

    # --- shutdown -----------------------------------------------------------------------
    def timing_summary(self) -> dict:
        count = min(self._cycles, TIMING_SAMPLES)
        if count == 0:
            return {"cycles": 0}
        samples = self._timings[:count] * 1e6
        return {"cycles": self._cycles, "auxiliary": list(self._auxiliary_phases.published),
                "median_us": float(np.median(samples)),
                "p99_us": float(np.percentile(samples, 99)), "max_us": float(samples.max()),
                "cpu_median_us": float(np.median(self._cpu_timings[:count] * 1e6)),
                "core_cpu_median_us": float(np.median(self._core_cpu_timings[:count] * 1e6))}

    def on_shutdown(self) -> None:
        s = self.timing_summary()
        if s["cycles"]:
            self.get_logger().info(
                f"control callback over the last {min(s['cycles'], TIMING_SAMPLES)} of "
                f"{s['cycles']} cycles: median {s['median_us']:.0f} us, p99 {s['p99_us']:.0f} us, "
                f"max {s['max_us']:.0f} us (wall); thread CPU time median "
                f"{s['cpu_median_us']:.0f} us"
                + (" (wall >> CPU: the process waited for a core)"
                   if s["median_us"] > 1.5 * s["cpu_median_us"] else "")
                + ", of it core step CPU median "
                f"{s['core_cpu_median_us']:.0f} us (ControlSession.step); messages on the "
                "auxiliary topics (auxiliary_rate): " + ", ".join(
                    f"{topic} {n}" for topic, n in zip(AUXILIARY_TOPICS, s["auxiliary"])))


def main(args=None) -> int:
    code = run_node(PostureControllerNode, NODE_NAME, args,
                           timer_slack_ns=timer_slack.LOOP_SLACK_NS)
    sys.exit(code)


if __name__ == "__main__":
    main()
