"""posture_controller: the self-motion posture controller (paper eq. (2)–(4)) as a ROS 2 node.

The node is an adapter: parameters → ``ControllerConfig``; each /joint_states message → one
core call (``ArmModel.state`` + ``PostureController.compute_from_state``) → one torque command
and the diagnostics. No control mathematics lives here.

Topics
    in   /joint_states (sensor_msgs/JointState), /human/position (geometry_msgs/PointStamped),
         /human/body_points (geometry_msgs/PoseArray: positions of the person's body points,
         orientations ignored; one region and radius per index from ``body_point_regions`` /
         ``body_point_radii``)
    out  /effort_controller/commands (std_msgs/Float64MultiArray, ``joints`` order, labelled
         ``state_stamp:<sec>.<nanosec>`` with the stamp of the JointState it answers),
         /posture_controller/tip_position, /posture_controller/tip_position_desired
         (PointStamped), /posture_controller/force_direction (Vector3Stamped, unit u) and
         /posture_controller/speed_scaling: the auxiliary topics, thinned to the first state
         of each 1/``auxiliary_rate`` slot of state stamps (``layout.auxiliary_slot``; default
         100 Hz, 0 = every cycle); the diagnostics carry their values every cycle,
         /posture_controller/diagnostics (JointState used as a named vector, ``layout.DIAGNOSTIC_NAMES``),
         /posture_controller/markers (visualization_msgs/MarkerArray, 10 Hz wall clock),
         /posture_controller/speed_scaling (std_msgs/Float64: σ of the speed governor, 0–1, UR's
         speed_scaling convention; 1 while it is off; thinned like the other auxiliary topics),
         /posture_controller/contact (JointState used as a named vector, ``layout.CONTACT_NAMES``:
         the contact monitor's closest pair and its ISO/TS 15066 figures; one message per cycle
         while a fresh person is known, stamped with the state answered; ``contact_link``
         indexes the URDF links that carry collision geometry, in the contact monitor's
         order (``ContactMonitor.link_names``, logged at start-up), ``body_region`` the regions
         of the body model file in file order).
    diagnostics names: the DESIGN.md list, then ``null_space_scale`` (s of the speed-limit
    scaling, 1 = unscaled) and ``task_exceeds_speed_limit`` (1.0/0.0) appended (the self-motion speed limits;
    readers match by name), then ``speed_scaling`` (σ) and ``path_time`` (τ, s: the
    trajectory's own time; the state's time since the start while the governor is off),
    then ``layout.TIP_DIAGNOSTICS`` (tip x, desired tip x_d [m], u).

QoS and timing
    - /joint_states is subscribed reliable, keep-last depth 1 (the publishers keep ``common.STREAM_DEPTH``, 1000).
      The controller thus always answers the NEWEST state: if it falls behind (a loaded
      machine), older queued states are replaced, not answered late one by one (a depth-100
      queue turned a short stall into a standing backlog of up to 100 ms). In lockstep only
      one state is in flight at a time, so nothing is lost; in realtime a replaced state would
      have been answered too late to be applied anyway. Consequence: a burst of states gets
      fewer answers than states, the newest always among them.
    - /joint_states is taken serialized and read by ``serialized.parse_joint_state`` (stamp, names,
      position, velocity; the names decoded once per distinct set); anything unusual falls
      back to rclpy's deserialization, so the checks below see the same message either way.
    - Each cycle publishes the command FIRST (sim_arm waits for it), then the diagnostics,
      the contact (while a person is fresh) and, on the first state of a slot, the four
      auxiliary messages. All are fixed-layout messages patched in serialized form and
      published as bytes (``serialized.SerializedMessage``; ~1.5 µs each instead of ~5–12 µs);
      each publish still costs a DDS write per reader, hence the thinning.
    - Nothing is logged on the hot path unless a warning fires; the per-cycle condition
      warnings are gated on a monotonic clock before the (costly) rclpy logger is called.
    - The first in-frame message of each person topic is logged once (``first message on
      <topic>``): ``lwa4 demo`` waits for it before it starts sim_arm.

Behaviour (README "Safety behaviour" copies this list)
    - Time: the controller's time is the joint-state stamp (simulated time from sim_arm). The
      trajectory starts at the tip position of the FIRST joint state (its stamp is t = 0 of
      the trajectory). Person inputs are used with the time of the last joint state answered
      when they arrive (before the first state: the first state's), not their own stamp (the
      publisher may run on another clock); they are checked and placed on arrival, between
      two control cycles, not in the next one.
    - Joint states are matched by joint NAME; extra joints are ignored. A state that lacks a
      controlled joint, whose position/velocity arrays do not match its names, or that the
      core refuses (e.g. non-finite q from a broken simulator) gets NO command and a
      rate-limited warning; a NaN torque is never published.
    - /human/position must have header.frame_id ``arm_base_link`` (no tf is used; another
      ``robot``: its base frame, which every published point and marker also uses). Any other
      frame, including an empty one, is rejected with a rate-limited warning and u is kept.
    - A human position that is not finite, or closer to the tip than ``min_human_distance``,
      is ignored (warning, rate-limited); the last valid u is kept.
    - No valid human position for ``human_timeout`` s (simulated time) → u falls back to
      ``default_direction`` (one warning per episode; an info line when a human appears).
    - Person input for the contact monitor (rules in ``core.safety.person``): the /human/position point
      is one sphere (``human_radius``, region ``human_body_region``); /human/body_points
      must be in frame ``arm_base_link`` like the point (else ignored, rate-limited warning);
      a PoseArray whose length differs from ``body_point_regions``, or with a non-finite or
      absurd (> 1 km) position, is rejected with a rate-limited warning and the previous body
      points are kept. Inputs older than ``human_timeout`` are stale: no contact is evaluated
      or published (one warning when the person goes stale, an info line when one is back).
      Unknown regions in ``human_body_region``/``body_point_regions``, radii that do not match,
      or a bad ``body_model_file`` are start-up errors (exit 2).
    - u follows its target through the core's first-order filter (``direction_time_constant``),
      so u̇ and ġ stay bounded when the person moves or jumps.
    - A joint-state stamp earlier than the previous one means sim_arm restarted: the
      trajectory restarts at the current tip and the direction filter is reset (one warning),
      so there is no torque spike.
    - Near-singular posture (σ_min of J below ``damping_sigma_threshold``, so J⁺ is damped)
      and a main task that alone exceeds the joint speed limits (``task_exceeds_speed_limit``:
      self-motion scaled to 0) each give a warning with the figures, at most every 2 s.
    - Runtime changes (``ros2 param set``): ``objective``, ``compensation``, ``kp``, ``kv``,
      ``kn``, ``k``, ``default_direction``, ``joint_limit_margin``, ``joint_limit_gain``,
      ``speed_limit_fraction`` (the latter three: the joint and speed limits, ``LimitSettings``),
      ``speed_governor``, ``safety_factor``, ``pfl_distance``, ``stale_scaling`` (the speed
      governor, ``core/safety/governor.py``; σ and s keep their values and follow the new targets). They
      are validated by the core exactly as at start-up; an invalid value is refused with a
      reason and nothing changes. All other parameters are read-only. Types are fixed (kp is
      a double: write 500.0, not 500).
    - Bad start-up parameter → one line ``posture_controller: error: parameter ...`` on stderr,
      exit code 2.

Markers (namespace: shape): ``arm``: LINE_STRIP through the joint origins and tip (id 0) and
SPHERE_LIST at them (id 1); ``human``: SPHERE (DELETE while no human is known);
``force_direction``: ARROW of 0.2 m along u from the tip; ``desired_path``: LINE_STRIP of the
trajectory sampled once (in the first array of an episode, then in every 10th: ~1 s); ``force_ellipsoid``: SPHERE at the tip with axes along the
eigenvectors of JJᵀ and diameters 2·0.02 m²·λ^(−1/2), clipped to [0.01, 0.6] m
(core/robot/visual.py). All in frame ``arm_base_link``.

``/posture_controller/markers`` is only built and published while it has a subscriber (a
MarkerArray costs ~0.4–1 ms in the control thread), at 10 Hz (at 30 Hz, with a recorder and the
live view subscribed, 45-64 % of the runs of late answers started at its phase: bench_system),
and while states arrive it is built right after a control callback, in the gap before the next
state, not whenever the timer fires.

On exit the node logs the control callback's duration (median, p99, max over the cycles seen;
wall clock) and its median thread CPU time (wall ≫ CPU: the process waited for a core).
"""

from __future__ import annotations

import sys
import time

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, PointStamped, PoseArray, Vector3Stamped
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import ColorRGBA, Float64, Float64MultiArray, MultiArrayDimension
from visualization_msgs.msg import Marker, MarkerArray

from ..core.control.config import ControllerConfig, default_controller_parameters
from ..core.control.control_output import output_layout
from ..core.control.controller import COMPENSATIONS
from ..core.control.force_direction import HUMAN
from ..core.safety.person import PERSON_FRESH, PERSON_STALE
from ..core.control.session import ControlSession
from ..core.control.objectives import OBJECTIVES, make_objective
from ..core.robot import visual
from ..errors import InvalidInput, UnknownObjective
from . import common
from . import cpu_latency
from . import robot_parameter
from . import scheduling
from . import timer_slack
from .serialized import (SerializedMessage, fill_data, fill_point, fill_position, fill_vector,
                         parse_joint_state, parse_point_stamped, parse_pose_array, set_label)

NODE_NAME = "posture_controller"
FRAME = "arm_base_link"   # the LWA4D's base frame; another robot's: ``self.frame`` (its base_frame)
DIAGNOSTIC_NAMES = list(common.DIAGNOSTIC_NAMES)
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
_FROM_HUMAN = DIAGNOSTIC_NAMES.index("direction_from_human")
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


RUNTIME_PARAMETERS = ("objective", "compensation", "kp", "kv", "kn", "k", "default_direction",
                      "joint_limit_margin", "joint_limit_gain", "speed_limit_fraction",
                      "speed_governor", "safety_factor", "pfl_distance", "stale_scaling")
JOINT_STATE_DEPTH = 1   # keep-last 1: always answer the newest state (module docstring)
WARNING_PERIOD = 2.0    # s (wall), rate limit of the per-cycle condition warnings
# Optional trajectory keys (commented out in config/posture_controller.yaml): declared unset.
OPTIONAL_PARAMETERS = ("trajectory.setpoint", "trajectory.waypoints", "trajectory.waypoint_times")
# Parameters whose default is an empty list that holds integers (the others hold numbers).
EMPTY_ARRAY_TYPES = {"cpu_affinity": Parameter.Type.INTEGER_ARRAY}
ACCEPTED = {
    "kp": "a number > 0 (1/s²)", "kv": "a number > 0 (1/s)", "kn": "a number >= 0 (1/s)",
    "k": "a number >= 0", "damping_sigma_threshold": "a number >= 0 (m)",
    "damping_lambda_max": "a number >= 0 (m)", "default_direction": "3 finite numbers, not all 0",
    "human_timeout": "a number > 0 (s)", "min_human_distance": "a number >= 0 (m)",
    "direction_time_constant": "a number >= 0 (s)",
    "joint_limit_margin": "a number >= 0 (rad; 0: off)",
    "joint_limit_gain": "a number >= 0 (rad/s)",
    "speed_limit_fraction": "a number in [0, 1] (0: off)",
    "trajectory": "trajectory.type closed_curve (amplitudes, duration), setpoint (setpoint) or "
                  "waypoints (waypoints, waypoint_times)",
    "human_radius": "a number >= 0 (m)",
    "body_point_radii": "one number >= 0 (m) per body_point_regions entry",
    "body_model_file": "empty (the package's config/body_model.yaml) or a readable body model "
                       "YAML file (regions with name, max_force, transient_factor, stiffness, mass)",
    "objective_point": "tip, contact",
    "speed_governor": "off, iso_ts_15066", "safety_factor": "a number in (0, 1]",
    "pfl_distance": "a number >= 0 (m)", "stale_scaling": "a number in [0, 1]",
    "cpu_affinity": scheduling.AFFINITY_ACCEPTED,
}
MARKER_PERIOD = 0.1      # s (wall): 10 Hz, as RViz users commonly publish heavy markers
PATH_MARKER_EVERY = 10   # marker rounds (~1 s) between two copies of the static desired_path
MARKER_DEFER_MAX_AGE = 0.1   # s (wall): markers wait for the next control callback if one came this recently
GATE_POLL_PERIOD = 0.01   # s (wall) between checks of the start gate's subscriber counts
ARROW_LENGTH = 0.2
TIMING_SAMPLES = 20000


def _parameter_type(value) -> Parameter.Type:
    if isinstance(value, bool):
        return Parameter.Type.BOOL
    if isinstance(value, int):
        return Parameter.Type.INTEGER
    if isinstance(value, float):
        return Parameter.Type.DOUBLE
    if isinstance(value, str):
        return Parameter.Type.STRING
    if isinstance(value, (list, tuple)) and value and all(isinstance(v, str) for v in value):
        return Parameter.Type.STRING_ARRAY
    return Parameter.Type.DOUBLE_ARRAY


def _typed_default(value, kind: Parameter.Type):
    if kind == Parameter.Type.DOUBLE_ARRAY:
        return [float(v) for v in value]
    return list(value) if isinstance(value, tuple) else value


def _fill_float64(msg, values) -> None:
    msg.data = float(values[0])


def _rgba(r, g, b, a=1.0) -> ColorRGBA:
    return ColorRGBA(r=float(r), g=float(g), b=float(b), a=float(a))


class PostureControllerNode(Node):
    """See the module docstring."""

    def __init__(self):
        super().__init__(NODE_NAME)
        self._params = self._declare_parameters()
        self.config = self._startup_config(self._params)
        latency = cpu_latency.parameter_value(self._params)
        priority = scheduling.parameter_value(self._params)
        affinity = scheduling.affinity_parameter_value(self._params)
        gate = self._gate_parameters(self._params)
        rate = common.number(self._params, "auxiliary_rate", minimum=0,
                             unit="Hz of state stamps for the auxiliary topics; 0: every cycle")
        self._auxiliary_period_ns = round(1e9 / rate) if rate > 0 else 0
        self._auxiliary_slot = None     # layout.auxiliary_slot of the last auxiliary publish
        self._auxiliary_published = 0   # messages on each auxiliary topic (the exit line)
        self.robot, self.model = robot_parameter.load_arm(self._params)
        self.frame = self.model.base_frame   # of every published point, marker and person input
        joints = common.string_list(self._params, "joints")
        unknown = [j for j in joints if j not in self.model.joint_names]
        if unknown or len(joints) != self.model.n:
            raise common.StartupError("joints", f"{joints!r} is not an ordering of the model's joints",
                                      ", ".join(self.model.joint_names) + " (each once)")
        self.joints = joints
        # command order (joints parameter) -> model order
        self._model_to_command = np.array([self.model.joint_names.index(j) for j in joints])
        self._identity_order = bool(np.array_equal(self._model_to_command, np.arange(self.model.n)))
        try:  # validate the trajectory settings now, not at the first joint state
            self.config.make_trajectory(self.model.tip_position(np.zeros(self.model.n)))
        except InvalidInput as exc:
            raise common.startup_error_from(exc, parameter="trajectory",
                                            accepted=ACCEPTED["trajectory"]) from None
        common.warm_up_kernels(self)
        self.session = ControlSession(self.model, self.config)
        self.controller = self.session.controller

        # episode state (the trajectory, u filter and restarts live in the core session)
        self._last_stamp_ns = None
        self._pending_human = None      # latest frame-valid human point, offered next cycle
        self._pending_body_points = None  # latest frame-valid body points (N×3), next cycle
        self._human_point = None        # latest accepted point, for the marker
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
        self._markers_due = False           # the marker timer fired: build after the next cycle
        self._marker_cache = {}             # (ns, id) -> Marker, reused round after round
        self._path_rounds = 0               # marker rounds since the path was last sent
        self._last_cycle_wall = 0.0         # time.monotonic() of the last control cycle
        self._next_speed_warning = 0.0

        qos = common.stream_qos()
        self._command_pub = self.create_publisher(Float64MultiArray, common.COMMANDS_TOPIC, qos)
        self._tip_pub = self.create_publisher(PointStamped, f"/{NODE_NAME}/tip_position", qos)
        self._desired_pub = self.create_publisher(PointStamped, f"/{NODE_NAME}/tip_position_desired", qos)
        self._direction_pub = self.create_publisher(Vector3Stamped, f"/{NODE_NAME}/force_direction", qos)
        self._diagnostics_pub = self.create_publisher(JointState, f"/{NODE_NAME}/diagnostics", qos)
        self._contact_pub = self.create_publisher(JointState, common.CONTACT_TOPIC, qos)
        self._speed_scaling_pub = self.create_publisher(Float64, common.SPEED_SCALING_TOPIC, qos)
        self._marker_pub = self.create_publisher(MarkerArray, f"/{NODE_NAME}/markers", 10)
        self._preallocate_messages()

        # /joint_states is subscribed once the outputs have their readers (the start gate)
        self._wanted_readers = [(self._command_pub, gate[0])] + [
            (pub, gate[1]) for pub in (self._tip_pub, self._desired_pub, self._direction_pub,
                                       self._diagnostics_pub, self._contact_pub,
                                       self._speed_scaling_pub)]
        self._gate_timer = None
        self._person_topics_heard = set()   # person topics whose first message was logged
        self.create_subscription(PointStamped, common.HUMAN_POSITION_TOPIC, self._on_human, 10,
                                 raw=True)
        self.create_subscription(PoseArray, common.HUMAN_BODY_POINTS_TOPIC, self._on_body_points,
                                 10, raw=True)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._marker_timer = self.create_timer(MARKER_PERIOD, self._publish_markers,
                                               clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.cpu_latency = cpu_latency.hold(self, latency)   # last: nothing half-starts
        self.priority = scheduling.hold(self, priority)      # every DDS thread exists by now
        self.affinity = scheduling.hold_affinity(self, affinity)
        if not self._open_gate():
            wanted = ", ".join(f"{n} of {pub.topic_name}" for pub, n in self._wanted_readers)
            self.get_logger().info(f"waiting for subscribers ({wanted}) before subscribing to "
                                   f"{common.JOINT_STATES_TOPIC}")
            self._gate_timer = self.create_timer(GATE_POLL_PERIOD, self._open_gate,
                                                 clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(
            f"objective {self.config.objective}, compensation {self.config.compensation}, "
            f"joints {', '.join(self.joints)}; waiting for {common.JOINT_STATES_TOPIC}")
        monitor = self.session.contact_monitor
        self.get_logger().info(
            f"contact monitor: body model {self.session.body_model.path} (body_region index: "
            f"{', '.join(self.session.body_model.names)}); contact_link index: "
            f"{', '.join(monitor.link_names)}; /human/position = {self.config.human_radius:g} m "
            f"{self.config.human_body_region}; /human/body_points = "
            + ", ".join(f"{r} {d:g} m" for r, d in zip(self.config.body_point_regions,
                                                        self.config.body_point_radii)))

    # --- start-up ------------------------------------------------------------------------
    @staticmethod
    def _gate_parameters(params: dict) -> tuple:
        """The start gate: ``wait_for_command_subscribers`` readers of the command topic
        (sim_arm, a recorder) and ``wait_for_diagnostics_subscribers`` of each diagnostics
        topic. Until they matched, /joint_states is not subscribed, so a sim_arm waiting for
        its subscribers holds state 0 and nothing the controller publishes is missed by a
        recorder that is still being matched (subscribed is not matched)."""
        commands = common.number(params, "wait_for_command_subscribers", minimum=0, integer=True,
                                 unit=f"subscriptions of {common.COMMANDS_TOPIC} to wait for")
        diagnostics = common.number(params, "wait_for_diagnostics_subscribers", minimum=0,
                                    integer=True, unit="subscriptions of each diagnostics topic")
        return commands, diagnostics

    #: taken first after each wake-up (common.run_node's spin): the state before the person
    spin_first_topics = (common.JOINT_STATES_TOPIC,)

    def _open_gate(self) -> bool:
        """Subscribe /joint_states once every output has its wanted readers; True when open."""
        if any(pub.get_subscription_count() < n for pub, n in self._wanted_readers):
            return False
        self.create_subscription(JointState, common.JOINT_STATES_TOPIC, self._on_joint_state,
                                 common.stream_qos(depth=JOINT_STATE_DEPTH), raw=True)
        if self._gate_timer is not None:
            self.destroy_timer(self._gate_timer)
            self._gate_timer = None
            self.get_logger().info(f"subscribers matched: subscribed to {common.JOINT_STATES_TOPIC}")
        return True

    def _declare_parameters(self) -> dict:
        """Declare every key of config/posture_controller.yaml with its default's type."""
        values = {}
        for name, default in default_controller_parameters().items():
            kind = _parameter_type(default)
            descriptor = ParameterDescriptor(read_only=name not in RUNTIME_PARAMETERS)
            # an empty list has no element type for rclpy: declare it as an unset array
            initial = (EMPTY_ARRAY_TYPES.get(name, Parameter.Type.DOUBLE_ARRAY)
                       if isinstance(default, (list, tuple)) and not default
                       else _typed_default(default, kind))
            try:
                param = self.declare_parameter(name, initial, descriptor)
            except Exception as exc:  # InvalidParameterTypeException, malformed override
                raise common.StartupError(
                    name, f"wrong type ({' '.join(str(exc).split())})",
                    ACCEPTED.get(name, f"a value of type {kind.name.lower()} (e.g. {default!r})")) from None
            value = default if param.value is None else param.value
            values[name] = value if not isinstance(value, tuple) else list(value)
        for name in OPTIONAL_PARAMETERS:
            try:
                param = self.declare_parameter(name, Parameter.Type.DOUBLE_ARRAY,
                                               ParameterDescriptor(read_only=True))
            except Exception as exc:
                raise common.StartupError(name, f"wrong type ({' '.join(str(exc).split())})",
                                          "a list of numbers, e.g. [0.1, 0.2, 0.3]") from None
            if param.value is not None:
                values[name] = list(param.value)
        return {k: (list(v) if hasattr(v, "tolist") or isinstance(v, tuple) else v)
                for k, v in values.items()}

    @staticmethod
    def _startup_config(params: dict) -> ControllerConfig:
        common.choice(params, "objective", list(OBJECTIVES))
        common.choice(params, "compensation", list(COMPENSATIONS))
        try:
            return ControllerConfig.from_parameters(params)
        except InvalidInput as exc:
            error = common.startup_error_from(exc)
            error = common.startup_error_from(exc, accepted=ACCEPTED.get(error.parameter, ""))
            raise error from None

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
        contact.name = list(common.CONTACT_NAMES)
        for msg in (tip, desired, direction, diagnostics, contact):
            msg.header.frame_id = self.frame
        self._tip_msg = SerializedMessage(tip, fill_point, 3)
        self._desired_msg = SerializedMessage(desired, fill_point, 3)
        self._direction_msg = SerializedMessage(direction, fill_vector, 3)
        self._diagnostics = SerializedMessage(diagnostics, fill_position, len(DIAGNOSTIC_NAMES))
        self._diagnostics_to, self._diagnostics_from = diagnostics_gather(n)
        self._contact_msg = SerializedMessage(contact, fill_position, len(common.CONTACT_NAMES))
        self._speed_scaling_msg = SerializedMessage(Float64(), _fill_float64, 1, stamp_of=None)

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

    def _on_human(self, data) -> None:
        message = self._person_message(data, parse_point_stamped, PointStamped,
                                       common.HUMAN_POSITION_TOPIC)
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
        if common.HUMAN_POSITION_TOPIC not in self._person_topics_heard:
            self._log_first_person_message(common.HUMAN_POSITION_TOPIC)
        self._pending_human = point
        self._offer_pending_person()

    def _on_body_points(self, data) -> None:
        """Positions of a PoseArray (orientations ignored), offered at the next cycle; the
        core checks count, finiteness and range (``core.safety.person``)."""
        message = self._person_message(data, parse_pose_array, PoseArray,
                                       common.HUMAN_BODY_POINTS_TOPIC)
        if message is None:
            return
        frame, points = message
        if frame != self.frame:
            self.get_logger().warning(
                f"{common.HUMAN_BODY_POINTS_TOPIC} in frame {frame!r} ignored: it must be "
                f"{self.frame!r} (no tf is used); the previous body points are kept",
                throttle_duration_sec=2.0)
            return
        if common.HUMAN_BODY_POINTS_TOPIC not in self._person_topics_heard:
            self._log_first_person_message(common.HUMAN_BODY_POINTS_TOPIC)
        self._pending_body_points = points
        self._offer_pending_person()

    def _log_first_person_message(self, topic: str) -> None:
        """Once per person topic, for its first message in frame: ``lwa4 demo`` waits for
        this line before it starts sim_arm, so the first cycle has the person."""
        self._person_topics_heard.add(topic)
        self.get_logger().info(f"first message on {topic} (used from the next cycle)")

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
        stamp_ns = sec * 1_000_000_000 + nanosec   # common.stamp_to_nanoseconds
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
        if self._markers_due:   # after the timing sample: the markers are not the callback's cost
            self._build_markers()
        if out.sigma_min < self.controller.damping.sigma_threshold or out.task_exceeds_speed_limit:
            self._warn_conditions(out)

    def _compute(self, q, qd, stamp_ns: int):
        """One core step (``core.control.session``); the node only logs what happened."""
        human, self._pending_human = self._pending_human, None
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
                self._human_point = human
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

    def _offer_pending_person(self) -> None:
        """When a person message arrives (between two control callbacks): it is checked and
        its spheres placed now (``ControlSession.offer_person``), at the last answered state's
        time, so the next state's callback does not pay for it (the person's 30 Hz phase held
        ~23 % of the late answers in bench_system). Before the first state it stays pending
        and the first cycle takes it."""
        human, body_points = self._pending_human, self._pending_body_points
        checks = self.session.offer_person(human, body_points)
        if checks is None:       # before the first cycle: the next step takes them
            return
        self._pending_human = self._pending_body_points = None
        self._person_checks(human, checks[0], body_points, checks[1])

    def _log_person_change(self, person: str) -> None:
        if person == PERSON_FRESH:
            self.get_logger().info(f"person known: contact monitor on ({common.CONTACT_TOPIC})")
        elif person == PERSON_STALE:
            self.get_logger().warning(
                f"no valid person input for {self.config.human_timeout} s (human_timeout): no "
                f"contact evaluated or published on {common.CONTACT_TOPIC} until it is back")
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
        command = self._command_message(f"{common.STATE_STAMP_PREFIX}{sec}.{nanosec:09d}".encode())
        command.values[:] = out.tau if self._identity_order else out.tau[self._model_to_command]
        self._command_pub.publish(command.payload())

        diagnostics = self._diagnostics
        values = diagnostics.values
        values[self._diagnostics_to] = out.values[self._diagnostics_from]
        values[_FROM_HUMAN] = 1.0 if self.session.direction.source == HUMAN else 0.0
        values[_SIGMA], values[_SIGMA + 1] = self._governor     # σ, path_time τ [s]
        diagnostics.set_stamp(sec, nanosec)
        self._diagnostics_pub.publish(diagnostics.payload())
        if self._contact is not None:
            contact = self._contact_msg
            contact.values[:] = self._contact.values
            contact.set_stamp(sec, nanosec)
            self._contact_pub.publish(contact.payload())
        slot = common.auxiliary_slot(stamp_ns, self._auxiliary_period_ns)
        if slot != self._auxiliary_slot:    # the first answered state of its slot
            self._auxiliary_slot = slot
            self._auxiliary_published += 1
            self._publish_auxiliary(out, sec, nanosec)

    def _publish_auxiliary(self, out, sec: int, nanosec: int) -> None:
        """tip, desired tip, u and σ, thinned to ``auxiliary_rate`` (interface.AUXILIARY_TOPICS)."""
        for message, publisher, value in ((self._tip_msg, self._tip_pub, out.x),
                                          (self._desired_msg, self._desired_pub, out.x_desired),
                                          (self._direction_msg, self._direction_pub, out.u)):
            message.set_stamp(sec, nanosec)
            message.values[:] = value
            publisher.publish(message.payload())
        self._speed_scaling_msg.values[0] = self._governor[0]
        self._speed_scaling_pub.publish(self._speed_scaling_msg.payload())

    def _warn_conditions(self, out) -> None:
        """Rate-limited warnings of the limit conditions. Gated here on a monotonic clock
        before the logger is called: a throttled rclpy log call still inspects its caller
        (~0.4 ms here), far too much to pay every cycle of a long near-singular stretch."""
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

    # --- runtime parameters --------------------------------------------------------------
    def _on_set_parameters(self, parameters) -> SetParametersResult:
        changes = {}
        for param in parameters:
            if param.name not in RUNTIME_PARAMETERS:
                # read-only ones are refused by rclpy before this callback; this covers the rest
                return SetParametersResult(
                    successful=False,
                    reason=f"{param.name} cannot be changed at runtime; runtime parameters: "
                           f"{', '.join(RUNTIME_PARAMETERS)}")
            value = param.value
            changes[param.name] = list(value) if not isinstance(value, (str, float, int)) else value
        try:   # the same validation as at start-up (objective, gains, limits, direction)
            config = ControllerConfig.from_parameters({**self._params, **changes})
        except (InvalidInput, UnknownObjective) as exc:
            return SetParametersResult(successful=False, reason=" ".join(str(exc).split()))
        # everything validated: apply
        if config.objective != self.config.objective:
            self.controller.objective = make_objective(config.objective)
        self.controller.set_gains(config.gains)
        self.controller.compensation = config.compensation
        self.controller.limits = config.limits      # LimitSettings, validated above
        self.session.direction.set_default_direction(config.default_direction)
        self.config = self.session.config = config
        self._params.update(changes)
        self.get_logger().info("parameters changed: " + ", ".join(
            f"{name}={value}" for name, value in changes.items()))
        return SetParametersResult(successful=True)

    # --- markers (wall-clock timer, off the control path) ---------------------------------
    def _publish_markers(self) -> None:
        """The 10 Hz timer. While states arrive, the markers are only marked due and built
        right after the next control callback (``_on_joint_state``): the gap before the next
        state then absorbs them, instead of a build started just before a state delaying its
        answer past the period."""
        if self._cycles and time.monotonic() - self._last_cycle_wall < MARKER_DEFER_MAX_AGE:
            self._markers_due = True
            return
        self._build_markers()

    def _build_markers(self) -> None:
        self._markers_due = False
        latest = self._latest
        # building and publishing a MarkerArray takes ~0.5–1 ms on this class of machine, in
        # the control thread: only when someone (RViz, a recorder, a live view) listens
        if latest is None or self._marker_pub.get_subscription_count() == 0:
            return
        state, out, stamp_ns, contact = latest
        stamp = common.nanoseconds_to_stamp(stamp_ns, Time())
        try:
            markers = self._markers(state, out, stamp) + self._contact_markers(contact, stamp)
        except (InvalidInput, ValueError) as exc:
            self.get_logger().warning(f"markers skipped: {exc}", throttle_duration_sec=5.0)
            return
        self._marker_pub.publish(MarkerArray(markers=markers))

    def _marker(self, ns: str, marker_id: int, kind: int, stamp, color: ColorRGBA) -> Marker:
        """The Marker of (ns, id), made once and reused (ADD, ``color``, ``stamp``); the caller
        sets what it shows. A Marker's constructor costs ~55 µs here, 9 of them per round in
        the control thread."""
        m = self._marker_cache.get((ns, marker_id))
        if m is None:
            m = self._marker_cache[(ns, marker_id)] = Marker(ns=ns, id=marker_id, type=kind)
            m.header.frame_id = self.frame
            m.pose.orientation.w = 1.0
        m.action, m.color, m.header.stamp = Marker.ADD, color, stamp
        return m

    def _markers(self, state, out, stamp) -> list:
        points = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2]))
                  for p in self.model.joint_placements(state.q)]
        links = self._marker("arm", 0, Marker.LINE_STRIP, stamp, _rgba(1.0, 0.55, 0.0))
        links.scale.x = 0.04
        links.points = points
        joints = self._marker("arm", 1, Marker.SPHERE_LIST, stamp, _rgba(0.2, 0.2, 0.2))
        joints.scale.x = joints.scale.y = joints.scale.z = 0.07
        joints.points = points
        markers = [links, joints]

        human = self._marker("human", 0, Marker.SPHERE, stamp, _rgba(0.1, 0.8, 0.2, 0.8))
        if self._human_point is None:
            human.action = Marker.DELETE
        else:
            human.pose.position = Point(x=float(self._human_point[0]), y=float(self._human_point[1]),
                                        z=float(self._human_point[2]))
            human.scale.x = human.scale.y = human.scale.z = 0.15
        markers.append(human)

        start, end = visual.direction_arrow(out.x, out.u, ARROW_LENGTH)
        arrow = self._marker("force_direction", 0, Marker.ARROW, stamp, _rgba(0.9, 0.1, 0.1))
        arrow.points = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in (start, end)]
        arrow.scale.x, arrow.scale.y, arrow.scale.z = 0.015, 0.03, 0.04
        markers.append(arrow)

        # the path is static per episode (200 points, ~0.1 ms to serialize): in the first array
        # of an episode and then about once a second; viewers keep a marker until replaced
        cached = getattr(self, "_path_cache", None)
        self._path_rounds = (self._path_rounds + 1) % PATH_MARKER_EVERY
        if cached is None or cached[0] != self.session.episode or self._path_rounds == 0:
            markers.append(self._path_marker(stamp))

        ellipsoid = visual.force_ellipsoid(state.J)
        shape = self._marker("force_ellipsoid", 0, Marker.SPHERE, stamp, _rgba(0.2, 0.4, 1.0, 0.35))
        shape.pose.position = Point(x=float(out.x[0]), y=float(out.x[1]), z=float(out.x[2]))
        qx, qy, qz, qw = ellipsoid.quaternion()
        shape.pose.orientation.x, shape.pose.orientation.y = float(qx), float(qy)
        shape.pose.orientation.z, shape.pose.orientation.w = float(qz), float(qw)
        dx, dy, dz = ellipsoid.display_diameters()
        shape.scale.x, shape.scale.y, shape.scale.z = float(dx), float(dy), float(dz)
        markers.append(shape)
        return markers

    def _contact_markers(self, contact, stamp) -> list:
        """``contact``: LINE_LIST of the closest pair coloured by v_c/v_max (id 0) and
        TEXT_VIEW_FACING with the region and v_max (id 1), DELETE while there is no contact;
        ``body_points``: SPHERE_LIST (0.1 m) at the latest accepted body points."""
        line = self._marker("contact", 0, Marker.LINE_LIST, stamp, _rgba(0.5, 0.5, 0.5))
        text = self._marker("contact", 1, Marker.TEXT_VIEW_FACING, stamp, _rgba(1.0, 1.0, 1.0))
        if contact is None:
            line.action = text.action = Marker.DELETE
        else:
            geometry = visual.contact_marker(contact.values, self.session.body_model.names)
            line.color = _rgba(*geometry.color)
            line.scale.x = 0.01
            line.points = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2]))
                           for p in (geometry.start, geometry.end)]
            text.text = geometry.text
            text.scale.z = 0.04
            text.pose.position = Point(x=float(geometry.text_position[0]),
                                       y=float(geometry.text_position[1]),
                                       z=float(geometry.text_position[2]))
        body = self._marker("body_points", 0, Marker.SPHERE_LIST, stamp, _rgba(0.1, 0.8, 0.2, 0.6))
        if self._body_points is None:
            body.action = Marker.DELETE
        else:
            body.scale.x = body.scale.y = body.scale.z = 0.1
            body.points = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2]))
                           for p in self._body_points]
        return [line, text, body]

    def _path_marker(self, stamp) -> Marker:
        cached = getattr(self, "_path_cache", None)
        if cached is None or cached[0] != self.session.episode:
            marker = self._marker("desired_path", 0, Marker.LINE_STRIP, stamp, _rgba(0.6, 0.6, 0.6))
            marker.scale.x = 0.005
            marker.points = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2]))
                             for p in visual.sample_path(self.session.trajectory)]
            self._path_cache = cached = (self.session.episode, marker)
        cached[1].header.stamp = stamp
        return cached[1]

    # --- shutdown -----------------------------------------------------------------------
    def timing_summary(self) -> dict:
        count = min(self._cycles, TIMING_SAMPLES)
        if count == 0:
            return {"cycles": 0}
        samples = self._timings[:count] * 1e6
        return {"cycles": self._cycles, "auxiliary": self._auxiliary_published,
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
                f"{s['core_cpu_median_us']:.0f} us (ControlSession.step); {s['auxiliary']} "
                "messages on each auxiliary topic (auxiliary_rate)")


def main(args=None) -> int:
    code = common.run_node(PostureControllerNode, NODE_NAME, args,
                           timer_slack_ns=timer_slack.LOOP_SLACK_NS)
    sys.exit(code)


if __name__ == "__main__":
    main()
