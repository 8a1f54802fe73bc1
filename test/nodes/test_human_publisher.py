"""human_publisher as a real process: fixed point, walk on wall time, walk on /clock, the start
sample before /clock, bad params."""

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from ros_helpers import (RosProbe, domain_id, node_lines, start_node, stop_process,  # noqa: E402
                         wait_until)

from lwa4_posture_control.core.safety.person_path import EllipseWalk, WalkingPerson  # noqa: E402
from lwa4_posture_control.interface import (HUMAN_BODY_POINTS_TOPIC,  # noqa: E402
                                            HUMAN_POSITION_TOPIC)
from lwa4_posture_control.nodes.stamps import (nanoseconds_to_stamp,  # noqa: E402
                                               seconds_to_nanoseconds, stamp_to_nanoseconds,
                                               stamp_to_seconds)

WAIT = 10.0


def _points(messages):
    return np.array([[m.point.x, m.point.y, m.point.z] for m in messages])


def test_fixed_and_walk_on_wall_time(tmp_path):
    from geometry_msgs.msg import PointStamped
    domain = domain_id()
    fixed = start_node("human_publisher", {"mode": "fixed", "position": [0.5, -1.0, 1.1],
                                           "rate": 50.0}, domain=domain, log_dir=tmp_path / "f")
    try:
        with RosProbe(domain, name="human_publisher_test") as probe:
            received = probe.subscribe(HUMAN_POSITION_TOPIC, PointStamped)
            received.wait_for(10, WAIT, "fixed positions")
            assert all(m.header.frame_id == "arm_base_link" for m in received.messages)
            assert _points(received.messages) == pytest.approx(np.tile([0.5, -1.0, 1.1], (len(received), 1)))
            stop_process(fixed)

            received.clear()
            walk = start_node("human_publisher", {"mode": "walk", "period": 2.0, "approach": False,
                                                  "radii": [1.5, 0.7], "center": [0.1, 0.2],
                                                  "height": 1.0, "rate": 100.0},
                              domain=domain, log_dir=tmp_path / "w")
            try:
                received.wait_for(60, WAIT, "walk positions")
            finally:
                assert stop_process(walk) == 0, walk.output()
            p = _points(received.messages)
            on_ellipse = ((p[:, 0] - 0.1) / 1.5) ** 2 + ((p[:, 1] - 0.2) / 0.7) ** 2
            assert on_ellipse == pytest.approx(np.ones(len(p)), abs=1e-9)
            assert np.all(p[:, 2] == 1.0)
            assert np.ptp(p[:, 0]) > 0.5          # it walks
    finally:
        stop_process(fixed)


def test_walk_follows_clock_with_use_sim_time(tmp_path):
    from geometry_msgs.msg import PointStamped, PoseArray
    from rosgraph_msgs.msg import Clock
    domain = domain_id()
    params = {"mode": "walk", "period": 20.0, "use_sim_time": True, "rate": 100.0}
    proc = start_node("human_publisher", params, domain=domain, log_dir=tmp_path)
    path = EllipseWalk(approach_point=(-0.496, 0.0, 0.727), approach_distance=0.25)  # yaml defaults
    person = WalkingPerson(path, reach_distance=0.15)
    try:
        with RosProbe(domain, name="human_clock_test") as probe:
            received = probe.subscribe(HUMAN_POSITION_TOPIC, PointStamped)
            bodies = probe.subscribe(HUMAN_BODY_POINTS_TOPIC, PoseArray)
            clock = probe.publisher("/clock", Clock)
            probe.wait_for_subscribers(clock, 1, WAIT)
            # advance the simulated clock from 3 s; every position must be path.at(its stamp)
            ticks = iter(range(100000))

            def enough():
                t = 3.0 + 0.01 * next(ticks)
                clock.publish(Clock(clock=nanoseconds_to_stamp(seconds_to_nanoseconds(t))))
                return len(received.messages) >= 5 and len(bodies.messages) >= 5
            wait_until(enough, WAIT, f"positions on /clock time\n{proc.output()}", interval=0.01)
            for msg in received.messages:
                t = stamp_to_seconds(msg.header.stamp)
                assert t >= 3.0
                assert _points([msg])[0] == pytest.approx(path.at(t), abs=1e-12)
            chest = {stamp_to_nanoseconds(m.header.stamp): _points([m])[0]
                     for m in received.messages}
            for msg in bodies.messages:   # head, chest, hands: person.at(its stamp)
                t = stamp_to_seconds(msg.header.stamp)
                assert msg.header.frame_id == "arm_base_link"
                points = np.array([[p.position.x, p.position.y, p.position.z] for p in msg.poses])
                assert points == pytest.approx(person.at(t), abs=1e-12)
                ns = stamp_to_nanoseconds(msg.header.stamp)
                if ns in chest:
                    assert np.array_equal(points[1], chest[ns])
    finally:
        assert stop_process(proc) == 0, proc.output()


def _person_at(msg_position, msg_body):
    """(chest, body points) of one /human/position and one /human/body_points message."""
    return (_points([msg_position])[0],
            np.array([[p.position.x, p.position.y, p.position.z] for p in msg_body.poses]))


def _publish_clock_until(clock, from_s, done, what, proc):
    """Advance /clock by 10 ms per poll from ``from_s`` until ``done()``."""
    from rosgraph_msgs.msg import Clock
    ticks = iter(range(100000))

    def advanced():
        t = from_s + 0.01 * next(ticks)
        clock.publish(Clock(clock=nanoseconds_to_stamp(seconds_to_nanoseconds(t))))
        return done()
    wait_until(advanced, WAIT, f"{what}\n{proc.output()}", interval=0.01)


def test_start_sample_is_held_until_every_subscriber_matched_then_repeated_until_clock(tmp_path):
    """wait_for_subscribers: 2 and no /clock: the path's t = 0 sample (stamp 0) goes out once
    the second subscriber matched. That subscriber joins after the first and its QoS is
    volatile, so it receives the sample only if the node held it until then. It is repeated
    (the same sample) until /clock comes; then the walk follows /clock and it stops."""
    from geometry_msgs.msg import PointStamped, PoseArray
    from rosgraph_msgs.msg import Clock
    domain = domain_id()
    params = {"mode": "walk", "period": 20.0, "phase": 0.3, "use_sim_time": True, "rate": 100.0,
              "wait_for_subscribers": 2}
    proc = start_node("human_publisher", params, domain=domain, log_dir=tmp_path)
    path = EllipseWalk(phase=0.3, period=20.0, approach_point=(-0.496, 0.0, 0.727),
                       approach_distance=0.25)   # the yaml's other defaults
    person = WalkingPerson(path, reach_distance=0.15)
    try:
        proc.wait_ready()
        with RosProbe(domain, name="human_start_test") as probe:
            first = [probe.subscribe(t, m) for t, m in ((HUMAN_POSITION_TOPIC, PointStamped),
                                                        (HUMAN_BODY_POINTS_TOPIC, PoseArray))]
            for collector in first:
                probe.wait_for_publishers(collector, 1, WAIT)
            late = [probe.subscribe(t, m) for t, m in ((HUMAN_POSITION_TOPIC, PointStamped),
                                                       (HUMAN_BODY_POINTS_TOPIC, PoseArray))]
            for collector in first + late:
                collector.wait_for(1, WAIT, f"the start sample\n{proc.output()}")
            assert "start sample published (path time 0, stamp 0)" in proc.stderr, proc.output()
            for position, body in (first, late):
                msg, body_msg = position.messages[0], body.messages[0]
                assert stamp_to_nanoseconds(msg.header.stamp) == 0
                assert stamp_to_nanoseconds(body_msg.header.stamp) == 0
                chest, points = _person_at(msg, body_msg)
                assert chest == pytest.approx(path.at(0.0), abs=1e-12)
                assert points == pytest.approx(person.at(0.0), abs=1e-12)
            for collector in first:   # repeated while no /clock: the person stands at the start
                collector.wait_for(3, WAIT, f"the repeated start sample\n{proc.output()}")
            # then the walk follows /clock, and the start sample is not sent again
            clock = probe.publisher("/clock", Clock)
            probe.wait_for_subscribers(clock, 1, WAIT)
            _publish_clock_until(clock, 3.0, lambda: all(
                sum(stamp_to_nanoseconds(m.header.stamp) > 0 for m in c.messages) >= 4
                for c in first + late), "positions on /clock time", proc)
            wait_until(lambda: "/clock arrived after" in proc.stderr, WAIT,
                       f"the node's '/clock arrived' line\n{proc.output()}")
            for collector in first + late:
                stamps = [stamp_to_nanoseconds(m.header.stamp) for m in collector.messages]
                held = stamps.index(next(s for s in stamps if s != 0))
                assert held >= 1 and all(s >= 3_000_000_000 for s in stamps[held:]), stamps
            for held_msg in first[0].messages[:3]:   # the same sample each time
                assert _person_at(held_msg, first[1].messages[0])[0] == pytest.approx(
                    path.at(0.0), abs=1e-12)
    finally:
        assert stop_process(proc) == 0, proc.output()


def test_no_start_sample_once_clock_came_first(tmp_path):
    """A node started into a running simulation sends no t = 0 sample: it would show the
    path's start as the person's position at the current time."""
    from geometry_msgs.msg import PointStamped
    from rosgraph_msgs.msg import Clock
    domain = domain_id()
    params = {"mode": "walk", "use_sim_time": True, "rate": 100.0, "wait_for_subscribers": 1}
    proc = start_node("human_publisher", params, domain=domain, log_dir=tmp_path)
    try:
        proc.wait_ready()
        with RosProbe(domain, name="human_clock_first_test") as probe:
            clock = probe.publisher("/clock", Clock)
            probe.wait_for_subscribers(clock, 1, WAIT)
            _publish_clock_until(clock, 3.0, lambda: "/clock came first" in proc.stderr,
                                 "the node's 'no start sample' line", proc)
            assert "start sample published" not in proc.stderr, proc.output()
            received = probe.subscribe(HUMAN_POSITION_TOPIC, PointStamped)
            _publish_clock_until(clock, 4.0, lambda: len(received) >= 5, "positions", proc)
            stamps = [stamp_to_nanoseconds(m.header.stamp) for m in received.messages]
            assert all(s >= 3_000_000_000 for s in stamps), stamps
    finally:
        assert stop_process(proc) == 0, proc.output()


def test_bad_parameters_exit_2_with_one_line(tmp_path):
    cases = [({"rate": 0.0}, "parameter rate:"), ({"mode": "run"}, "parameter mode:"),
             ({"position": [1.0, 2.0]}, "parameter position:"),
             ({"radii": [1.0, -1.0]}, "parameter radii:"),
             ({"reach_distance": -0.1}, "parameter reach_distance:"),
             ({"wait_for_subscribers": -1}, "parameter wait_for_subscribers:"),
             ({"wait_for_subscribers": 1.5}, "parameter wait_for_subscribers:")]
    procs = [start_node("human_publisher", params, log_dir=tmp_path / str(i))
             for i, (params, _) in enumerate(cases)]
    try:
        for proc, (params, text) in zip(procs, cases):
            assert proc.wait(60.0) == 2, proc.output()
            lines = node_lines(proc.stderr)   # Fast DDS may add its own (ros_helpers)
            assert len(lines) == 1 and lines[0].startswith(f"human_publisher: error: {text}"), lines
            assert "accepted:" in lines[0]
    finally:
        for proc in procs:
            stop_process(proc)


class _PollClock:
    """What ``clock_poll_timeout`` reads: the node clock's time, the publish timer's remaining
    simulated time (the timer is due at ``due_ns``), and the wall clock."""

    def __init__(self, due_ns):
        self.sim_ns, self.wall, self.due_ns = 0, 100.0, due_ns

    def now(self):
        return type("Now", (), {"nanoseconds": self.sim_ns})()

    def time_until_next_call(self):
        return self.due_ns - self.sim_ns


def _poller(monkeypatch, rate=30.0, due_ns=0):
    from types import SimpleNamespace

    from lwa4_posture_control.nodes import human_publisher as hp
    clock = _PollClock(due_ns)
    monkeypatch.setattr(hp.time, "monotonic", lambda: clock.wall)
    node = SimpleNamespace(get_clock=lambda: clock, _timer=clock, _last_read=None, _pace=0.0,
                           clock_poll_period=min(hp.CLOCK_POLL_PERIOD, 0.5 / rate),
                           _half_period_ns=int(0.5e9 / rate))
    return (lambda: hp.HumanPublisherNode.clock_poll_timeout(node)), clock, hp


def test_clock_poll_waits_until_the_publish_is_due_at_the_simulated_pace(monkeypatch):
    """The spin loop's wait between /clock reads: the publish timer's remaining simulated time
    over the pace measured between two reads (capped at half a period of simulated time),
    the fixed 5 ms while no /clock came or the simulation holds."""
    timeout, clock, hp = _poller(monkeypatch, due_ns=40_000_000)
    assert timeout() == hp.CLOCK_POLL_PERIOD            # no /clock yet
    clock.sim_ns = 10_000_000
    assert timeout() == hp.CLOCK_POLL_PERIOD            # first reading: pace unknown
    clock.sim_ns, clock.wall = 20_000_000, clock.wall + 0.005    # 10 ms in 5 ms: pace 2
    # 20 ms until due, capped at half the 1/30 s period (16.67 ms), at pace 2
    assert timeout() == pytest.approx(int(0.5e9 / 30) / 1e9 / 2.0, rel=1e-9)
    clock.sim_ns, clock.wall = 35_000_000, clock.wall + 0.015    # pace 1, 5 ms until due
    assert timeout() == pytest.approx(0.005, rel=1e-6)
    clock.sim_ns, clock.wall = 40_000_000, clock.wall + 0.005    # due now: the shortest wait
    assert timeout() == hp.MIN_CLOCK_POLL_S
    clock.due_ns = 73_000_000
    clock.wall += 0.05                                   # the time holds: pace kept for a while
    assert timeout() == pytest.approx(int(0.5e9 / 30) / 1e9, rel=1e-6)
    clock.wall += hp.PACE_HOLD_S                          # then unknown: the fixed period
    assert timeout() == hp.CLOCK_POLL_PERIOD
    clock.sim_ns, clock.wall = 10_000_000, clock.wall + 0.01    # time went back: unknown
    assert timeout() == hp.CLOCK_POLL_PERIOD
