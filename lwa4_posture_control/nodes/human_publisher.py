"""human_publisher: a simulated person's position on /human/position for posture_controller.

Publishes geometry_msgs/PointStamped (frame ``frame_id``, default ``arm_base_link``) at
``rate`` Hz and, with ``body_points: true`` (the default), the person's body points on
/human/body_points (geometry_msgs/PoseArray, same frame and stamp, identity orientations) in
the order of ``core.safety.person_path.BODY_POINT_NAMES``: 0 head (skull_forehead), 1 chest (= the
PointStamped), 2 left hand, 3 right hand (hands_fingers); the right hand reaches toward
``approach_point`` during the approach, to ``reach_distance`` m of it (core/safety/person_path.py).
posture_controller's default ``body_point_regions``/``body_point_radii`` match this layout.
``mode``:

- ``fixed``: the person stands at ``position`` [m];
- ``walk``: the person walks a closed ellipse around the arm (``center``, ``radii``, ``height``,
  ``period``, ``phase``), with ``approach: true`` stepping once per lap to
  ``approach_distance`` m of ``approach_point`` (default: the rest tip, 0.25 m) at lap fraction
  ``approach_phase`` (core/safety/person_path.py).

Time: the node's clock. With ``use_sim_time:=true`` the path time is the /clock time itself
(the walk is reproducible in lockstep runs); otherwise it is the time since the node started.
header.stamp is the node clock's time. On simulated time the newest /clock is read when the
next publish is due rather than on each of sim_arm's 1 kHz messages (nodes/spin.py): the spin
loop waits ``clock_poll_timeout()``, the simulated time until the publish timer is due (at
most half a publish period) at the pace the simulated time advanced between the last two
reads, at least ``MIN_CLOCK_POLL_S``; ``CLOCK_POLL_PERIOD`` (5 ms wall, at most half a publish
period) while that pace is unknown (no /clock yet, or the simulation holds). Each read is a
wake-up, a take and the time update: at a fixed 5 ms they cost more than the publishing.

The start sample (``wait_for_subscribers`` > 0, simulated time only): before /clock nothing is
timed, so the node holds the path's t = 0 sample (stamp 0) until each of its topics has
``wait_for_subscribers`` matched subscriptions (``lwa4 demo``: the controller and the
recorder), then publishes it, and again at ``rate`` (wall clock) until the first /clock
arrives: the person stands at the path's start until this node knows the simulated time. Once
sim_arm runs, its /clock may take a noticeable wall time to reach this node (its
subscription matches sim_arm's publisher after sim_arm has matched it); a lockstep simulation
advances faster than real time meanwhile, and a single sample could go stale
(``human_timeout``) before the walk's first one. A volatile, reliable sample published after the writer
matched a reader reaches that reader even if the reader matches the writer later, so the
controller has the person before sim_arm's state 0 (the demo waits for its ``first message
on`` lines). The QoS stays volatile: a transient-local subscriber would not match the
volatile publishers users feed the controller with. If /clock comes first, no start sample
is sent (it would show the path's start in a running simulation); so it is meant for a
simulation that starts after this node. 0 (default): nothing before /clock.

Parameters: config/human_publisher.parameters.yaml (docs/parameters.md), read at start-up
only; a bad one → one line ``human_publisher: error: parameter ...`` on stderr and exit code 2.
"""

from __future__ import annotations

import sys
import time

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Pose, PoseArray, PointStamped
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from ..core.safety.person_path import EllipseWalk, FixedPosition, WalkingPerson
from ..errors import InvalidInput
from ..interface import HUMAN_BODY_POINTS_TOPIC, HUMAN_POSITION_TOPIC
from ..parameters import node_schema
from .parameters import StartupError, declare, startup_error_from
from .spin import run_node

NODE_NAME = "human_publisher"
MODES = ("fixed", "walk")
CLOCK_POLL_PERIOD = 0.005   # s (wall) between reads of /clock while its pace is unknown
MIN_CLOCK_POLL_S = 0.0005   # s (wall): the shortest wait for the publish timer to be due
PACE_HOLD_S = 0.1           # s (wall) without a new /clock after which its pace is unknown
START_POLL_PERIOD = 0.01    # s (wall) between checks of the start sample's subscriber counts


def default_parameters() -> dict:
    """The defaults of the node's schema (config/human_publisher.parameters.yaml)."""
    return node_schema(NODE_NAME).defaults()


def path_from_parameters(params: dict):
    """A ``FixedPosition`` or ``EllipseWalk`` from the parameters (``StartupError``). Every
    parameter is checked whatever the mode (the schema, then here), so a typo never waits for
    a mode switch."""
    params = node_schema(NODE_NAME).validate(params)
    if min(params["radii"]) <= 0:
        raise StartupError("radii", f"must be > 0, got {params['radii']}",
                           "2 finite numbers, each > 0 (type double_array)")
    if params["mode"] == "fixed":
        return FixedPosition(params["position"])
    point = params["approach_point"] if params["approach"] else None
    try:
        return EllipseWalk(params["center"], params["radii"], params["height"], params["period"],
                           params["phase"], point, params["approach_distance"],
                           params["approach_phase"])
    except InvalidInput as exc:
        raise startup_error_from(exc, parameter="mode") from None


class HumanPublisherNode(Node):
    """See the module docstring."""

    def __init__(self):
        super().__init__(NODE_NAME)
        params = declare(self, NODE_NAME)
        rate = params["rate"]
        self.frame_id = params["frame_id"]
        self.path = path_from_parameters(params)
        self.start_subscribers = params["wait_for_subscribers"]
        self.person = WalkingPerson(self.path, params["reach_distance"]) \
            if params["body_points"] else None
        self.use_sim_time = bool(self.get_parameter("use_sim_time").value)
        # /clock comes at the simulator's rate (1 kHz); the timer needs it at ``rate``: the
        # spin loop polls the newest one instead of waking for each (nodes/spin.py _spin)
        self.clock_poll_period = min(CLOCK_POLL_PERIOD, 0.5 / rate)
        self._half_period_ns = int(0.5e9 / rate)
        self._last_read = None          # (time.monotonic(), clock ns) when it last changed
        self._pace = 0.0                # simulated s per wall s between the last two polls
        self._start_ns = None
        self._hold_period = 1.0 / rate
        self._next_hold = None          # time.monotonic() of the next repeated start sample
        self._held = 0                  # start samples sent
        self._msg = PointStamped()
        self._msg.header.frame_id = self.frame_id
        self._publisher = self.create_publisher(PointStamped, HUMAN_POSITION_TOPIC, 10)
        self._body_msg = self._body_publisher = None
        if self.person is not None:
            self._body_msg = PoseArray()
            self._body_msg.header.frame_id = self.frame_id
            self._body_msg.poses = [Pose() for _ in range(len(self.person.at(0.0)))]
            self._body_publisher = self.create_publisher(PoseArray, HUMAN_BODY_POINTS_TOPIC, 10)
        self._timer = self.create_timer(1.0 / rate, self._tick)
        self._start_timer = None
        if self.use_sim_time and self.start_subscribers > 0:
            self._start_timer = self.create_timer(START_POLL_PERIOD, self._start_sample,
                                                  clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(f"mode {params['mode']} at {rate:g} Hz in frame {self.frame_id!r}"
                               + (" (path time = /clock)" if self.use_sim_time else ""))

    def clock_poll_timeout(self) -> float:
        """Wall seconds the spin loop may wait before it reads /clock again (module docstring):
        the simulated time until the publish timer is due, at most half a publish period, at
        the pace measured between the last two reads; ``clock_poll_period`` while the pace is
        unknown."""
        wall, now_ns = time.monotonic(), self.get_clock().now().nanoseconds
        if now_ns == 0:                  # no /clock yet
            return self.clock_poll_period
        last = self._last_read           # the last read at which the time had changed
        if last is None or now_ns < last[1]:
            self._last_read, self._pace = (wall, now_ns), 0.0
        elif now_ns > last[1]:
            self._last_read = (wall, now_ns)
            self._pace = (now_ns - last[1]) / 1e9 / max(wall - last[0], 1e-6)
        elif wall - last[0] > PACE_HOLD_S:
            self._pace = 0.0             # the simulation holds: pace unknown
        until_ns = self._timer.time_until_next_call()
        if self._pace <= 0.0 or until_ns is None:
            return self.clock_poll_period
        wait_ns = min(max(until_ns, 0), self._half_period_ns)
        return max(wait_ns / 1e9 / self._pace, MIN_CLOCK_POLL_S)

    def path_time(self, now_ns: int) -> float:
        """Seconds into the path for clock time ``now_ns``."""
        if self.use_sim_time:
            return now_ns / 1e9
        if self._start_ns is None:
            self._start_ns = now_ns
        return (now_ns - self._start_ns) / 1e9

    def _tick(self) -> None:
        now = self.get_clock().now()
        now_ns = now.nanoseconds
        if self.use_sim_time and now_ns == 0:
            return  # no /clock yet
        self._publish(self.path_time(now_ns), now.to_msg())

    def _start_sample(self) -> None:
        """The t = 0 sample once each topic has its subscribers, repeated at ``rate`` until
        /clock arrives (module docstring)."""
        if self.get_clock().now().nanoseconds != 0:
            self._end_start_wait(f"/clock arrived after {self._held} start sample(s): the walk "
                                 "follows /clock" if self._held else
                                 "no start sample: /clock came first")
            return
        now = time.monotonic()
        if self._next_hold is None:
            publishers = [p for p in (self._publisher, self._body_publisher) if p is not None]
            if any(p.get_subscription_count() < self.start_subscribers for p in publishers):
                return
            self.get_logger().info(f"start sample published (path time 0, stamp 0) to "
                                   f"{self.start_subscribers} subscriber(s) of "
                                   + ", ".join(p.topic_name for p in publishers)
                                   + f"; repeated at {1.0 / self._hold_period:g} Hz until /clock")
            self._next_hold = now
        if now >= self._next_hold:
            self._publish(0.0, Time())
            self._held += 1
            self._next_hold = max(self._next_hold + self._hold_period, now)   # no catch-up burst

    def _end_start_wait(self, line: str) -> None:
        self.destroy_timer(self._start_timer)
        self._start_timer = None
        self.get_logger().info(line)

    def _publish(self, t: float, stamp) -> None:
        """The person at path time ``t`` [s], stamped ``stamp``."""
        p = self.path.at(t)
        msg = self._msg
        msg.header.stamp = stamp
        msg.point.x, msg.point.y, msg.point.z = float(p[0]), float(p[1]), float(p[2])
        self._publisher.publish(msg)
        if self.person is not None:
            body = self._body_msg
            body.header.stamp = msg.header.stamp
            for pose, point in zip(body.poses, self.person.at(t)):
                pose.position.x, pose.position.y, pose.position.z = (float(v) for v in point)
            self._body_publisher.publish(body)


def main(args=None) -> int:
    sys.exit(run_node(HumanPublisherNode, NODE_NAME, args))


if __name__ == "__main__":
    main()
