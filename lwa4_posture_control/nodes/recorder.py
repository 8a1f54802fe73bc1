"""recorder: records this package's topics into a rosbag2 MCAP bag (``analysis.bag.BagWriter``).

Parameters: config/recorder.parameters.yaml (docs/parameters.md). With ``realtime_priority``
set it runs BELOW the loops' priority (``lwa4 demo --mode realtime``: loops 50, recorder 20): it
then waits only for the loops, not for other processes, and its DDS receive threads keep up
(starved, they lose samples that sim_arm no longer holds); ``depth`` covers the seconds it may
lag behind them.

Messages are stored serialized as they arrive (raw subscriptions, no deserialisation). The
bag time of each message is its DDS receive time (wall clock, ns), as rosbag2 does; the header
stamps inside the messages (simulated time) are what the analysis uses.

QoS. The system's topics (``analysis.bag.SYSTEM_TOPICS``: type known in advance) are subscribed
at start-up, before any publisher exists, with the QoS the contract gives their publishers:
reliable, keep-last ``depth``, volatile; /robot_description and /rosout transient-local (what
sim_arm and rcl's rosout publishers offer: the latched message arrives even if it was published
before the recorder started). So nothing is lost while discovery runs: a publisher that starts
later is matched before, or as soon as, its first subscriber-gated message goes out.
sim_arm's topics (``GATED_TOPICS``: /joint_states, /clock; sim_arm holds state 0 until it counts
their subscribers) are subscribed only once a publisher of theirs is in this process's graph
(checked every ``QOS_CHECK_PERIOD``): the reader then knows the writer when it is created, before
the writer can count it. A reader created earlier is counted by the writer as soon as the
writer's side has discovered it, which on a loaded machine came ~0.6 s before the reader's side
had discovered the writer: what was sent meanwhile, a volatile reader never got. Being
subscribed after every start-up subscription, they also let a publisher gated on them find the
recorder's other subscriptions announced already.
A subscription is re-created (like rosbag2's QoS adaptation) only when a discovered publisher is
incompatible with it: a best-effort publisher -> best-effort subscription, a volatile one ->
volatile subscription (messages queued on the old subscription are written first). Publisher
counts are checked every ``QOS_CHECK_PERIOD`` s. Other configured topics (type unknown until a
publisher appears) are subscribed on discovery (``poll_period``), matching what their
publishers offer: reliable unless some publisher is best-effort, transient-local if every one
is. A topic enters the bag with its first message (logged: ``first message on <topic>``;
subscribed is not yet receiving: discovery can take seconds on a loaded machine); the QoS its
publishers offer then is stored (``offered_qos_profiles``; the contract's profile if none is
in the graph any more) so ``ros2 bag play`` can reproduce it.

On SIGINT/SIGTERM the queues are drained, the bag is closed (MCAP summary, metadata.yaml) and
the per-topic counts are logged and written to ``<bag>/recorder_counts.json``::

    {"closed": true, "bag": ..., "topics": {"/joint_states": {"type": ..., "received": N,
     "reliability": ..., "durability": ...}, ...}, "not_seen": [...], "wall_start_ns": ...,
     "wall_stop_ns": ..., "cpu_s": ...}

While recording, the same file holds the counts as of the last flush (``"closed": false``).
"""

from __future__ import annotations

import importlib
import json
import resource
import sys
import time
from pathlib import Path

from . import scheduling
from .parameters import StartupError, declare
from .qos import STREAM_DEPTH
from .spin import run_node
from ..analysis.bag import SYSTEM_TOPICS, BagWriter, typestore
from ..errors import BagError, OutputPathError
from ..output_paths import prepare_new_output
from ..interface import CLOCK_TOPIC, JOINT_STATES_TOPIC, ROBOT_DESCRIPTION_TOPIC, ROSOUT_TOPIC

NODE_NAME = "recorder"
COUNTS_FILE = "recorder_counts.json"
BATCH_PERIOD = 0.005      # s between batches of takes (the history depth covers far longer)
QOS_CHECK_PERIOD = 0.05   # s between publisher-count checks of the subscribed topics
# Topics whose contract publishers are transient-local (sim_arm's latched URDF; rcl's rosout).
LATCHED_TOPICS = frozenset({ROBOT_DESCRIPTION_TOPIC, ROSOUT_TOPIC})
# sim_arm's topics: subscribed once their publisher is in the graph (module docstring)
GATED_TOPICS = (JOINT_STATES_TOPIC, CLOCK_TOPIC)
def received_counts(output) -> dict:
    """{topic: messages received} from the ``COUNTS_FILE`` in bag directory ``output``: as of
    the recorder's last flush while it records, final once it closed; {} while there is none
    (not started yet, or a replacement in progress is unreadable)."""
    try:
        topics = json.loads((Path(output) / COUNTS_FILE).read_text())["topics"]
    except (OSError, ValueError, KeyError, TypeError):
        return {}
    return {topic: entry.get("received", 0) for topic, entry in topics.items()}


def default_output() -> str:
    return time.strftime("lwa4_%Y%m%d_%H%M%S")


def _qos_records(profiles):
    """(history, depth, reliability, durability, liveliness) tuples as ``rosbags`` Qos records
    (times left at 0 = unspecified)."""
    try:
        from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness,
                                        QosReliability, QosTime)
        zero = QosTime(0, 0)
        return [Qos(QosHistory(h), d, QosReliability(r), QosDurability(du), zero, zero,
                    QosLiveliness(lv), zero, False) for h, d, r, du, lv in profiles]
    except Exception:  # QoS metadata is informative only
        return []


def _offered(infos) -> tuple:
    """The publishers' QoS as sorted (history, depth, reliability, durability, liveliness)."""
    return tuple(sorted((int(i.qos_profile.history), int(i.qos_profile.depth),
                         int(i.qos_profile.reliability), int(i.qos_profile.durability),
                         int(i.qos_profile.liveliness)) for i in infos))


def contract_qos(topic: str) -> tuple:
    """(reliable, latched, offered profile) the contract gives the publishers of ``topic``."""
    from rclpy.qos import (DurabilityPolicy, HistoryPolicy, LivelinessPolicy,
                           ReliabilityPolicy)
    latched = topic in LATCHED_TOPICS
    durability = DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE
    profile = (int(HistoryPolicy.KEEP_LAST),
               1 if topic == ROBOT_DESCRIPTION_TOPIC else STREAM_DEPTH,
               int(ReliabilityPolicy.RELIABLE), int(durability),
               int(LivelinessPolicy.AUTOMATIC))
    return True, latched, profile


def _unused_callback(_msg):
    pass


def message_class(msgtype: str):
    """The rclpy message class of ``pkg/msg/Type``."""
    package, _, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)


class _Recording:
    """One recorded topic: its subscription, bag connection and QoS state."""

    __slots__ = ("topic", "msgtype", "msg_class", "connection", "sub", "reliable", "latched",
                 "publishers", "offered", "type_warned", "adapted")

    def __init__(self, topic, msgtype, msg_class):
        self.topic, self.msgtype, self.msg_class = topic, msgtype, msg_class
        self.connection = None    # the bag connection, added with the first message
        self.sub = None
        self.reliable = self.latched = True
        self.publishers = -1      # publisher count at the last check
        self.offered = ()         # the publishers' QoS seen last
        self.type_warned = False
        self.adapted = []         # what was re-created, for the log and the counts file

    def description(self) -> dict:
        return {"reliability": "reliable" if self.reliable else "best_effort",
                "durability": "transient_local" if self.latched else "volatile"}


class Recorder:
    """The recorder node (a thin layer over ``BagWriter``); built by ``run_node``."""

    def __init__(self):
        from rclpy.node import Node
        self.node = Node(NODE_NAME)
        # Subscriptions live on a second, hidden node that no executor waits on (see take_all).
        self.data_node = Node(f"_{NODE_NAME}_data", start_parameter_services=False)
        params = declare(self.node, NODE_NAME)
        topics = params["topics"]
        bad = [t for t in topics if not t.startswith("/")]
        if bad:
            raise StartupError("topics", f"not absolute topic names: {bad!r}",
                               "absolute names such as /joint_states")
        self.poll_period, self.flush_period = params["poll_period"], params["flush_period"]
        self.depth = params["depth"]
        priority = params["realtime_priority"]
        output = params["output"] or default_output()
        try:
            self.output = prepare_new_output(output, "output")
        except OutputPathError as exc:
            raise StartupError("output", str(exc).removeprefix("output "),
                               "a new path in a writable directory (bags are never overwritten)") from None
        try:
            self.writer = BagWriter(self.output, typestore())
        except BagError as exc:
            raise StartupError("output", str(exc), "a new directory path") from None
        self.topics = list(dict.fromkeys(topics))
        self.recordings: dict[str, _Recording] = {}
        self.unsupported: dict[str, str] = {}   # topic -> why it is not recorded
        self.received = {t: 0 for t in self.topics}
        self.seen = set()                       # topics that had a publisher at some check
        self._poll = None                       # (subscriptions, wait set) of take_all
        self.wall_start_ns = time.time_ns()
        self.cpu_start = self._cpu()
        self.closed = False
        self.node.get_logger().info(f"recording {len(self.topics)} topics to {self.output}")
        # The system's topics at once, with the contract QoS; sim_arm's once it is seen.
        self.gated = [t for t in self.topics if t in GATED_TOPICS]
        for topic in self.topics:
            if topic in SYSTEM_TOPICS and topic not in self.gated:
                self._add_contract(topic)
        self.discover()
        self.priority = scheduling.hold(self.node, priority)   # every DDS thread exists now

    @staticmethod
    def _cpu() -> float:
        usage = resource.getrusage(resource.RUSAGE_SELF)
        return usage.ru_utime + usage.ru_stime

    # -- subscriptions -----------------------------------------------------------------------
    def _add(self, topic: str, msgtype: str, reliable: bool, latched: bool) -> None:
        """Subscribe to ``topic`` with the given QoS (its type must be in the typestore)."""
        store_type = msgtype if "/msg/" in msgtype else msgtype.replace("/", "/msg/", 1)
        try:
            if store_type not in self.writer.store.fielddefs:
                raise BagError(f"message type {store_type} is not in the ROS 2 Jazzy typestore")
            msg_class = message_class(store_type)
        except (BagError, AttributeError, ModuleNotFoundError, ValueError) as exc:
            self.node.get_logger().warning(f"not recording {topic}: {exc}",
                                           throttle_duration_sec=2.0)
            self.unsupported[topic] = str(exc)
            return
        rec = _Recording(topic, store_type, msg_class)
        self.recordings[topic] = rec
        self._subscribe(rec, reliable, latched)
        self.node.get_logger().info(f"recording {topic} ({store_type}, "
                                    f"{rec.description()['reliability']}, "
                                    f"{rec.description()['durability']})")

    def _subscribe(self, rec: _Recording, reliable: bool, latched: bool) -> None:
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
        rec.reliable, rec.latched = reliable, latched
        qos = QoSProfile(
            depth=self.depth, history=HistoryPolicy.KEEP_LAST,
            reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
            durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
        # On the data node, never spun: ``take_all`` takes its messages (the callback is unused).
        rec.sub = self.data_node.create_subscription(rec.msg_class, rec.topic, _unused_callback,
                                                     qos, raw=True)

    def _check_publishers(self, rec: _Recording, infos=None) -> None:
        """Adapt ``rec``'s subscription to its publishers if one is incompatible with it."""
        from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
        if infos is None:
            infos = self.node.get_publishers_info_by_topic(rec.topic)
        rec.publishers = len(infos)
        if not infos:
            return
        if rec.topic not in self.seen:   # once per topic, when a publisher is first in the graph
            self.node.get_logger().info(f"publisher seen on {rec.topic}")
        self.seen.add(rec.topic)
        types = {i.topic_type for i in infos}
        if not rec.type_warned and any(t.replace("/msg/", "/") != rec.msgtype.replace("/msg/", "/")
                                       for t in types):
            rec.type_warned = True
            self.node.get_logger().warning(
                f"{rec.topic}: publisher(s) of type {sorted(types)}; recording {rec.msgtype} only")
        offered = self._offered_by(rec, infos)
        if not offered or offered == rec.offered:
            return
        rec.offered = offered
        reliable = rec.reliable and all(p[2] == int(ReliabilityPolicy.RELIABLE) for p in offered)
        latched = rec.latched and all(p[3] == int(DurabilityPolicy.TRANSIENT_LOCAL)
                                      for p in offered)
        if (reliable, latched) == (rec.reliable, rec.latched):
            return
        # An incompatible publisher (it never matches the current subscription): re-create it.
        # What the old one holds is written first; a compatible publisher may lose the few
        # messages sent between the destruction and the new match.
        self._take(rec)
        old = rec.sub
        self._subscribe(rec, reliable, latched)
        self._take_from(rec, old)
        self.data_node.destroy_subscription(old)
        what = rec.description()
        rec.adapted.append(f"{what['reliability']}, {what['durability']}")
        self.node.get_logger().info(f"{rec.topic}: publisher QoS incompatible with the "
                                    f"subscription; re-subscribed {what['reliability']}, "
                                    f"{what['durability']}")

    def _add_contract(self, topic: str) -> None:
        reliable, latched, _ = contract_qos(topic)
        self._add(topic, SYSTEM_TOPICS[topic], reliable, latched)

    def subscribe_gated(self) -> None:
        """Subscribe each of ``GATED_TOPICS`` that now has a publisher in the graph."""
        for topic in [t for t in self.gated if self.node.count_publishers(t)]:
            self.gated.remove(topic)
            self._add_contract(topic)
            if topic in self.recordings:
                self._check_publishers(self.recordings[topic])

    def check_qos(self) -> None:
        """Cheap check (publisher counts) of every subscribed topic; adapt where they changed."""
        if self.gated:
            self.subscribe_gated()
        for rec in self.recordings.values():
            if self.node.count_publishers(rec.topic) != rec.publishers:
                self._check_publishers(rec)

    def discover(self) -> None:
        """Re-check the subscribed topics' publishers; subscribe to every configured topic of
        unknown type that now has a publisher."""
        if self.gated:
            self.subscribe_gated()
        for rec in self.recordings.values():
            self._check_publishers(rec)
        pending = [t for t in self.topics if t not in self.recordings and t not in self.unsupported]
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
            from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
            reliable = all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
            latched = all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                          for i in infos)
            self._add(topic, types[0], reliable, latched)
            if topic in self.recordings:
                self._check_publishers(self.recordings[topic], infos)

    @staticmethod
    def _offered_by(rec: _Recording, infos) -> tuple:
        same = rec.msgtype.replace("/msg/", "/")
        return _offered(i for i in infos if i.topic_type.replace("/msg/", "/") == same)

    def _connect(self, rec: _Recording) -> None:
        """Add ``rec``'s topic to the bag with the QoS its publishers offer now."""
        offered = self._offered_by(rec, self.node.get_publishers_info_by_topic(rec.topic))
        if not offered and rec.topic in SYSTEM_TOPICS:
            offered = (contract_qos(rec.topic)[2],)
        rec.connection = self.writer.add_topic(rec.topic, rec.msgtype, _qos_records(offered))
        self.node.get_logger().info(f"first message on {rec.topic}")

    # -- main loop ---------------------------------------------------------------------------
    def _take_from(self, rec: _Recording, sub) -> int:
        count = 0
        write = self.writer.write
        with sub.handle:
            while True:
                item = sub.handle.take_message(sub.msg_type, True)
                if item is None:
                    break
                if rec.connection is None:
                    self._connect(rec)
                data, info = item
                write(rec.connection, info.get("received_timestamp") or time.time_ns(), data)
                count += 1
        if count:
            self.received[rec.topic] += count
        return count

    def _take(self, rec: _Recording) -> int:
        return self._take_from(rec, rec.sub)

    def take_all(self) -> int:
        """Take every queued message of every subscription and write it; returns how many.

        Messages are taken directly from the subscriptions (``handle.take_message``, what
        rclpy's executors call) in batches: an executor would wake, rebuild its wait set and
        dispatch a Python callback for every message, several times the cost at 1 kHz. A
        reusable wait set, polled without waiting, says which subscriptions hold messages:
        only those are taken (an empty take per topic and batch cost more than the poll)."""
        ready = self._ready()
        return sum(self._take_from(rec, rec.sub) for rec in self.recordings.values()
                   if ready is None or rec.sub.handle.pointer in ready)

    def _ready(self):
        """Pointers of the subscriptions holding messages now (a wait set polled with a zero
        timeout, rebuilt when a subscription was added or re-created), None if the poll fails
        (then every subscription is taken)."""
        from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
        subs = [rec.sub for rec in self.recordings.values()]
        try:
            if self._poll is None or self._poll[0] != subs:
                self._poll = (subs, _rclpy.WaitSet(len(subs), 0, 0, 0, 0, 0,
                                                  self.data_node.context.handle))
            wait_set = self._poll[1]
            wait_set.clear_entities()
            for sub in subs:
                wait_set.add_subscription(sub.handle)
            wait_set.wait(0)
            return set(wait_set.get_ready_entities("subscription"))
        except Exception:   # e.g. the context shutting down: take every one, as before
            self._poll = None
            return None

    def run(self, stop) -> int:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        executor = SingleThreadedExecutor()   # only the parameter services of self.node
        executor.add_node(self.node)
        next_poll = next_flush = next_spin = next_check = time.monotonic()
        try:
            while not stop.is_set() and rclpy.ok():
                self.take_all()
                now = time.monotonic()
                if now >= next_poll:
                    self.discover()
                    next_poll = now + self.poll_period
                    next_check = now + QOS_CHECK_PERIOD
                elif now >= next_check:
                    self.check_qos()
                    next_check = now + QOS_CHECK_PERIOD
                if now >= next_flush:
                    self.writer.flush()
                    self.write_live_counts()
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

    def write_live_counts(self) -> None:
        """While recording, ``recorder_counts.json`` holds ``{"closed": false, "topics":
        {topic: {"received": N}}}`` as of the last flush (replaced atomically), so that e.g.
        ``lwa4 demo`` can wait until the bag has every message before it stops the nodes."""
        live = {"closed": False, "topics": {t: {"received": n} for t, n in self.received.items()
                                            if n or t in self.seen}}
        path = self.output / COUNTS_FILE
        try:
            partial = path.with_suffix(".partial")
            partial.write_text(json.dumps(live) + "\n")
            partial.replace(path)
        except OSError:
            pass

    def close(self) -> None:
        """Close the bag, log and write the per-topic counts. Idempotent.

        ``topics`` lists every topic that had a publisher or a message; ``not_seen`` the
        others (subscribed, but nobody published)."""
        if self.closed:
            return
        self.closed = True
        self.writer.close()
        recorded = {t: r for t, r in self.recordings.items()
                    if t in self.seen or self.received[t]}
        summary = {
            "closed": True,
            "bag": str(self.output),
            "topics": {topic: {"type": rec.msgtype, "received": self.received[topic],
                               **rec.description(),
                               **({"resubscribed": rec.adapted} if rec.adapted else {})}
                       for topic, rec in recorded.items()},
            "not_seen": [t for t in self.topics if t not in recorded],
            "unsupported": dict(self.unsupported),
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
    sys.exit(run_node(Recorder, NODE_NAME, args))


if __name__ == "__main__":
    main()
