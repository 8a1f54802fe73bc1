"""recorder node over DDS (isolated domain): a ~1 kHz burst on two topics is recorded
completely, the latched /robot_description and a best-effort topic too; the bag is readable by
rosbags and by the mcap library; a recorder started before its publishers records every message
from the first one on (system topics subscribed at start-up, best-effort adapted, user topics
discovered); an existing output is refused; SIGTERM closes the bag cleanly; after SIGKILL the
analysis gives a partial result with a warning, no traceback."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from ros_helpers import RosProbe, domain_id, start_node, stop_process, wait_until  # noqa: E402

pytest.importorskip("rclpy")

BURST = 1000
TOPICS = ["/joint_states", "/effort_controller/commands", "/robot_description", "/human/position"]
NAMES = [f"arm_{i}_joint" for i in range(1, 8)]


def _ranges(values):
    """[3, 4, 5, 9] -> '3-5, 9'."""
    runs = []
    for v in values:
        if runs and v == runs[-1][1] + 1:
            runs[-1][1] = v
        else:
            runs.append([v, v])
    return ", ".join(f"{a}-{b}" if a != b else f"{a}" for a, b in runs) or "none"


def _stream_qos(depth=None):
    """The product's stream QoS (reliable, keep-last ``STREAM_DEPTH``, 1 s at 1 kHz): the
    publishers' history is what a reliable reader stalled on a loaded machine recovers from."""
    from lwa4_posture_control.nodes.qos import stream_qos
    return stream_qos() if depth is None else stream_qos(depth)


def _wait_recorded(bag, expected):
    """Wait (bounded, 20 s) until the recorder's flushed counts reach ``expected`` {topic: n}:
    an event of the recorder rather than a sleep, since a reader stalled on a loaded machine
    recovers missed samples from the publishers' history only after a heartbeat. The same
    wait as ``lwa4 demo``'s before it stops the nodes; on a timeout the caller's count
    assertion names what is missing."""
    from lwa4_posture_control.app.demo import wait_for_complete_bag
    wait_for_complete_bag(bag, expected, timeout=20.0)


def _recorder(output, log_dir, topics=TOPICS):
    return start_node("recorder", {"output": str(output), "topics": topics, "poll_period": 0.1,
                                   "flush_period": 0.2}, domain=domain_id(), log_dir=log_dir)


def _publish_burst(probe, count, rate=1000.0, with_extras=True, on_step=None):
    """Publish ``count`` JointStates and commands at ``rate`` (and a best-effort
    /human/position every 20th step if ``with_extras``), once the recorder subscribed."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from geometry_msgs.msg import PointStamped
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray
    states = probe.publisher("/joint_states", JointState, _stream_qos())
    commands = probe.publisher("/effort_controller/commands", Float64MultiArray, _stream_qos())
    publishers = [states, commands]
    if with_extras:
        human = probe.publisher("/human/position", PointStamped,
                                QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
        publishers.append(human)
    for pub in publishers:
        probe.wait_for_subscribers(pub, timeout=15.0)
    msg = JointState(name=NAMES, position=[0.0] * 7, velocity=[0.0] * 7, effort=[0.0] * 7)
    start = time.perf_counter()
    for k in range(count):
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(k * 1_000_000, 1_000_000_000)
        msg.position[0] = float(k)
        states.publish(msg)
        commands.publish(Float64MultiArray(data=[float(k)] * 7))
        if with_extras and k % 20 == 0:
            human.publish(PointStamped())
        if on_step is not None:
            on_step(k)
        while time.perf_counter() < start + (k + 1) / rate:
            time.sleep(0.0002)


@pytest.fixture
def latched_description():
    """/robot_description published (transient-local) BEFORE the recorder starts."""
    from rclpy.qos import DurabilityPolicy, QoSProfile
    from std_msgs.msg import String
    with RosProbe(name="description_probe") as probe:
        pub = probe.publisher("/robot_description", String,
                              QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        pub.publish(String(data="<robot name='x'/>"))
        yield probe


def test_burst_recorded_completely_and_sigterm_closes(latched_description, tmp_path):
    bag = tmp_path / "bag"
    rec = _recorder(bag, tmp_path / "logs")
    try:
        _publish_burst(latched_description, BURST)
        _wait_recorded(bag, {"/joint_states": BURST, "/effort_controller/commands": BURST})
        os.killpg(rec.pgid, signal.SIGTERM)
        assert rec.wait(20.0) == 0, rec.output()
    finally:
        stop_process(rec)
    assert "Traceback" not in rec.stderr
    counts = json.loads((bag / "recorder_counts.json").read_text())["topics"]
    assert counts["/joint_states"]["received"] == BURST, rec.output()
    assert counts["/effort_controller/commands"]["received"] == BURST
    assert counts["/robot_description"]["durability"] == "transient_local"
    assert counts["/human/position"]["reliability"] == "best_effort"

    from rosbags.rosbag2 import Reader
    from lwa4_posture_control.analysis.bag import typestore
    store = typestore()
    with Reader(bag) as reader:
        per_topic = {}
        for conn, timestamp, data in reader.messages():
            per_topic.setdefault(conn.topic, []).append((timestamp, data, conn.msgtype))
    assert len(per_topic["/joint_states"]) == BURST
    assert len(per_topic["/effort_controller/commands"]) == BURST
    assert len(per_topic["/robot_description"]) == 1
    assert 0 < len(per_topic["/human/position"]) <= BURST // 20
    for topic, items in per_topic.items():
        times = np.array([t for t, _, _ in items])
        assert np.all(np.diff(times) >= 0), f"bag times of {topic} not monotonic"
    positions = [store.deserialize_cdr(d, ty).position[0] for _, d, ty in per_topic["/joint_states"]]
    assert positions == [float(k) for k in range(BURST)]

    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    with next(bag.glob("*.mcap")).open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        assert {s.encoding for s in reader.get_summary().schemas.values()} == {"ros2msg"}
        decoded = [m.data[0] for _, _, _, m in
                   reader.iter_decoded_messages(["/effort_controller/commands"])]
    assert decoded == [float(k) for k in range(BURST)]


STALL_S = 0.3   # s the recorder is stopped for (SIGSTOP)


def test_recorder_stopped_for_300_ms_mid_burst_loses_no_reliable_message(latched_description,
                                                                         tmp_path):
    """The recorder may lag, it must not lose: a whole-process stall (SIGSTOP, as a loaded
    machine can give it: CI once saw ~250 ms) is recovered from the publishers' history
    (``STREAM_DEPTH``, 1 s at 1 kHz) by the reliable protocol."""
    bag = tmp_path / "bag"
    rec = _recorder(bag, tmp_path / "logs")
    stalled = []

    def stall(k):
        if k == 200:
            os.killpg(rec.pgid, signal.SIGSTOP)
            stalled.append(time.perf_counter())
        elif k == 500:
            # at least the stall meant, however fast the paced burst catches up after a lag
            # (the recorder runs at SCHED_FIFO 20 by default: it preempts this process)
            time.sleep(max(0.0, STALL_S - (time.perf_counter() - stalled[0])))
            os.killpg(rec.pgid, signal.SIGCONT)
            stalled.append(time.perf_counter())
    try:
        _publish_burst(latched_description, BURST, with_extras=False, on_step=stall)
        _wait_recorded(bag, {"/joint_states": BURST, "/effort_controller/commands": BURST})
        os.killpg(rec.pgid, signal.SIGINT)
        assert rec.wait(20.0) == 0, rec.output()
    finally:
        if rec.poll() is None:
            os.killpg(rec.pgid, signal.SIGCONT)
        stop_process(rec)
    assert stalled[1] - stalled[0] >= STALL_S   # the stall happened as meant
    from lwa4_posture_control.analysis.bag import read_bag
    steps = [int(m.position[0]) for m in read_bag(bag).messages("/joint_states")]
    assert steps == list(range(BURST)), (
        f"/joint_states steps missing: {_ranges(sorted(set(range(BURST)) - set(steps)))}\n"
        f"{rec.output()}")
    counts = json.loads((bag / "recorder_counts.json").read_text())["topics"]
    assert counts["/effort_controller/commands"]["received"] == BURST, rec.output()


def test_recorder_started_first_records_from_the_first_message(tmp_path):
    """As in `lwa4 demo`: the publishers start after the recorder; /joint_states and /clock are
    sent once they have their subscriber (sim_arm's wait_for_subscribers): the recorder
    subscribes them only once it has seen their publisher (recorder.GATED_TOPICS), the others
    at start-up. The diagnostics are created just then and used at once, never waited for. The
    latched topic is published at once, the best-effort one (and a user topic, subscribed on
    discovery) once they have a subscriber."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from geometry_msgs.msg import PointStamped
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String
    bag = tmp_path / "bag"
    topics = ["/joint_states", "/clock", "/posture_controller/diagnostics", "/robot_description",
              "/human/position", "/user/extra"]
    count = 500
    expected = {"/joint_states": count, "/clock": count,
                "/posture_controller/diagnostics": count, "/robot_description": 1,
                "/human/position": count // 10, "/user/extra": count // 10}
    rec = _recorder(bag, tmp_path / "logs", topics=topics)
    try:
        wait_until(lambda: "recording /posture_controller/diagnostics" in rec.stderr, 30.0,
                   "the recorder's start-up subscriptions")
        with RosProbe(name="first_probe") as probe:
            wait_until(lambda: probe.node.count_subscribers("/posture_controller/diagnostics"),
                       30.0, "the recorder's start-up subscription in the probe's graph")
            assert probe.node.count_subscribers("/joint_states") == 0, rec.output()
            assert probe.node.count_subscribers("/clock") == 0, rec.output()
            description = probe.publisher("/robot_description", String, QoSProfile(
                depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
            description.publish(String(data="<robot name='first'/>"))
            human = probe.publisher("/human/position", PointStamped, QoSProfile(
                depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
            extra = probe.publisher("/user/extra", String, _stream_qos(100))
            states = probe.publisher("/joint_states", JointState, _stream_qos())
            clock = probe.publisher("/clock", Clock, _stream_qos())
            for pub in (human, extra, states, clock):
                probe.wait_for_subscribers(pub, timeout=15.0)
            # Created now and used at once, never waited for (the recorder is known already,
            # so it matches its start-up subscription on creation).
            diagnostics = probe.publisher("/posture_controller/diagnostics", JointState,
                                          _stream_qos())
            msg = JointState(name=NAMES, position=[0.0] * 7, velocity=[0.0] * 7,
                             effort=[0.0] * 7)
            diag = JointState(name=["objective"], position=[0.0])
            start = time.perf_counter()
            for k in range(count):
                msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(k * 1_000_000, 10 ** 9)
                diag.header.stamp = msg.header.stamp
                msg.position[0] = diag.position[0] = float(k)
                clock.publish(Clock(clock=msg.header.stamp))
                states.publish(msg)
                diagnostics.publish(diag)
                if k % 10 == 0:
                    human.publish(PointStamped())
                    extra.publish(String(data=str(k)))
                while time.perf_counter() < start + (k + 1) / 1000.0:
                    time.sleep(0.0002)
            _wait_recorded(bag, {t: n for t, n in expected.items() if t != "/human/position"})
            os.killpg(rec.pgid, signal.SIGINT)
            assert rec.wait(20.0) == 0, rec.output()
    finally:
        stop_process(rec)
    summary = json.loads((bag / "recorder_counts.json").read_text())
    received = {t: v["received"] for t, v in summary["topics"].items()}
    # Best effort promises no delivery: a reader starved on a loaded machine may miss some of
    # them (CI once recorded 33 of 50 after a stall of the recorder). Recorded, with the adapted
    # QoS, is what this test asks of it; every reliable message is counted exactly.
    best_effort = received.get("/human/position", 0)
    assert 1 <= best_effort <= count // 10, rec.output()
    expected["/human/position"] = best_effort
    if received != expected:
        from lwa4_posture_control.analysis.bag import read_bag
        steps = [int(m.position[0]) for m in read_bag(bag).messages("/joint_states")]
        missing = sorted(set(range(count)) - set(steps))
        pytest.fail(f"recorded {received}, expected {expected}; /joint_states steps missing: "
                    f"{_ranges(missing)}\n{rec.output()}")
    assert summary["topics"]["/human/position"]["reliability"] == "best_effort"
    assert summary["topics"]["/robot_description"]["durability"] == "transient_local"
    assert summary["topics"]["/joint_states"]["reliability"] == "reliable"
    from lwa4_posture_control.analysis.bag import read_bag
    contents = read_bag(bag)
    assert {t: r.count for t, r in contents.topics.items()} == received
    first = [m.position[0] for m in contents.messages("/posture_controller/diagnostics")][:3]
    assert first == [0.0, 1.0, 2.0]
    assert contents.messages("/clock")[0].clock.nanosec == 0


def test_existing_output_refused(tmp_path):
    existing = tmp_path / "existing"
    existing.mkdir()
    rec = _recorder(existing, tmp_path / "logs")
    code = rec.wait(30.0)
    assert code == 2, rec.output()
    lines = rec.stderr.strip().splitlines()
    assert lines and lines[-1].startswith("recorder: error: parameter output:"), rec.output()
    assert "Traceback" not in rec.stderr
    assert list(existing.iterdir()) == []


def test_sigkilled_recorder_gives_partial_analysis(tmp_path):
    bag = tmp_path / "bag"
    rec = _recorder(bag, tmp_path / "logs", topics=TOPICS[:2])
    try:
        with RosProbe(name="burst_probe") as probe:
            _publish_burst(probe, 600, with_extras=False)
            # Past two flush periods, so the burst is on disk; then kill without warning.
            wait_until(lambda: next(bag.glob("*.mcap")).stat().st_size > 100_000, 10.0,
                       "flushed MCAP data")
            time.sleep(0.5)
            os.killpg(rec.pgid, signal.SIGKILL)
            rec.popen.wait(10.0)
    finally:
        stop_process(rec)
    assert not (bag / "metadata.yaml").exists()
    proc = subprocess.run([sys.executable, "-m", "lwa4_posture_control.app.cli", "analyze", str(bag),
                           "--out", str(tmp_path / "out"), "--no-figures"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr + proc.stdout
    assert "metadata.yaml missing" in proc.stdout
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert 0 < metrics["bag"]["topics"]["/joint_states"]["count"] <= 600
