"""/posture_controller/markers: what the controller shows a viewer (RViz, the live view).

Namespaces (shape): ``arm``: LINE_STRIP through the joint origins and tip (id 0) and
SPHERE_LIST at them (id 1); ``human``: SPHERE (DELETE while no person is known);
``force_direction``: ARROW of ``ARROW_LENGTH`` along u from the tip; ``desired_path``:
LINE_STRIP of the trajectory sampled once (in the first array of an episode, then in every
``PATH_MARKER_EVERY``-th); ``force_ellipsoid``: SPHERE at the tip with axes along the
eigenvectors of JJᵀ (core/robot/visual.py); ``contact`` and ``body_points`` (below). All in
frame ``arm_base_link``.

Built and published only while the topic has a subscriber, at ``MARKER_PERIOD`` (wall clock).
While states arrive, a round is built in ``STAGES`` pieces, each in the gap after a control
callback (the node's ``_after_cycle`` calls ``step``), not whenever the timer fires. The round
shows the state of the cycle its first stage ran after; the array is published by the last
stage, serialized from plain values (``marker_cdr``): built as rclpy Marker objects, a round
cost about as much as a control callback to build and as much again to serialize, more than
the gap before the next state.
"""

from __future__ import annotations

import time

import numpy as np
from rclpy.clock import Clock, ClockType
from visualization_msgs.msg import Marker, MarkerArray

from ..core.robot import visual
from ..errors import InvalidInput
from ..interface import MARKERS_TOPIC
from .marker_cdr import MarkerSpec, serialize_marker_array

FRAME = "arm_base_link"   # the LWA4D's base frame; another robot's: the node's ``frame``
MARKER_PERIOD = 0.1      # s (wall): 10 Hz, as RViz users commonly publish heavy markers
PATH_MARKER_EVERY = 10   # marker rounds (~1 s) between two copies of the static desired_path
MARKER_DEFER_MAX_AGE = 0.1   # s (wall): markers wait for the next control callback if one came this recently
ARROW_LENGTH = 0.2
#: the stages of a round, one per gap after a control callback (``ControllerMarkers.step``)
STAGES = ("arm, human, force direction, path", "force ellipsoid", "contact, body points",
          "publish")


def _point(p) -> tuple:
    return float(p[0]), float(p[1]), float(p[2])


class ControllerMarkers:
    """The markers of a ``PostureControllerNode``: its publisher, its timer and the round under
    way. ``pending``: a round is under way while states arrive; the node calls ``step()``
    after a control callback, one stage each time. Each round is a list of ``MarkerSpec``
    serialized in one go (``marker_cdr``), not rclpy Marker objects."""

    def __init__(self, node):
        self.node = node
        self.publisher = node.create_publisher(MarkerArray, MARKERS_TOPIC, 10)
        self._stage = None           # the next stage of the round under way (None: none)
        self._round = None           # (contact values, body points, stamp, specs so far, J, x)
        self._path_cache = None      # (episode, N×3 points) of the desired path
        self._path_rounds = 0        # marker rounds since the path was last sent
        self.timer = node.create_timer(MARKER_PERIOD, self._on_timer,
                                       clock=Clock(clock_type=ClockType.STEADY_TIME))

    @property
    def pending(self) -> bool:
        return self._stage is not None

    def _on_timer(self) -> None:
        """While states arrive, a round is only started: its stages run right after the next
        control callbacks, so the gaps before the next states absorb them, instead of a build
        started just before a state delaying its answer past the period. A round still under
        way (the states stopped mid-round) is finished first."""
        node = self.node
        if self.pending:
            self.build()
        if node._cycles and time.monotonic() - node._last_cycle_wall < MARKER_DEFER_MAX_AGE:
            self._stage = 0
            return
        self.build()

    def build(self) -> None:
        """The round under way, or a new one, built and published now."""
        if self._stage is None:
            self._stage = 0
        while self._stage is not None:
            self.step()

    def step(self) -> None:
        """One stage of the round (``STAGES``): the markers of the latest cycle's arm and
        direction (the round's state), its force ellipsoid, its contact and body points, then
        the publish. A round without a cycle yet or without a subscriber ends at its first
        stage."""
        node, stage = self.node, self._stage
        self._stage = None if stage is None or stage + 1 >= len(STAGES) else stage + 1
        try:
            if stage == 0:
                latest = node._latest
                if latest is None or self.publisher.get_subscription_count() == 0:
                    self._stage = None
                    return
                state, out, stamp_ns, contact = latest
                contact_values = None if contact is None else np.array(contact.values)
                self._round = (contact_values, node._body_points,
                               divmod(int(stamp_ns), 1_000_000_000),
                               self._markers(state, out, node._person_point), state.J.copy(),
                               np.array(out.x, dtype=float))
            elif stage == 1:
                _, _, _, markers, jacobian, tip = self._round
                markers.append(self._ellipsoid_marker(jacobian, tip))
            elif stage == 2:
                contact_values, body_points, _, markers = self._round[:4]
                markers.extend(self._contact_markers(contact_values, body_points))
            elif stage == 3:
                _, _, stamp, markers = self._round[:4]
                self._round = None
                self.publisher.publish(serialize_marker_array(markers, node.frame, stamp))
        except (InvalidInput, ValueError) as exc:
            node.get_logger().warning(f"markers skipped: {exc}", throttle_duration_sec=5.0)
            self._stage = self._round = None

    def _markers(self, state, out, human_point) -> list:
        points = np.asarray(self.node.model.joint_placements(state.q), dtype=float)
        markers = [MarkerSpec("arm", 0, Marker.LINE_STRIP, Marker.ADD, (1.0, 0.55, 0.0, 1.0),
                              (0.04, 0.0, 0.0), points=points),
                   MarkerSpec("arm", 1, Marker.SPHERE_LIST, Marker.ADD, (0.2, 0.2, 0.2, 1.0),
                              (0.07, 0.07, 0.07), points=points)]
        human_color = (0.1, 0.8, 0.2, 0.8)
        markers.append(MarkerSpec("human", 0, Marker.SPHERE, Marker.DELETE, human_color)
                       if human_point is None else
                       MarkerSpec("human", 0, Marker.SPHERE, Marker.ADD, human_color,
                                  (0.15, 0.15, 0.15), _point(human_point)))
        start, end = visual.direction_arrow(out.x, out.u, ARROW_LENGTH)
        markers.append(MarkerSpec("force_direction", 0, Marker.ARROW, Marker.ADD,
                                  (0.9, 0.1, 0.1, 1.0), (0.015, 0.03, 0.04),
                                  points=np.array([start, end], dtype=float)))
        # the path is static per episode (200 points to serialize): in the first array of an
        # episode and then about once a second; viewers keep a marker until replaced
        episode = self.node.session.episode
        self._path_rounds = (self._path_rounds + 1) % PATH_MARKER_EVERY
        cached = self._path_cache
        if cached is None or cached[0] != episode or self._path_rounds == 0:
            if cached is None or cached[0] != episode:
                self._path_cache = cached = (episode, np.asarray(
                    visual.sample_path(self.node.session.trajectory), dtype=float))
            markers.append(MarkerSpec("desired_path", 0, Marker.LINE_STRIP, Marker.ADD,
                                      (0.6, 0.6, 0.6, 1.0), (0.005, 0.0, 0.0),
                                      points=cached[1]))
        return markers

    @staticmethod
    def _ellipsoid_marker(jacobian, tip) -> MarkerSpec:
        """SPHERE at the tip with axes along the eigenvectors of JJᵀ (core/robot/visual.py)."""
        ellipsoid = visual.force_ellipsoid(jacobian)
        return MarkerSpec("force_ellipsoid", 0, Marker.SPHERE, Marker.ADD, (0.2, 0.4, 1.0, 0.35),
                          tuple(float(d) for d in ellipsoid.display_diameters()), _point(tip),
                          tuple(float(c) for c in ellipsoid.quaternion()))

    def _contact_markers(self, contact_values, body_points) -> list:
        """``contact``: LINE_LIST of the closest pair coloured by v_c/v_max (id 0) and
        TEXT_VIEW_FACING with the region and v_max (id 1), DELETE while there is no contact;
        ``body_points``: SPHERE_LIST (0.1 m) at the latest accepted body points."""
        if contact_values is None:
            markers = [MarkerSpec("contact", 0, Marker.LINE_LIST, Marker.DELETE,
                                  (0.5, 0.5, 0.5, 1.0)),
                       MarkerSpec("contact", 1, Marker.TEXT_VIEW_FACING, Marker.DELETE,
                                  (1.0, 1.0, 1.0, 1.0))]
        else:
            geometry = visual.contact_marker(contact_values, self.node.session.body_model.names)
            markers = [MarkerSpec("contact", 0, Marker.LINE_LIST, Marker.ADD,
                                  tuple(float(c) for c in _rgba(*geometry.color)),
                                  (0.01, 0.0, 0.0),
                                  points=np.array([geometry.start, geometry.end], dtype=float)),
                       MarkerSpec("contact", 1, Marker.TEXT_VIEW_FACING, Marker.ADD,
                                  (1.0, 1.0, 1.0, 1.0), (0.0, 0.0, 0.04),
                                  _point(geometry.text_position), text=geometry.text)]
        body_color = (0.1, 0.8, 0.2, 0.6)
        markers.append(MarkerSpec("body_points", 0, Marker.SPHERE_LIST, Marker.DELETE, body_color)
                       if body_points is None else
                       MarkerSpec("body_points", 0, Marker.SPHERE_LIST, Marker.ADD, body_color,
                                  (0.1, 0.1, 0.1),
                                  points=np.asarray(body_points, dtype=float).reshape(-1, 3)))
        return markers


def _rgba(r, g, b, a=1.0) -> tuple:
    return float(r), float(g), float(b), float(a)
