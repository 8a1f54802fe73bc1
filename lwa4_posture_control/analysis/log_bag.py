"""Write an offline experiment log (``core.offline.experiment.run_experiment``) as a bag of this
package's topics, as the ROS system would have recorded it (no ROS needed).

Used by the analysis tests (metrics from the bag must equal ``log_metrics`` of the same run)
and the bag benchmark. Per control step k: /joint_states (q_k, q̇_k, τ_k), the command
labelled with the state's stamp, /clock, the controller's diagnostics topics; /robot_description
once; optionally a human position at ~30 Hz (fixed, or a function of t), stamped with the
simulated time (``human_clock="sim"``: human_publisher with use_sim_time, as ``lwa4 demo``
starts it) or with the wall clock (``"wall"``: = its bag time). Bag time = ``wall_start_ns`` + t_k.

Contact safety (when given or logged): ``human_body_points`` (a (k, 3) array [m] or a function
of t) is written to /human/body_points at the same ~30 Hz as the position; a log with the
contact keys of the interface contract (docs/design.md) (``contact_distance``, ``contact_point``, ``body_point``,
``contact_link``, ``reflected_mass``, ``approach_speed``, ``permissible_speed``,
``predicted_force`` and the scalar ``body_region``) gives /posture_controller/contact per
step in ``layout.CONTACT_NAMES`` order, with ``force_limit`` F_T of the region and
``speed_ratio`` v_c/v_max taken from the log or computed here, ``clamping_force`` and
``clamping_force_limit`` from the log (NaN and the region's F_s if it has none) (``body_model`` gives the region
index; default the package's). Rows whose ``contact_distance`` is NaN (no person known) are
not written. A log's ``human`` (the experiment's standing person) is the default position.

The diagnostics carry the contract's names, then ``null_space_scale`` and
``task_exceeds_speed_limit`` (1.0/0.0) as the controller appends them, when the log has those
arrays (``core.offline.experiment`` logs them) and ``speed_limit_diagnostics`` is true; false writes a
bag as older controllers did (the contract's names only).

``auxiliary_rate`` [Hz]: None (default) writes tip, desired tip and u on their topics at every
step, as controllers before the auxiliary thinning did. A number writes today's controller
layout: the diagnostics carry every name of ``layout.DIAGNOSTIC_NAMES`` (``speed_scaling`` 1
and ``path_time`` t − t₀ when the log has no governor, as the node publishes them) with the
tip, desired tip and u appended, and their topics (and nothing else) are thinned to the first
step of each ``layout.auxiliary_slot`` (0: every step).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..interface import (CLOCK_TOPIC, COMMANDS_TOPIC, CONTACT_NAMES, CONTACT_TOPIC,
                         DIAGNOSTICS_TOPIC, FORCE_DIRECTION_TOPIC, GOVERNOR_DIAGNOSTICS,
                         HUMAN_BODY_POINTS_TOPIC, HUMAN_POSITION_TOPIC, JOINT_STATES_TOPIC,
                         ROBOT_DESCRIPTION_TOPIC, SPEED_LIMIT_DIAGNOSTICS, TIP_DIAGNOSTICS,
                         TIP_POSITION_DESIRED_TOPIC, TIP_POSITION_TOPIC,
                         DIAGNOSTIC_NAMES as ALL_DIAGNOSTIC_NAMES, auxiliary_slot)
from .bag import BagWriter, typestore

_NS = 1_000_000_000
SPEED_LIMIT_NAMES = list(SPEED_LIMIT_DIAGNOSTICS)
GOVERNOR_NAMES = list(GOVERNOR_DIAGNOSTICS)
TIP_NAMES = list(TIP_DIAGNOSTICS)
DIAGNOSTIC_NAMES = [n for n in ALL_DIAGNOSTIC_NAMES if n not in SPEED_LIMIT_DIAGNOSTICS
                    and n not in GOVERNOR_DIAGNOSTICS and n not in TIP_DIAGNOSTICS]
#: the log keys a contact row is made of (docs/design.md "Interface contract")
CONTACT_LOG_KEYS = ("contact_distance", "contact_point", "body_point", "contact_link",
                    "reflected_mass", "approach_speed", "permissible_speed", "predicted_force",
                    "body_region")


def contact_rows(log: dict, body_model=None) -> np.ndarray | None:
    """The /posture_controller/contact values of each step of ``log`` (N × len(CONTACT_NAMES)),
    or None if the log has no contact keys."""
    if not all(key in log for key in CONTACT_LOG_KEYS):
        return None
    from ..core.safety.body_model import load_body_model
    body_model = body_model or load_body_model()
    region_name = str(np.asarray(log["body_region"]).reshape(-1)[0])
    region = body_model.region(region_name)
    v_c = np.asarray(log["approach_speed"], dtype=float)
    v_max = np.asarray(log["permissible_speed"], dtype=float)
    rows = np.empty((v_c.size, len(CONTACT_NAMES)))
    rows[:, 0] = log["contact_distance"]
    rows[:, 1] = log["contact_link"]
    rows[:, 2] = body_model.index(region_name)
    rows[:, 3:6] = log["contact_point"]
    rows[:, 6:9] = log["body_point"]
    rows[:, 9] = log["reflected_mass"]
    rows[:, 10], rows[:, 11] = v_c, v_max
    rows[:, 12] = log["predicted_force"]
    rows[:, 13] = log["force_limit"] if "force_limit" in log else region.force_limit
    if "speed_ratio" in log:
        rows[:, 14] = log["speed_ratio"]
    else:
        with np.errstate(invalid="ignore", divide="ignore"):
            rows[:, 14] = v_c / v_max
    # logs from before the controller-aware prediction: the ISO value (κ = 1)
    rows[:, 15] = log.get("predicted_force_controlled", log["predicted_force"])
    # F_clamp and F_s: from the log (NaN for logs written before they were logged)
    rows[:, 16] = log["clamping_force"] if "clamping_force" in log else np.nan
    rows[:, 17] = log["clamping_force_limit"] if "clamping_force_limit" in log else region.max_force
    return rows


def write_log_bag(log: dict, path: str | Path, human_position=None, robot_description: str = "",
                  wall_start_ns: int = 1_700_000_000 * _NS, skip_topics=(),
                  flush_period: float | None = None, speed_limit_diagnostics: bool = True,
                  human_clock: str = "sim", human_body_points=None, body_model=None,
                  auxiliary_rate: float | None = None) -> dict:
    """Write ``log`` as a bag at ``path``; returns {topic: messages written}.

    ``flush_period`` [s of log time]: flush the MCAP chunk that often, as the recorder does
    (small chunks, so a truncated copy still holds complete ones)."""
    if human_clock not in ("sim", "wall"):
        raise ValueError(f"human_clock must be 'sim' or 'wall', got {human_clock!r}")
    store = typestore()
    T = store.types
    Time, Header = T["builtin_interfaces/msg/Time"], T["std_msgs/msg/Header"]
    JointState, PointStamped = T["sensor_msgs/msg/JointState"], T["geometry_msgs/msg/PointStamped"]
    Point, Vector3 = T["geometry_msgs/msg/Point"], T["geometry_msgs/msg/Vector3"]
    Vector3Stamped, Clock = T["geometry_msgs/msg/Vector3Stamped"], T["rosgraph_msgs/msg/Clock"]
    Float64MultiArray = T["std_msgs/msg/Float64MultiArray"]
    PoseArray, Pose = T["geometry_msgs/msg/PoseArray"], T["geometry_msgs/msg/Pose"]
    Quaternion = T["geometry_msgs/msg/Quaternion"]
    Layout, Dim = T["std_msgs/msg/MultiArrayLayout"], T["std_msgs/msg/MultiArrayDimension"]
    String = T["std_msgs/msg/String"]
    names = [str(n) for n in log["joint_names"]]
    frame = str(log.get("base_frame", "arm_base_link"))   # the robot's (a log names it)
    n = len(names)
    empty = np.empty(0, dtype=np.float64)
    topics = {
        JOINT_STATES_TOPIC: "sensor_msgs/msg/JointState",
        COMMANDS_TOPIC: "std_msgs/msg/Float64MultiArray",
        CLOCK_TOPIC: "rosgraph_msgs/msg/Clock",
        ROBOT_DESCRIPTION_TOPIC: "std_msgs/msg/String",
        TIP_POSITION_TOPIC: "geometry_msgs/msg/PointStamped",
        TIP_POSITION_DESIRED_TOPIC: "geometry_msgs/msg/PointStamped",
        FORCE_DIRECTION_TOPIC: "geometry_msgs/msg/Vector3Stamped",
        DIAGNOSTICS_TOPIC: "sensor_msgs/msg/JointState",
    }
    if human_position is None and "human" in log:   # the experiment's standing person
        human_position = tuple(float(v) for v in np.asarray(log["human"]).reshape(3))
    if human_position is not None:
        topics[HUMAN_POSITION_TOPIC] = "geometry_msgs/msg/PointStamped"
    if human_body_points is not None:
        topics[HUMAN_BODY_POINTS_TOPIC] = "geometry_msgs/msg/PoseArray"
    contact = contact_rows(log, body_model)
    if contact is not None:
        topics[CONTACT_TOPIC] = "sensor_msgs/msg/JointState"
    tip_error = np.linalg.norm(log["x_desired"] - log["x"], axis=1)
    speed = speed_limit_diagnostics and all(name in log for name in SPEED_LIMIT_NAMES)
    governed = speed and all(name in log for name in GOVERNOR_NAMES)   # names are appended
    current = auxiliary_rate is not None
    if current and not speed:
        raise ValueError("auxiliary_rate (today's layout) needs the log's speed-limit arrays "
                         "and speed_limit_diagnostics=True")
    period_ns = round(_NS / auxiliary_rate) if current and auxiliary_rate > 0 else 0
    diagnostic_names = (DIAGNOSTIC_NAMES + (SPEED_LIMIT_NAMES if speed else [])
                        + (GOVERNOR_NAMES if governed or current else [])
                        + (TIP_NAMES if current else []))
    last_slot = None
    with BagWriter(path, store) as writer:
        conns = {t: writer.add_topic(t, ty) for t, ty in topics.items() if t not in skip_topics}

        def put(topic, ns, msg):
            if topic in conns:
                writer.write_message(conns[topic], wall_start_ns + ns, msg)

        put(ROBOT_DESCRIPTION_TOPIC, 0, String(data=robot_description))
        next_person = 0
        next_flush = flush_period
        for k, t in enumerate(log["t"]):
            if next_flush is not None and t >= next_flush:
                writer.flush()
                next_flush += flush_period
            ns = int(round(float(t) * 1e9))
            stamp = Time(sec=ns // _NS, nanosec=ns % _NS)
            header = Header(stamp=stamp, frame_id=frame)
            put(CLOCK_TOPIC, ns, Clock(clock=stamp))
            put(JOINT_STATES_TOPIC, ns, JointState(header=Header(stamp=stamp, frame_id=""), name=names,
                                                position=log["q"][k], velocity=log["qd"][k],
                                                effort=log["tau"][k]))
            label = f"state_stamp:{ns // _NS}.{ns % _NS:09d}"
            put(COMMANDS_TOPIC, ns + 1000, Float64MultiArray(
                layout=Layout(dim=[Dim(label=label, size=n, stride=n)], data_offset=0),
                data=np.asarray(log["tau"][k], dtype=np.float64)))
            x, xd, u = log["x"][k], log["x_desired"][k], log["u"][k]
            slot = auxiliary_slot(ns, period_ns)
            if not current or slot != last_slot:
                last_slot = slot
                put(TIP_POSITION_TOPIC, ns + 1000,
                    PointStamped(header=header, point=Point(x=x[0], y=x[1], z=x[2])))
                put(TIP_POSITION_DESIRED_TOPIC, ns + 1000,
                    PointStamped(header=header, point=Point(x=xd[0], y=xd[1], z=xd[2])))
                put(FORCE_DIRECTION_TOPIC, ns + 1000,
                    Vector3Stamped(header=header, vector=Vector3(x=u[0], y=u[1], z=u[2])))
            values = np.array([log["objective"][k], log["force_measure"][k], log["phi"][k],
                               log["effective_mass"][k], tip_error[k], log["e_N"][k],
                               log["sigma_min"][k], 0.0, float(log["saturated"][k]),
                               0.0 if human_position is None else 1.0]
                              + ([float(log["null_space_scale"][k]),
                                  float(bool(log["task_exceeds_speed_limit"][k]))] if speed else [])
                              + ([float(log["speed_scaling"][k]), float(log["path_time"][k])]
                                 if governed else [1.0, float(t - log["t"][0])] if current else [])
                              + (list(x) + list(xd) + list(u) if current else []))
            put(DIAGNOSTICS_TOPIC, ns + 1000, JointState(
                header=header, name=diagnostic_names, position=values, velocity=empty, effort=empty))
            if contact is not None and np.isfinite(contact[k, 0]):
                put(CONTACT_TOPIC, ns + 1000, JointState(
                    header=header, name=list(CONTACT_NAMES), position=contact[k], velocity=empty,
                    effort=empty))
            person = human_position is not None or human_body_points is not None
            if person and t >= next_person:
                person_ns = ns if human_clock == "sim" else wall_start_ns + ns
                person_header = Header(stamp=Time(sec=person_ns // _NS, nanosec=person_ns % _NS),
                                      frame_id=frame)
                if human_position is not None:
                    p = human_position(float(t)) if callable(human_position) else human_position
                    put(HUMAN_POSITION_TOPIC, ns, PointStamped(header=person_header,
                                                            point=Point(x=p[0], y=p[1], z=p[2])))
                if human_body_points is not None:
                    pts = (human_body_points(float(t)) if callable(human_body_points)
                           else human_body_points)
                    poses = [Pose(position=Point(x=float(c[0]), y=float(c[1]), z=float(c[2])),
                                  orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0))
                             for c in np.asarray(pts, dtype=float).reshape(-1, 3)]
                    put(HUMAN_BODY_POINTS_TOPIC, ns, PoseArray(header=person_header, poses=poses))
                next_person += 1.0 / 30.0
        return dict(writer.counts)
