"""The message layouts that the nodes write and the analysis reads (ROS-free).

One place for every name a reader of our topics or bags relies on, so that ``nodes/``
(which writes them) and ``analysis/`` (which reads them) agree without the analysis
importing the ROS node package.

Topics (all in frame ``arm_base_link``; docs/design.md "Interface contract"):
    ``JOINT_STATES_TOPIC`` … ``SPEED_SCALING_TOPIC``; ``SYSTEM_TOPICS`` maps every topic of
    the system to its message type.

Named vectors. ``/posture_controller/diagnostics`` and ``/posture_controller/contact`` are
``sensor_msgs/JointState`` messages used as stamped named vectors: ``name[i]`` labels
``position[i]``. Readers match by name; names are only ever appended, so a reader of an
older bag finds a prefix of today's names.
    ``DIAGNOSTIC_NAMES``: the controller's per-cycle diagnostics.
    Layout change (tip, desired tip and u appended as ``TIP_DIAGNOSTICS``): the controller
    publishes ``AUXILIARY_TOPICS`` thinned to ``auxiliary_rate`` (``auxiliary_slot``); older
    bags have them at every cycle and lack the appended names. The analysis reads either.
    ``CONTACT_NAMES``: the contact monitor's closest pair and its ISO/TS 15066 figures
    (distance m, indices, points m, reflected mass kg, speeds m/s, forces N, ratio 1), then
    ``CLAMPING_CONTACT_NAMES`` appended (F_clamp and F_s [N]; older bags lack them).

The command label. The controller labels each effort command with the stamp of the joint
state it answers: ``layout.dim[0].label = "state_stamp:<sec>.<nanosec:09d>"``.
    ``state_stamp_label(ns)``, ``parse_state_stamp_label(label) -> ns | None``,
    ``labels_state_stamp(labels) -> ns | None``, ``command_state_stamp(msg) -> ns | None``
    (any object with ``layout.dim[*].label``: an rclpy or a rosbags message).
"""

from __future__ import annotations

JOINT_STATES_TOPIC = "/joint_states"
COMMANDS_TOPIC = "/effort_controller/commands"
CLOCK_TOPIC = "/clock"
ROBOT_DESCRIPTION_TOPIC = "/robot_description"
HUMAN_POSITION_TOPIC = "/human/position"
HUMAN_BODY_POINTS_TOPIC = "/human/body_points"
TIP_POSITION_TOPIC = "/posture_controller/tip_position"
TIP_POSITION_DESIRED_TOPIC = "/posture_controller/tip_position_desired"
FORCE_DIRECTION_TOPIC = "/posture_controller/force_direction"
DIAGNOSTICS_TOPIC = "/posture_controller/diagnostics"
MARKERS_TOPIC = "/posture_controller/markers"
CONTACT_TOPIC = "/posture_controller/contact"
SPEED_SCALING_TOPIC = "/posture_controller/speed_scaling"
ROSOUT_TOPIC = "/rosout"

#: every topic of the system and its message type (what the recorder records by default)
SYSTEM_TOPICS = {
    JOINT_STATES_TOPIC: "sensor_msgs/msg/JointState",
    COMMANDS_TOPIC: "std_msgs/msg/Float64MultiArray",
    CLOCK_TOPIC: "rosgraph_msgs/msg/Clock",
    ROBOT_DESCRIPTION_TOPIC: "std_msgs/msg/String",
    HUMAN_POSITION_TOPIC: "geometry_msgs/msg/PointStamped",
    TIP_POSITION_TOPIC: "geometry_msgs/msg/PointStamped",
    TIP_POSITION_DESIRED_TOPIC: "geometry_msgs/msg/PointStamped",
    FORCE_DIRECTION_TOPIC: "geometry_msgs/msg/Vector3Stamped",
    DIAGNOSTICS_TOPIC: "sensor_msgs/msg/JointState",
    MARKERS_TOPIC: "visualization_msgs/msg/MarkerArray",
    ROSOUT_TOPIC: "rcl_interfaces/msg/Log",
    HUMAN_BODY_POINTS_TOPIC: "geometry_msgs/msg/PoseArray",
    CONTACT_TOPIC: "sensor_msgs/msg/JointState",
    SPEED_SCALING_TOPIC: "std_msgs/msg/Float64",
}

# --------------------------------------------------------------------------- named vectors

#: appended to the diagnostics when the speed limits of the self-motion came in
SPEED_LIMIT_DIAGNOSTICS = ("null_space_scale", "task_exceeds_speed_limit")
#: the diagnostics' names, in order (position[i] is the value of name[i])
DIAGNOSTIC_NAMES = ("objective", "force_measure", "force_transmission_ratio", "effective_mass",
                    "tip_error_norm", "subtask_error_norm", "sigma_min", "damping_squared",
                    "saturated_joints", "direction_from_human") + SPEED_LIMIT_DIAGNOSTICS
#: appended with the speed governor (core/safety/governor.py): σ (0–1; 1 when off) and the
#: trajectory's own time τ [s]
GOVERNOR_DIAGNOSTICS = ("speed_scaling", "path_time")
DIAGNOSTIC_NAMES = DIAGNOSTIC_NAMES + GOVERNOR_DIAGNOSTICS
#: appended with the decimated auxiliary topics (``AUXILIARY_TOPICS``): the values those
#: topics carry, at the full control rate: the tip x, the desired tip x_d [m] and u [1]
TIP_DIAGNOSTICS = ("tip_x", "tip_y", "tip_z", "tip_desired_x", "tip_desired_y", "tip_desired_z",
                   "force_direction_x", "force_direction_y", "force_direction_z")
DIAGNOSTIC_NAMES = DIAGNOSTIC_NAMES + TIP_DIAGNOSTICS

#: /posture_controller/contact, in order: the closest pair between the arm's collision
#: geometry and the person's body points, and the ISO/TS 15066 transient-contact figures there
CONTACT_NAMES = ("distance",                                  # m, 0 when penetrating
                 "contact_link", "body_region",               # indices (see the node's docs)
                 "contact_point_x", "contact_point_y", "contact_point_z",   # m, on the arm
                 "body_point_x", "body_point_y", "body_point_z",            # m, on the person
                 "reflected_mass",                            # kg, along u_c
                 "approach_speed",                            # m/s, u_cᵀJ_c q̇ (> 0: approaching)
                 "permissible_speed",                         # m/s, v_max (÷ κ ≥ 1: controller-aware)
                 "predicted_force",                           # N, v_c √(μk) (0 if receding)
                 "force_limit",                               # N, F_T = c_T F_s
                 "speed_ratio",                               # v_c / v_max
                 "predicted_force_controlled")                # N, with the controller in the loop
#: appended: the quasi-static (clamping) contact at the same point (core/safety/clamping.py)
CLAMPING_CONTACT_NAMES = ("clamping_force",                   # N, F_clamp under the effort limits
                          "clamping_force_limit")             # N, F_s of the region
CONTACT_NAMES = CONTACT_NAMES + CLAMPING_CONTACT_NAMES

# --------------------------------------------------------------------------- decimation

#: the controller's auxiliary per-cycle topics: published at ``auxiliary_rate`` (Hz of state
#: stamps; 0 = every cycle). Their values are also in the diagnostics (``TIP_DIAGNOSTICS``,
#: ``speed_scaling``) at the full rate, so a reader of the whole run reads the diagnostics
#: and the thinned topics serve viewers and ``ros2 topic echo``.
AUXILIARY_TOPICS = (TIP_POSITION_TOPIC, TIP_POSITION_DESIRED_TOPIC, FORCE_DIRECTION_TOPIC,
                    SPEED_SCALING_TOPIC)
#: the controller's topics that carry every cycle (the contact one while a person is fresh)
EVERY_CYCLE_TOPICS = (COMMANDS_TOPIC, DIAGNOSTICS_TOPIC)


def auxiliary_slot(stamp_ns: int, period_ns: int) -> int:
    """The decimation slot of a state stamp: the auxiliary topics carry the first answered
    state of each slot (``stamp // period``; a period of 0 makes every stamp its own slot).
    A stamp on the simulated clock makes the thinning reproducible in lockstep."""
    return int(stamp_ns) // int(period_ns) if period_ns > 0 else int(stamp_ns)


# --------------------------------------------------------------------------- command label

STATE_STAMP_PREFIX = "state_stamp:"
_NS = 1_000_000_000


def state_stamp_label(ns: int) -> str:
    """``state_stamp:<sec>.<nanosec:09d>`` for a stamp in integer nanoseconds."""
    sec, nanosec = divmod(int(ns), _NS)
    return f"{STATE_STAMP_PREFIX}{sec}.{nanosec:09d}"


def parse_state_stamp_label(label: str) -> int | None:
    """Nanoseconds encoded in a ``state_stamp:`` label, or None if it is not one."""
    if not isinstance(label, str) or not label.startswith(STATE_STAMP_PREFIX):
        return None
    sec, dot, nanosec = label[len(STATE_STAMP_PREFIX):].partition(".")
    if not dot or not sec.isdigit() or not nanosec.isdigit() or len(nanosec) != 9:
        return None
    return int(sec) * _NS + int(nanosec)


def labels_state_stamp(labels) -> int | None:
    """The first ``state_stamp:`` label among a command's layout labels, in ns (None: none)."""
    for label in labels:
        ns = parse_state_stamp_label(label)
        if ns is not None:
            return ns
    return None


def command_state_stamp(msg) -> int | None:
    """Nanoseconds of the state a command answers (its ``state_stamp:`` label), None if unlabeled."""
    return labels_state_stamp(dim.label for dim in msg.layout.dim)
