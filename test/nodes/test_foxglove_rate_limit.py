"""foxglove_server's per-channel rate limit (``max_rate``), counted, not timed.

An in-test publisher sends N joint states on two topics (stamps 1 ms apart in simulated time)
while a WebSocket client watches both channels and the recorder records both. With
``max_rate`` R the client gets at most one message per 1/R s slot of the server's receive
clock on each channel (the log time it is sent with), so over any span of T s at most
ceil(T·R) + 1; each is a published message, unchanged, newest first. With ``max_rate`` 0 it
gets every one of the N. The recorder, beside the thinned server, stores all N on each topic.
No wall-clock figure is asserted: the slots are computed from the log times the client sees.
"""

import asyncio
import math
import sys
import time
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from foxglove_client import Client, free_port  # noqa: E402
from ros_helpers import RosProbe, domain_id, start_node, stop_process, wait_until  # noqa: E402

pytest.importorskip("rclpy")
pytest.importorskip("foxglove")
pytest.importorskip("websockets")

from lwa4_posture_control import resources  # noqa: E402
from lwa4_posture_control.analysis.bag import read_bag, typestore  # noqa: E402
from lwa4_posture_control.interface import DIAGNOSTICS_TOPIC, JOINT_STATES_TOPIC  # noqa: E402
from lwa4_posture_control.nodes.rate_limit import NS_PER_S  # noqa: E402
from lwa4_posture_control.nodes.recorder import received_counts  # noqa: E402

TOPICS = (JOINT_STATES_TOPIC, DIAGNOSTICS_TOPIC)   # both sensor_msgs/JointState
MAX_RATE = 20.0          # Hz: the limit under test
LIMITED_N = 1500         # messages per topic while the limit is on (≥ 1.5 s of publishing)
EVERY_N = 300            # ... with max_rate 0
PACE_S = 0.001           # s between two publishes (a 1 kHz stream; its accuracy is not used)
MIN_SERVED = 5           # messages per channel the limited client must have got at least
TIMEOUT = 60.0           # s, every wait


def _stamp_ns(payload: bytes) -> int:
    stamp = typestore().deserialize_cdr(payload, "sensor_msgs/msg/JointState").header.stamp
    return stamp.sec * NS_PER_S + stamp.nanosec


def _publish(publishers, count: int) -> list[int]:
    from sensor_msgs.msg import JointState
    msg = JointState(name=[f"arm_{i}_joint" for i in range(1, 8)], position=[0.0] * 7)
    stamps = []
    for k in range(count):
        stamp = k * 1_000_000                       # 1 ms of simulated time per message
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, NS_PER_S)
        msg.position[0] = float(k)
        for pub in publishers:
            pub.publish(msg)
        stamps.append(stamp)
        time.sleep(PACE_S)
    return stamps


def _watch_while_publishing(port, probe, publishers, count, readers, done) -> tuple:
    """Client on both channels; once the server (and the recorder) matched the publishers,
    publish ``count`` on each; receive until ``done(client)`` after the last publish."""
    ids = {topic: i for i, topic in enumerate(TOPICS, 1)}

    async def scenario():
        client = await Client.connect(port)
        await client.subscribe(ids)
        # the server subscribes on DDS at its next poll once the channel is watched
        for pub in publishers:
            await asyncio.to_thread(probe.wait_for_subscribers, pub, readers, TIMEOUT)
        publishing = asyncio.ensure_future(asyncio.to_thread(_publish, publishers, count))
        await client.until(lambda: publishing.done() and done(client, ids),
                           "the client's messages after the last publish", TIMEOUT)
        stamps = await publishing
        await client.ws.close()
        return client, ids, stamps
    return asyncio.run(asyncio.wait_for(scenario(), 3 * TIMEOUT))


def _server(port: int, max_rate: float, log_dir: Path):
    server = start_node("foxglove_server", {"port": port, "max_rate": max_rate},
                        params_file=resources.config_path("foxglove_server.yaml"),
                        domain=domain_id(), log_dir=log_dir)
    wait_until(lambda: "serving" in server.stderr or server.poll() is not None, TIMEOUT,
               "foxglove_server's 'serving' line")
    assert server.poll() is None, server.output()
    return server


def _publishers(probe):
    """Reliable publishers that keep every message of a run: a recorder that falls behind (it
    runs below the loops' priority, and a loaded machine starves it) catches up from their
    history instead of losing what a keep-last 100 writer overwrote."""
    from sensor_msgs.msg import JointState
    from lwa4_posture_control.nodes.qos import stream_qos
    return [probe.publisher(topic, JointState, stream_qos(LIMITED_N)) for topic in TOPICS]


def test_client_sees_at_most_the_rate_per_channel_and_the_recorder_everything(tmp_path):
    port, bag = free_port(), tmp_path / "bag"
    with RosProbe(name="rate_limit_probe") as probe:
        publishers = _publishers(probe)
        server = _server(port, MAX_RATE, tmp_path)
        recorder = start_node("recorder", {"output": str(bag), "topics": list(TOPICS)},
                              params_file=resources.config_path("recorder.yaml"),
                              domain=domain_id(), log_dir=tmp_path)
        try:
            recorder.wait_ready()
            client, ids, stamps = _watch_while_publishing(
                port, probe, publishers, LIMITED_N, readers=2,
                done=lambda c, ids: all(c.count(i) >= MIN_SERVED for i in ids.values()))
            wait_until(lambda: all(received_counts(bag).get(t, 0) >= LIMITED_N for t in TOPICS),
                       TIMEOUT, f"{LIMITED_N} messages per topic at the recorder")
        finally:
            stop_process(recorder)
            stop_process(server)
    period_ns = round(NS_PER_S / MAX_RATE)
    published = set(stamps)
    for topic, sub in ids.items():
        log_times = [t for s, t, _ in client.messages if s == sub]
        served = [_stamp_ns(data) for s, _, data in client.messages if s == sub]
        slots = [t // period_ns for t in log_times]
        assert slots == sorted(set(slots)), f"{topic}: two messages in one 1/{MAX_RATE:g} s slot"
        span_s = (log_times[-1] - log_times[0]) / NS_PER_S
        assert len(served) <= math.ceil(span_s * MAX_RATE) + 1, (topic, len(served), span_s)
        assert len(served) >= MIN_SERVED
        assert set(served) <= published and served == sorted(set(served)), topic
        # thinned indeed: served/published is about MAX_RATE over the publishing pace (1 kHz
        # asked; a loaded machine slowed the probe's 1 ms sleeps to ~200 Hz), so under half
        # unless the pace fell below 2·MAX_RATE (40 Hz: 1500 messages in over 37 s)
        assert len(served) < len(published) / 2, (topic, len(served))
    contents = read_bag(bag, decode=TOPICS)
    for topic in TOPICS:
        assert contents.topics[topic].count == LIMITED_N, topic
        recorded = [m.header.stamp.sec * NS_PER_S + m.header.stamp.nanosec
                    for m in contents.messages(topic)]
        assert sorted(recorded) == stamps, topic


def test_max_rate_zero_serves_every_message(tmp_path):
    port = free_port()
    with RosProbe(name="rate_limit_probe_all") as probe:
        publishers = _publishers(probe)
        server = _server(port, 0.0, tmp_path)
        try:
            assert "every message (max_rate 0)" in server.stderr, server.output()
            client, ids, stamps = _watch_while_publishing(
                port, probe, publishers, EVERY_N, readers=1,
                done=lambda c, ids: all(c.count(i) >= EVERY_N for i in ids.values()))
        finally:
            stop_process(server)
    for topic, sub in ids.items():
        served = [_stamp_ns(data) for s, _, data in client.messages if s == sub]
        assert served == stamps, (topic, len(served), len(stamps))
