"""recorder: records this package's topics into a rosbag2 MCAP bag (``analysis.bag.BagWriter``).

Parameters (config/recorder.yaml):
    output (string): bag directory to create; "" = ``lwa4_<YYYYmmdd_HHMMSS>`` in the working
        directory. An existing path is refused (one-line error, exit 2): bags are never
        overwritten.
    topics (string[]): topics to record; every topic of the system by default. Topics that
        appear later are picked up (discovery poll).
    poll_period (s): how often the ROS graph is polled for configured topics (default 0.5).
    flush_period (s): how often the pending MCAP chunk is written out (default 0.5), so a
        recorder killed with SIGKILL loses at most about this much.
    depth (int): keep-last history depth of every subscription (default 1000: 1 s at 1 kHz).

Messages are stored serialized as they arrive (raw subscriptions, no deserialisation). The
bag time of each message is its DDS receive time (wall clock, ns), as rosbag2 does; the header
stamps inside the messages (simulated time) are what the analysis uses.

QoS: a topic is subscribed once it has a publisher, matching what its publishers offer:
reliable unless some publisher is best-effort (a reliable subscription would not match it),
transient-local if every publisher is (/robot_description: the latched message is received
even if published before the recorder started), else volatile. The offered QoS is stored in the
bag (``offered_qos_profiles``) so ``ros2 bag play`` can reproduce it.

On SIGINT/SIGTERM the queues are drained, the bag is closed (MCAP summary, metadata.yaml) and
the per-topic counts are logged and written to ``<bag>/recorder_counts.json``::

    {"bag": ..., "topics": {"/joint_states": {"type": ..., "received": N, "reliability": ...,
     "durability": ...}, ...}, "not_seen": [...], "wall_start_ns": ..., "wall_stop_ns": ...,
     "cpu_s": ...}
"""

from __future__ import annotations

import importlib
import json
import resource
import sys
import time
from pathlib import Path

from . import common
from .common import StartupError
from ..analysis.bag import SYSTEM_TOPICS, BagWriter, typestore
from ..errors import BagError

NODE_NAME = "recorder"
COUNTS_FILE = "recorder_counts.json"
BATCH_PERIOD = 0.005   # s between batches of takes (the history depth covers far longer)
DEFAULTS = {
    "output": "",
    "topics": list(SYSTEM_TOPICS),
    "poll_period": 0.5,
    "flush_period": 0.5,
    "depth": 1000,
}


def default_output() -> str:
    return time.strftime("lwa4_%Y%m%d_%H%M%S")


def _offered_qos(infos):
    """The publishers' QoS as ``rosbags`` Qos records (times left at 0 = unspecified)."""
    try:
        from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness,
                                        QosReliability, QosTime)
        zero = QosTime(0, 0)
        return [Qos(QosHistory(int(i.qos_profile.history)), int(i.qos_profile.depth),
                    QosReliability(int(i.qos_profile.reliability)),
                    QosDurability(int(i.qos_profile.durability)), zero, zero,
                    QosLiveliness(int(i.qos_profile.liveliness)), zero, False) for i in infos]
    except Exception:  # QoS metadata is informative only
        return []


def _unused_callback(_msg):
    pass


def message_class(msgtype: str):
    """The rclpy message class of ``pkg/msg/Type``."""
    package, _, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)


class Recorder:
    """The recorder node (a thin layer over ``BagWriter``); built by ``run_node``."""

    def __init__(self):
        from rclpy.node import Node
        self.node = Node(NODE_NAME)
        # Subscriptions live on a second, hidden node that no executor waits on (see take_all).
        self.data_node = Node(f"_{NODE_NAME}_data", start_parameter_services=False)
        self.active = []
        params = common.declare_parameters(self.node, DEFAULTS)
        topics = common.string_list(params, "topics")
        bad = [t for t in topics if not t.startswith("/")]
        if bad:
            raise StartupError("topics", f"not absolute topic names: {bad!r}",
                               "absolute names such as /joint_states")
        self.poll_period = common.number(params, "poll_period", minimum=0.0,
                                         exclusive_minimum=True, unit="s")
        self.flush_period = common.number(params, "flush_period", minimum=0.0,
                                          exclusive_minimum=True, unit="s")
        self.depth = common.number(params, "depth", minimum=1, integer=True)
        output = common.text(params, "output") or default_output()
        self.output = Path(output)
        if self.output.exists():
            raise StartupError("output", f"{self.output} exists already",
                               "a path that does not exist (bags are never overwritten)")
        try:
            self.writer = BagWriter(self.output, typestore())
        except BagError as exc:
            raise StartupError("output", str(exc), "a new directory path") from None
        self.topics = topics
        self.subscriptions = {}   # topic -> (subscription, qos description)
        self.connections = {}
        self.received = {t: 0 for t in topics}
        self.types = {}
        self.wall_start_ns = time.time_ns()
        self.cpu_start = self._cpu()
        self.closed = False
        self.node.get_logger().info(f"recording {len(topics)} topics to {self.output}")
        self.discover()

    @staticmethod
    def _cpu() -> float:
        usage = resource.getrusage(resource.RUSAGE_SELF)
        return usage.ru_utime + usage.ru_stime

    # -- discovery ---------------------------------------------------------------------------
    def discover(self) -> None:
        """Subscribe to every configured topic that now has a publisher and a known type."""
        pending = [t for t in self.topics if t not in self.subscriptions]
        if not pending:
            return
        known = dict(self.node.get_topic_names_and_types())
        for topic in pending:
            types = known.get(topic)
            if not types:
                continue
            infos = self.node.get_publishers_info_by_topic(topic)
            if not infos:
                continue
            if len(types) > 1:
                self.node.get_logger().warning(
                    f"{topic} has several types {types}; recording {types[0]}",
                    throttle_duration_sec=2.0)
            self._subscribe(topic, types[0], infos)

    def _subscribe(self, topic: str, msgtype: str, infos) -> None:
        from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy)
        store_type = msgtype if "/msg/" in msgtype else msgtype.replace("/", "/msg/", 1)
        try:
            msg_class = message_class(store_type)
            connection = self.writer.add_topic(topic, store_type, _offered_qos(infos))
        except (BagError, AttributeError, ModuleNotFoundError, ValueError) as exc:
            self.node.get_logger().warning(f"not recording {topic}: {exc}",
                                           throttle_duration_sec=2.0)
            self.subscriptions[topic] = (None, "unsupported type")
            return
        reliable = all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
        latched = all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
        qos = QoSProfile(
            depth=self.depth, history=HistoryPolicy.KEEP_LAST,
            reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
            durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
        # On the data node, never spun: ``take_all`` takes its messages (the callback is unused).
        sub = self.data_node.create_subscription(msg_class, topic, _unused_callback, qos, raw=True)
        self.active.append((topic, sub, connection))
        description = {"reliability": "reliable" if reliable else "best_effort",
                       "durability": "transient_local" if latched else "volatile"}
        self.subscriptions[topic] = (sub, description)
        self.types[topic] = store_type
        self.node.get_logger().info(f"recording {topic} ({store_type}, "
                                    f"{description['reliability']}, {description['durability']})")

    # -- main loop ---------------------------------------------------------------------------
    def take_all(self) -> int:
        """Take every queued message of every subscription and write it; returns how many.

        Messages are taken directly from the subscriptions (``handle.take_message``, what
        rclpy's executors call) in batches: an executor would wake, rebuild its wait set and
        dispatch a Python callback for every message, several times the cost at 1 kHz."""
        taken = 0
        for topic, sub, connection in self.active:
            count = 0
            with sub.handle:
                while True:
                    item = sub.handle.take_message(sub.msg_type, True)
                    if item is None:
                        break
                    data, info = item
                    self.writer.write(connection, info.get("received_timestamp") or time.time_ns(),
                                      data)
                    count += 1
            if count:
                self.received[topic] += count
                taken += count
        return taken

    def run(self, stop) -> int:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        executor = SingleThreadedExecutor()   # only the parameter services of self.node
        executor.add_node(self.node)
        next_poll = next_flush = next_spin = time.monotonic()
        try:
            while not stop.is_set() and rclpy.ok():
                self.take_all()
                now = time.monotonic()
                if now >= next_poll:
                    self.discover()
                    next_poll = now + self.poll_period
                if now >= next_flush:
                    self.writer.flush()
                    next_flush = now + self.flush_period
                if now >= next_spin:
                    executor.spin_once(timeout_sec=0.0)
                    next_spin = now + 0.05
                time.sleep(BATCH_PERIOD)
            # Drain what is already queued (bounded), so a stop right after a burst keeps it.
            deadline = time.monotonic() + 1.0
            while time.monotonic() < deadline and rclpy.ok():
                if not self.take_all():
                    time.sleep(0.05)
                    if not self.take_all():
                        break
        finally:
            executor.remove_node(self.node)
            executor.shutdown()
            self.close()
        return 0

    def close(self) -> None:
        """Close the bag, log and write the per-topic counts. Idempotent."""
        if self.closed:
            return
        self.closed = True
        self.writer.close()
        summary = {
            "bag": str(self.output),
            "topics": {topic: {"type": self.types.get(topic), "received": self.received[topic],
                               **(self.subscriptions[topic][1]
                                  if isinstance(self.subscriptions.get(topic, (0, ""))[1], dict)
                                  else {})}
                       for topic in self.topics if topic in self.types},
            "not_seen": [t for t in self.topics if t not in self.types],
            "wall_start_ns": self.wall_start_ns,
            "wall_stop_ns": time.time_ns(),
            "cpu_s": round(self._cpu() - self.cpu_start, 3),
        }
        (self.output / COUNTS_FILE).write_text(json.dumps(summary, indent=2) + "\n")
        counts = ", ".join(f"{t} {v['received']}" for t, v in summary["topics"].items()) or "nothing"
        self.node.get_logger().info(
            f"closed {self.output}: {counts}"
            + (f"; never seen: {', '.join(summary['not_seen'])}" if summary["not_seen"] else ""))

    def destroy_node(self) -> None:
        self.data_node.destroy_node()
        self.node.destroy_node()


def main(args=None) -> None:
    sys.exit(common.run_node(Recorder, NODE_NAME, args))


if __name__ == "__main__":
    main()
