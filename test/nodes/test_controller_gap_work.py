"""What posture_controller does besides the control step, counted per cycle (in process, no
timing): the auxiliary topics on their own phases, the person's 30 Hz messages offered once per
tick in the gap after a callback, the markers built in stages, one piece of work per gap.

The node is built in this process (its own ROS domain) and its callbacks are called directly
with serialized messages, one 1 kHz state after the other, as the spin loop would; the
wall-clock rules that tell a running loop from an idle one are pinned to "running".
"""

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from ros_helpers import domain_id, wait_until  # noqa: E402

from lwa4_posture_control.core.offline.experiment import PAPER_Q0  # noqa: E402
from lwa4_posture_control.interface import AUXILIARY_TOPICS  # noqa: E402
from lwa4_posture_control.nodes import posture_controller, posture_controller_markers  # noqa: E402

CYCLES = 400
PERSON_EVERY = 33          # cycles between the person's ticks (30 Hz at 1 kHz)
MARKERS_EVERY = 100        # cycles between marker rounds (10 Hz)
JOINTS = [f"arm_{i}_joint" for i in range(1, 8)]


def _state(k):
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    msg = JointState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(k * 1_000_000, 1_000_000_000)
    msg.name = JOINTS
    msg.position = [float(v) + 0.001 * np.sin(0.01 * k) for v in PAPER_Q0]
    msg.velocity = [0.0] * 7
    return serialize_message(msg)


def _person(frame):
    from geometry_msgs.msg import Pose, PoseArray, PointStamped
    from rclpy.serialization import serialize_message
    point = PointStamped()
    point.header.frame_id = frame
    point.point.x, point.point.y, point.point.z = 0.6, 0.3, 0.7
    body = PoseArray()
    body.header.frame_id = frame
    body.poses = [Pose() for _ in range(4)]
    for i, pose in enumerate(body.poses):
        pose.position.x, pose.position.y, pose.position.z = 0.6, 0.3 + 0.05 * i, 1.1 - 0.2 * i
    return serialize_message(point), serialize_message(body)


@pytest.fixture(scope="module")
def run():
    """Drive CYCLES states through an in-process controller; returns what happened per cycle."""
    import rclpy
    from rclpy.serialization import serialize_message
    from rclpy.signals import SignalHandlerOptions
    from visualization_msgs.msg import MarkerArray
    mp = pytest.MonkeyPatch()
    mp.setattr(posture_controller, "PERSON_DEFER_S", 1e9)          # a loop is running
    mp.setattr(posture_controller_markers, "MARKER_DEFER_MAX_AGE", 1e9)
    mp.setattr(posture_controller, "warm_up_kernels", lambda node: None)
    # realtime_priority 0: the default (SCHED_FIFO 50) would make this pytest process, and
    # every process it starts afterwards, a realtime one
    rclpy.init(args=["test", "--ros-args", "-p", "wait_for_command_subscribers:=0",
                     "-p", "wait_for_diagnostics_subscribers:=0", "-p", "realtime_priority:=0"],
               domain_id=domain_id(), signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = posture_controller.PostureControllerNode()
        import os
        assert os.sched_getscheduler(0) == os.SCHED_OTHER, "the test process turned realtime"
        viewer = rclpy.create_node("gap_work_viewer")
        viewer.create_subscription(MarkerArray, "/posture_controller/markers", lambda m: None, 10)
        wait_until(lambda: node.markers.publisher.get_subscription_count() >= 1, 10.0,
                   "the markers' subscriber")
        events, cycle = [], [0]          # (cycle, what) of every publish and gap job

        def wrap(obj, name, what):
            original = getattr(obj, name)

            def counted(*args, **kwargs):   # a copy: the markers reuse their objects
                events.append((cycle[0], what, tuple(serialize_message(a) if
                                                     isinstance(a, MarkerArray) else a
                                                     for a in args)))
                return original(*args, **kwargs)
            mp.setattr(obj, name, counted)

        wrap(node.session, "offer_person", "offer")
        wrap(node.markers, "step", "marker stage")
        wrap(node.markers.publisher, "publish", "markers")
        node._auxiliary = [(message, (lambda send, i: lambda payload: (
            events.append((cycle[0], AUXILIARY_TOPICS[i], ())), send(payload)))(send, i), field)
            for i, (message, send, field) in enumerate(node._auxiliary)]
        position, body = _person(node.frame)
        states = {}
        for k in range(CYCLES):
            cycle[0] = k
            if k and k % MARKERS_EVERY == 0:
                node.markers._on_timer()           # the 10 Hz timer fires between two cycles
            node._on_joint_state(_state(k))
            state, _, stamp_ns, contact = node._latest
            states[k] = (state.q.copy(), stamp_ns, contact is not None)
            if k % PERSON_EVERY == 1:              # the tick's two messages, in the gap
                node._on_person_position(position)
                node._on_body_points(body)
        yield node, events, states
        viewer.destroy_node()
        node.destroy_node()
    finally:
        mp.undo()
        rclpy.try_shutdown()


def _per_cycle(events, kinds):
    counts = {}
    for k, what, _ in events:
        if what in kinds:
            counts[k] = counts.get(k, 0) + 1
    return counts


def test_each_auxiliary_topic_at_its_rate_and_never_two_in_one_cycle(run):
    node, events, _ = run
    rate = 1e9 / node._auxiliary_phases.period_ns
    for topic in AUXILIARY_TOPICS:
        n = sum(1 for _, what, _ in events if what == topic)
        assert abs(n - CYCLES * rate / 1000) <= 1, (topic, n)
    per_cycle = _per_cycle(events, set(AUXILIARY_TOPICS))
    assert per_cycle[0] == len(AUXILIARY_TOPICS)      # the first state starts every topic
    assert max(n for k, n in per_cycle.items() if k > 0) == 1


def test_one_offer_per_person_tick_in_the_gap_after_the_next_callback(run):
    node, events, states = run
    offers = [(k, args) for k, what, args in events if what == "offer"]
    ticks = [k for k in range(CYCLES) if k % PERSON_EVERY == 1]
    # both messages arrived after cycle k's callback: offered together after cycle k + 1's
    assert [k for k, _ in offers] == [k + 1 for k in ticks if k + 1 < CYCLES]
    assert all(human is not None and points is not None for _, (human, points) in offers)
    # the step after each offer evaluates the person (fresh): a contact every cycle from then
    assert all(states[k][2] for k in range(ticks[0] + 2, CYCLES))
    assert not states[ticks[0] + 1][2]


def test_at_most_one_piece_of_work_per_gap(run):
    _, events, _ = run
    gap = _per_cycle(events, {"offer", "marker stage"})
    assert max(gap.values()) == 1
    stages = {k for k, what, _ in events if what == "marker stage"}
    assert 101 in {k for k, what, _ in events if what == "offer"} and 101 not in stages
    assert {100, 102, 103, 104} <= stages


def test_markers_are_built_in_stages_from_one_cycle_and_published_once_a_round(run):
    node, events, states = run
    from rclpy.serialization import deserialize_message
    from visualization_msgs.msg import MarkerArray
    published = [(k, deserialize_message(args[0], MarkerArray))
                 for k, what, args in events if what == "markers"]
    rounds = [k for k in range(1, CYCLES) if k % MARKERS_EVERY == 0]
    assert len(published) == len(rounds)
    stages = sorted(k for k, what, _ in events if what == "marker stage")
    for start, (k, array) in zip(rounds, published):
        # one stage per gap from the timer's cycle on (the person offer after cycle 101 takes
        # that gap: the stages of the round at 100 run after 100, 102, 103 and 104)
        n = len(posture_controller_markers.STAGES)
        mine = [s for s in stages if start <= s < start + 10][:n]
        assert len(mine) == n and k == mine[-1] and len(set(mine)) == n
        q, stamp_ns, _ = states[mine[0]]       # the state of the first stage's cycle
        arm = next(m for m in array.markers if m.ns == "arm" and m.type == m.LINE_STRIP)
        assert arm.header.stamp.sec * 10**9 + arm.header.stamp.nanosec == stamp_ns
        expected = node.model.joint_placements(q)
        np.testing.assert_array_equal([[p.x, p.y, p.z] for p in arm.points], expected)
        assert {m.ns for m in array.markers} >= {"arm", "human", "force_direction",
                                                 "force_ellipsoid", "contact", "body_points"}
