"""/posture_controller/markers: what the controller shows a viewer (RViz, the live view).

Namespaces (shape): ``arm``: LINE_STRIP through the joint origins and tip (id 0) and
SPHERE_LIST at them (id 1); ``human``: SPHERE (DELETE while no person is known);
``force_direction``: ARROW of ``ARROW_LENGTH`` along u from the tip; ``desired_path``:
LINE_STRIP of the trajectory sampled once (in the first array of an episode, then in every
``PATH_MARKER_EVERY``-th); ``force_ellipsoid``: SPHERE at the tip with axes along the
eigenvectors of JJᵀ (core/robot/visual.py); ``contact`` and ``body_points`` (below). All in
frame ``arm_base_link``.

Built and published only while the topic has a subscriber, at ``MARKER_PERIOD`` (wall clock),
and while states arrive right after a control callback, in the gap before the next state,
not whenever the timer fires: a MarkerArray is costly to build in the control thread.
"""

from __future__ import annotations

import time

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point
from rclpy.clock import Clock, ClockType
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from ..core.robot import visual
from ..errors import InvalidInput
from ..interface import MARKERS_TOPIC
from .stamps import nanoseconds_to_stamp

FRAME = "arm_base_link"   # the LWA4D's base frame; another robot's: the node's ``frame``
MARKER_PERIOD = 0.1      # s (wall): 10 Hz, as RViz users commonly publish heavy markers
PATH_MARKER_EVERY = 10   # marker rounds (~1 s) between two copies of the static desired_path
MARKER_DEFER_MAX_AGE = 0.1   # s (wall): markers wait for the next control callback if one came this recently
ARROW_LENGTH = 0.2


def _rgba(r, g, b, a=1.0) -> ColorRGBA:
    return ColorRGBA(r=float(r), g=float(g), b=float(b), a=float(a))


class ControllerMarkers:
    """The markers of a ``PostureControllerNode``: its publisher, its timer and the Marker
    objects, reused round after round. ``due``: the timer fired while states arrive; the node
    calls ``build()`` after its next control callback."""

    def __init__(self, node):
        self.node = node
        self.publisher = node.create_publisher(MarkerArray, MARKERS_TOPIC, 10)
        self.due = False
        self._cache = {}             # (ns, id) -> Marker
        self._path_cache = None      # (episode, Marker) of the desired path
        self._path_rounds = 0        # marker rounds since the path was last sent
        self.timer = node.create_timer(MARKER_PERIOD, self._on_timer,
                                       clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _on_timer(self) -> None:
        """While states arrive, the markers are only marked due and built right after the next
        control callback: the gap before the next state then absorbs them, instead of a build
        started just before a state delaying its answer past the period."""
        node = self.node
        if node._cycles and time.monotonic() - node._last_cycle_wall < MARKER_DEFER_MAX_AGE:
            self.due = True
            return
        self.build()

    def build(self) -> None:
        """Build and publish one MarkerArray of the node's latest cycle, if anyone listens."""
        self.due = False
        node = self.node
        latest = node._latest
        if latest is None or self.publisher.get_subscription_count() == 0:
            return
        state, out, stamp_ns, contact = latest
        stamp = nanoseconds_to_stamp(stamp_ns, Time())
        try:
            markers = (self._markers(state, out, stamp, node._person_point)
                       + self._contact_markers(contact, stamp, node._body_points))
        except (InvalidInput, ValueError) as exc:
            node.get_logger().warning(f"markers skipped: {exc}", throttle_duration_sec=5.0)
            return
        self.publisher.publish(MarkerArray(markers=markers))

    def _marker(self, ns: str, marker_id: int, kind: int, stamp, color: ColorRGBA) -> Marker:
        """The Marker of (ns, id), made once and reused (ADD, ``color``, ``stamp``); the caller
        sets what it shows (building a Marker is costly, and nine of them per round run in the
        control thread)."""
        m = self._cache.get((ns, marker_id))
        if m is None:
            m = self._cache[(ns, marker_id)] = Marker(ns=ns, id=marker_id, type=kind)
            m.header.frame_id = self.node.frame
            m.pose.orientation.w = 1.0
        m.action, m.color, m.header.stamp = Marker.ADD, color, stamp
        return m

    def _markers(self, state, out, stamp, human_point) -> list:
        points = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2]))
                  for p in self.node.model.joint_placements(state.q)]
        links = self._marker("arm", 0, Marker.LINE_STRIP, stamp, _rgba(1.0, 0.55, 0.0))
        links.scale.x = 0.04
        links.points = points
        joints = self._marker("arm", 1, Marker.SPHERE_LIST, stamp, _rgba(0.2, 0.2, 0.2))
        joints.scale.x = joints.scale.y = joints.scale.z = 0.07
        joints.points = points
        markers = [links, joints]

        human = self._marker("human", 0, Marker.SPHERE, stamp, _rgba(0.1, 0.8, 0.2, 0.8))
        if human_point is None:
            human.action = Marker.DELETE
        else:
            human.pose.position = Point(x=float(human_point[0]), y=float(human_point[1]),
                                        z=float(human_point[2]))
            human.scale.x = human.scale.y = human.scale.z = 0.15
        markers.append(human)

        start, end = visual.direction_arrow(out.x, out.u, ARROW_LENGTH)
        arrow = self._marker("force_direction", 0, Marker.ARROW, stamp, _rgba(0.9, 0.1, 0.1))
        arrow.points = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in (start, end)]
        arrow.scale.x, arrow.scale.y, arrow.scale.z = 0.015, 0.03, 0.04
        markers.append(arrow)

        # the path is static per episode (200 points to serialize): in the first array of an
        # episode and then about once a second; viewers keep a marker until replaced
        cached = self._path_cache
        self._path_rounds = (self._path_rounds + 1) % PATH_MARKER_EVERY
        if cached is None or cached[0] != self.node.session.episode or self._path_rounds == 0:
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

    def _contact_markers(self, contact, stamp, body_points) -> list:
        """``contact``: LINE_LIST of the closest pair coloured by v_c/v_max (id 0) and
        TEXT_VIEW_FACING with the region and v_max (id 1), DELETE while there is no contact;
        ``body_points``: SPHERE_LIST (0.1 m) at the latest accepted body points."""
        line = self._marker("contact", 0, Marker.LINE_LIST, stamp, _rgba(0.5, 0.5, 0.5))
        text = self._marker("contact", 1, Marker.TEXT_VIEW_FACING, stamp, _rgba(1.0, 1.0, 1.0))
        if contact is None:
            line.action = text.action = Marker.DELETE
        else:
            geometry = visual.contact_marker(contact.values, self.node.session.body_model.names)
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
        if body_points is None:
            body.action = Marker.DELETE
        else:
            body.scale.x = body.scale.y = body.scale.z = 0.1
            body.points = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2]))
                           for p in body_points]
        return [line, text, body]

    def _path_marker(self, stamp) -> Marker:
        cached = self._path_cache
        if cached is None or cached[0] != self.node.session.episode:
            marker = self._marker("desired_path", 0, Marker.LINE_STRIP, stamp, _rgba(0.6, 0.6, 0.6))
            marker.scale.x = 0.005
            marker.points = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2]))
                             for p in visual.sample_path(self.node.session.trajectory)]
            self._path_cache = cached = (self.node.session.episode, marker)
        cached[1].header.stamp = stamp
        return cached[1]
