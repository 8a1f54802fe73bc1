"""foxglove_server: the system's topics live in the Foxglove app, over the Foxglove SDK's
WebSocket server (``foxglove-sdk``, ``import foxglove``). Read-only.

Parameters: config/foxglove_server.parameters.yaml (docs/parameters.md). ``link_frames``: the
arm's link frames from /joint_states as Foxglove ``FrameTransforms`` on ``/tf``, so the 3D
panel's URDF layer can place the model (the PyPI path has no tf2_msgs and no
robot_state_publisher).

Channels: one per topic, message encoding ``cdr``, schema encoding ``ros2msg``, schema name the
ROS type (``sensor_msgs/msg/JointState``) and schema text ``analysis.bag.message_definition``:
the text the recorder writes into its MCAP bags, so a live run and a bag decode alike
(``config/foxglove_layout.json`` works for both).

Cost to the control loop. A topic is subscribed on DDS only while a client subscribes to its
channel (and for ``UNWATCHED_S`` after), raw (serialized CDR) with keep-last 1 and, but for
the latched /robot_description, best effort: the publishers never wait for this reader, and
DDS keeps only the newest message. The per-channel rate limit (``SlotRateLimit``: one message
per 1/max_rate s slot of the DDS receive time) decides BEFORE the take: the loop polls
``POLLS_PER_SLOT`` times per slot, takes a topic only when its channel is due a message, and
hands that message's bytes to the SDK unchanged. The channels are spread over ``PHASES``
phases of the slot (``SlotRateLimit``'s offset, in the order they are added; the link frames
half a slot from the first), so each poll serves half of them, not all in one burst that the
loops' caches and cores feel at once. A poll looks only at the streams whose slot is due. The messages in between are overwritten in
DDS's history: never copied into Python, never serialized or deserialized (nothing is
deserialized but the served /joint_states, for the link frames, which follow the same limit).
What is left per DDS message is the middleware's own receive thread (docs/realtime.md).
``max_rate`` 0: every message is served (keep-last ``ALL_DEPTH``, reliable when the
publishers are; the link frames at ``FRAMES_RATE_AT_ALL``). /robot_description (reliable,
transient-local) is kept and sent to every client that subscribes to it later.

Clients. No capability is advertised (no client publish, parameters or services): nothing a
client sends reaches a ROS topic. A client that disconnects, sends garbage or subscribes to an
unknown channel gets one log line (the SDK's own message, rate-limited) and nothing else
changes. The port already in use: one line, exit code 2.
"""

from __future__ import annotations

import ipaddress
import logging
import sys
import threading
import time

from .parameters import StartupError, declare
from .spin import run_node
from .rate_limit import SlotRateLimit
from .recorder import _unused_callback, message_class
from .. import resources
from ..analysis.bag import message_definition, typestore
from ..errors import ModelError, ResourceNotFound
from ..interface import JOINT_STATES_TOPIC, ROBOT_DESCRIPTION_TOPIC, SYSTEM_TOPICS

NODE_NAME = "foxglove_server"
FRAME_TRANSFORMS_TOPIC = "/tf"       # what robot_state_publisher + foxglove_bridge serve too
LAYOUT_FILE = "foxglove_layout.json"
DISCOVERY_PERIOD_S = 1.0             # graph poll for configured topics of unknown type
UNWATCHED_S = 5.0                    # s without a client before a topic is unsubscribed
SDK_LOG_PERIOD_S = 2.0               # the same SDK message at most once per this
LATCHED_TOPICS = frozenset({ROBOT_DESCRIPTION_TOPIC})
PHASES = 2                           # phases of the slot the channels are spread over
POLLS_PER_SLOT = 2                   # polls per 1/max_rate: one per phase, each slot sees one
MIN_POLL_PERIOD_S = 0.002            # the poll loop's fastest pace (max_rate up to 1000 Hz)
ALL_POLL_PERIOD_S = 0.01             # max_rate 0: every message, taken every this often
ALL_DEPTH = 500                      # max_rate 0: DDS keeps this many per topic between polls
FRAMES_RATE_AT_ALL = 60.0            # Hz of the link frames when max_rate is 0

def phase_offset(rate: float, phase: float) -> int:
    """The slot offset [ns] of a phase in [0, 1) of the 1/``rate`` slot (0 for rate 0)."""
    return int(round(phase * 1e9 / rate)) if rate > 0 else 0


def websocket_url(address: str, port: int) -> str:
    """The address to open in the Foxglove app (``ws://127.0.0.1:8765``)."""
    host = f"[{address}]" if ":" in address else address
    return f"ws://{host}:{port}"


def layout_hint() -> str:
    """`` with the layout <path>`` of the package's Foxglove layout ("" if it is not installed)."""
    try:
        return f" with the layout {resources.config_path(LAYOUT_FILE)}"
    except ResourceNotFound:
        return ""


class _Stream:
    """One served topic: its Foxglove channel and, while watched, its raw DDS subscription."""

    __slots__ = ("topic", "msgtype", "msg_class", "qos", "sub", "channel", "latched", "sent",
                 "unwatched_since", "limit")

    def __init__(self, topic, msgtype, msg_class, qos, channel, latched, rate, phase=0.0):
        self.topic, self.msgtype, self.msg_class, self.qos = topic, msgtype, msg_class, qos
        self.channel, self.latched, self.sent = channel, latched, 0
        self.sub, self.unwatched_since = None, None
        self.limit = SlotRateLimit(0.0 if latched else rate, phase_offset(rate, phase))


class _SdkLogForwarder(logging.Handler):
    """The SDK's log records (Python ``logging``, loggers ``foxglove.*``) as node log lines:
    the server's info lines (client registered/unregistered) as info, everything at warning
    or above (a client's garbage, an unknown channel, a reset connection: the client's fault,
    the server goes on) as a warning; the same line at most once per ``SDK_LOG_PERIOD_S``."""

    def __init__(self, logger):
        super().__init__(logging.INFO)
        self.logger, self.last, self._last_lock = logger, {}, threading.Lock()

    def emit(self, record):
        if record.levelno < logging.WARNING and record.name != "foxglove.websocket.server":
            return
        try:
            text = " ".join(record.getMessage().split())
        except Exception:  # a malformed record must not break the SDK's thread
            return
        now = time.monotonic()
        with self._last_lock:   # (``self.lock`` is logging.Handler's own)
            if now - self.last.get(text, -1e9) < SDK_LOG_PERIOD_S:
                return
            if len(self.last) > 1000:   # forget lines older than the period
                self.last = {k: t for k, t in self.last.items() if now - t < SDK_LOG_PERIOD_S}
            self.last[text] = now
        if record.levelno >= logging.WARNING:
            self.logger.warning(f"websocket: {text}")
        else:
            self.logger.info(f"websocket: {text}")


def _listener_class():
    from foxglove.websocket import ServerListener

    class Listener(ServerListener):
        """Sends the latched /robot_description to each client that subscribes to it."""

        def __init__(self, server):
            self.server = server

        def on_subscribe(self, client, channel):
            self.server.on_subscribe(client.id, channel.id, channel.topic)

        def on_unsubscribe(self, client, channel):
            pass

    return Listener


class FoxgloveServer:
    """The foxglove_server node (a thin layer over the SDK's server); built by ``run_node``."""

    def __init__(self):
        import foxglove
        from rclpy.node import Node
        self.node = Node(NODE_NAME)
        # Subscriptions live on a hidden node no executor waits on: ``poll`` takes from them.
        self.data_node = Node(f"_{NODE_NAME}_data", start_parameter_services=False)
        params = declare(self.node, NODE_NAME)
        self.address, port, self.max_rate = params["address"], params["port"], params["max_rate"]
        topics = params["topics"]
        bad = [t for t in topics if not t.startswith("/")]
        if bad:
            raise StartupError("topics", f"not absolute topic names: {bad!r}",
                               "absolute names such as /joint_states")
        self.topics = list(dict.fromkeys(topics))
        self.link_frames_on = params["link_frames"]
        self.link_frames = self._load_link_frames(params)
        self._check_address()
        self.logger = self.node.get_logger()
        # The SDK logs through Python's logging: silent until the server is up (a failure to
        # start is the StartupError's one line), then forwarded to this node's log.
        self._forwarder = _SdkLogForwarder(self.logger)
        sdk_logger = logging.getLogger("foxglove")
        sdk_logger.addHandler(logging.NullHandler())
        sdk_logger.setLevel(logging.INFO)
        sdk_logger.propagate = False
        foxglove.set_log_level("INFO")
        self.context = foxglove.Context()
        self.latched: dict[int, tuple[_Stream, bytes, int]] = {}   # channel id -> last message
        self.lock = threading.Lock()
        self.streams: dict[str, _Stream] = {}
        self.unsupported: dict[str, str] = {}
        self._names_cache: dict = {}
        self._frames_warned = 0.0
        try:   # the socket first: a port in use stops here, before any subscription
            self.server = foxglove.start_server(
                name=NODE_NAME, host=self.address, port=port, capabilities=[],
                server_listener=_listener_class()(self), context=self.context)
        except Exception as exc:   # the SDK raises RuntimeError("FoxgloveError: ...")
            reason = " ".join(str(exc).split())
            if "in use" in reason.lower():
                raise StartupError("port", f"{self.address}:{port} is already in use ({reason})",
                                   "a free port (-p port:=N, 0 = any) or stop the other server") \
                    from None
            raise StartupError("address", f"cannot serve on {self.address}:{port} ({reason})",
                               "an address of this machine, e.g. 127.0.0.1") from None
        self.port = self.server.port
        sdk_logger.addHandler(self._forwarder)
        self.frames_channel = None
        frames_rate = self.max_rate or FRAMES_RATE_AT_ALL
        self.frames_limit = SlotRateLimit(frames_rate, phase_offset(frames_rate, 0.5))
        if self.link_frames_on:
            from foxglove.channels import FrameTransformsChannel
            self.frames_channel = FrameTransformsChannel(FRAME_TRANSFORMS_TOPIC,
                                                         context=self.context)
        for topic in self.topics:
            if topic in SYSTEM_TOPICS:
                self._add(topic, SYSTEM_TOPICS[topic], topic in LATCHED_TOPICS, True)
        self.discover()
        rate = (f"at most {self.max_rate:g} Hz each (max_rate)" if self.max_rate
                else "every message (max_rate 0)")
        self.logger.info(
            f"serving {len(self.topics)} topics, {rate}"
            f"{' and the link frames on ' + FRAME_TRANSFORMS_TOPIC if self.link_frames_on else ''}"
            f" on {websocket_url(self.address, self.port)} (read-only); open it in the Foxglove "
            f"app{layout_hint()}")

    # -- start-up ----------------------------------------------------------------------------
    def _load_link_frames(self, params: dict):
        """The link frames of the ``robot`` parameter's model (nodes/robot_parameter.py)."""
        if not self.link_frames_on:
            return None
        from ..core.robot.link_frames import LinkFrames
        from .robot_parameter import load_description
        robot = load_description(params)
        try:
            return LinkFrames.from_urdf(robot.model_file, robot.locked_joints)
        except ModelError as exc:
            raise StartupError("robot_description_file", str(exc), "a URDF file") from None

    def _check_address(self) -> None:
        try:
            loopback = ipaddress.ip_address(self.address).is_loopback
        except ValueError:
            if self.address != "localhost":
                raise StartupError("address", f"not an IP address: {self.address!r}",
                                   "e.g. 127.0.0.1 (this machine only) or 0.0.0.0") from None
            loopback = True
        if not loopback:
            self.node.get_logger().warning(
                f"serving on {self.address}: reachable from other machines (read-only, no "
                "authentication); the default 127.0.0.1 keeps it on this machine")

    # -- channels and subscriptions ------------------------------------------------------------
    def _add(self, topic: str, msgtype: str, latched: bool, reliable: bool) -> None:
        import foxglove
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
        msgtype = msgtype if "/msg/" in msgtype else msgtype.replace("/", "/msg/", 1)
        try:
            if msgtype not in typestore().fielddefs:
                raise ValueError(f"message type {msgtype} is not in the ROS 2 Jazzy typestore")
            msg_class = message_class(msgtype)
            schema = foxglove.Schema(name=msgtype, encoding="ros2msg",
                                     data=message_definition(msgtype).encode())
        except (AttributeError, ModuleNotFoundError, ValueError, KeyError) as exc:
            self.logger.warning(f"not serving {topic}: {exc}")
            self.unsupported[topic] = str(exc)
            return
        every = self.max_rate == 0.0 and not latched
        qos = QoSProfile(   # thinned: only the newest is kept, the publishers never wait for it
            depth=ALL_DEPTH if every else 1, history=HistoryPolicy.KEEP_LAST,
            reliability=(ReliabilityPolicy.RELIABLE if latched or (every and reliable)
                         else ReliabilityPolicy.BEST_EFFORT),
            durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
        channel = foxglove.Channel(topic, schema=schema, message_encoding="cdr",
                                   context=self.context)
        stream = _Stream(topic, msgtype, msg_class, qos, channel, latched, self.max_rate,
                         (len(self.streams) % PHASES) / PHASES)
        self.streams[topic] = stream
        if latched:   # always: kept for late clients (and the URDF for the link frames)
            self._subscribe(stream)

    def _subscribe(self, stream: _Stream) -> None:
        stream.sub = self.data_node.create_subscription(stream.msg_class, stream.topic,
                                                        _unused_callback, stream.qos, raw=True)

    def _watch(self, stream: _Stream, watched: bool, now: float) -> None:
        """A topic is subscribed on DDS only while a client watches it (as foxglove_bridge
        does), so an unwatched 1 kHz topic costs its publisher nothing; unsubscribed after
        ``UNWATCHED_S`` without a client, so a reconnecting app does not churn discovery."""
        if watched:
            stream.unwatched_since = None
            if stream.sub is None:
                self._subscribe(stream)
        elif stream.sub is not None and not stream.latched:
            if stream.unwatched_since is None:
                stream.unwatched_since = now
            elif now - stream.unwatched_since > UNWATCHED_S:
                self.data_node.destroy_subscription(stream.sub)
                stream.sub, stream.unwatched_since = None, None

    def discover(self) -> None:
        """Subscribe to every configured topic of unknown type that now has a publisher."""
        pending = [t for t in self.topics if t not in self.streams and t not in self.unsupported]
        if not pending:
            return
        from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
        known = dict(self.node.get_topic_names_and_types())
        for topic in pending:
            infos = self.node.get_publishers_info_by_topic(topic) if known.get(topic) else []
            if infos:
                latched = all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                              for i in infos)
                reliable = all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE
                               for i in infos)
                self._add(topic, known[topic][0], latched, reliable)

    def on_subscribe(self, client_id: int, channel_id: int, topic: str) -> None:
        """SDK thread: a client subscribed; a latched topic's last message goes to it alone."""
        with self.lock:
            last = self.latched.get(channel_id)
        if last is not None:
            stream, data, log_time = last
            stream.channel.log(data, log_time=log_time, sink_id=client_id)

    # -- main loop ---------------------------------------------------------------------------
    def poll(self) -> int:
        """Serve what each watched topic's rate limit lets through; returns how many messages.

        Thinned (``max_rate`` > 0): a topic is taken only once its channel (or the link
        frames, for /joint_states) is due a message; the take is DDS's newest, and the message
        passes if it arrived in a later slot than the last one served. Messages in between are
        overwritten inside DDS (keep-last 1): never copied into Python, never serialized.
        ``max_rate`` 0: every message (keep-last ``ALL_DEPTH``, reliable when the publishers are).
        """
        served = 0
        now = time.monotonic()
        now_ns = time.time_ns()      # the clock of DDS's received timestamps
        frames_watched = self.frames_channel is not None and self.frames_channel.has_sinks()
        for stream in self.streams.values():
            # a stream is looked at (its watchers, its subscription) only once its slot is due:
            # a poll costs a cheap check per stream of the other phases
            frames = frames_watched and stream.topic == JOINT_STATES_TOPIC
            frames_due = frames and self.frames_limit.due(now_ns)
            if not (stream.latched or stream.limit.due(now_ns) or frames_due):
                continue
            watched = stream.channel.has_sinks()
            self._watch(stream, watched or frames, now)
            sub = stream.sub
            if sub is None or not (stream.latched or watched or frames_due):
                continue
            for data, info in self._take(stream):
                log_time = info.get("received_timestamp") or now_ns
                if stream.latched:
                    with self.lock:
                        self.latched[stream.channel.id()] = (stream, data, log_time)
                    if stream.topic == ROBOT_DESCRIPTION_TOPIC:
                        self._use_description(data)
                if watched and stream.limit.admit(log_time):
                    stream.channel.log(data, log_time=log_time)
                    stream.sent += 1
                    served += 1
                if frames and self.frames_limit.admit(log_time):
                    self._publish_link_frames(data, log_time)
        return served

    @staticmethod
    def _take(stream: _Stream) -> list:
        """The messages to consider: every one kept (max_rate 0, the latched topic) or the
        newest (keep-last 1: one take)."""
        sub, taken = stream.sub, []
        with sub.handle:
            while (item := sub.handle.take_message(sub.msg_type, True)) is not None:
                taken.append(item)
                if stream.qos.depth == 1 and not stream.latched:
                    break
        return taken if stream.limit.period_ns == 0 or stream.latched else taken[-1:]

    def _use_description(self, data: bytes) -> None:
        """Link frames from the URDF the system publishes (the file's until it arrives)."""
        if not self.link_frames_on:
            return
        from rclpy.serialization import deserialize_message
        from std_msgs.msg import String
        from ..core.robot.link_frames import LinkFrames
        try:
            self.link_frames = LinkFrames.from_urdf_text(
                deserialize_message(data, String).data, ROBOT_DESCRIPTION_TOPIC)
        except Exception as exc:   # a malformed message or URDF: keep the previous model
            self.logger.warning(f"link frames: keeping the previous URDF: {exc}")

    def _publish_link_frames(self, data: bytes, log_time: int) -> None:
        from foxglove.messages import FrameTransform, FrameTransforms, Quaternion, Vector3
        from foxglove.messages import Timestamp
        from .serialized import parse_joint_state
        parsed = parse_joint_state(data, self._names_cache)
        if parsed is not None:
            sec, nanosec, names, position, _ = parsed
        else:
            from rclpy.serialization import deserialize_message
            from sensor_msgs.msg import JointState
            try:
                msg = deserialize_message(data, JointState)
            except Exception:
                msg = None
            if msg is None:
                return self._frames_warning("a joint state that cannot be deserialized")
            sec, nanosec, names, position = (msg.header.stamp.sec, msg.header.stamp.nanosec,
                                             msg.name, msg.position)
        q = self.link_frames.positions(names, position)
        if q is None:
            return self._frames_warning(f"a joint state without finite positions of "
                                        f"{', '.join(self.link_frames.joint_names)}")
        stamp = Timestamp(sec, nanosec)
        transforms = [FrameTransform(timestamp=stamp, parent_frame_id=t.parent,
                                     child_frame_id=t.child,
                                     translation=Vector3(x=t.translation[0], y=t.translation[1],
                                                         z=t.translation[2]),
                                     rotation=Quaternion(x=t.rotation[0], y=t.rotation[1],
                                                         z=t.rotation[2], w=t.rotation[3]))
                      for t in self.link_frames.transforms(q)]
        self.frames_channel.log(FrameTransforms(transforms=transforms), log_time=log_time)

    def _frames_warning(self, what: str) -> None:
        now = time.monotonic()
        if now - self._frames_warned >= 2.0:
            self._frames_warned = now
            self.logger.warning(f"link frames: skipped {what}")

    def run(self, stop) -> int:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        executor = SingleThreadedExecutor()   # only the parameter services of self.node
        executor.add_node(self.node)
        period = (max(1.0 / (POLLS_PER_SLOT * self.max_rate), MIN_POLL_PERIOD_S)
                  if self.max_rate else ALL_POLL_PERIOD_S)
        next_poll = next_discovery = time.monotonic()
        try:
            while not stop.is_set() and rclpy.ok():
                self.poll()
                now = time.monotonic()
                if now >= next_discovery:
                    self.discover()
                    executor.spin_once(timeout_sec=0.0)
                    next_discovery = now + DISCOVERY_PERIOD_S
                next_poll = max(next_poll + period, now)   # no burst after a stall
                stop.wait(max(0.0, next_poll - time.monotonic()))
        finally:
            executor.remove_node(self.node)
            executor.shutdown()
        return 0

    def on_shutdown(self) -> None:
        sent = ", ".join(f"{s.topic} {s.sent}" for s in self.streams.values() if s.sent)
        self.server.stop()
        logging.getLogger("foxglove").removeHandler(self._forwarder)
        self.logger.info(f"stopped; messages served: {sent or 'none'}")

    def destroy_node(self) -> None:
        self.data_node.destroy_node()
        self.node.destroy_node()


def main(args=None) -> None:
    sys.exit(run_node(FoxgloveServer, NODE_NAME, args))


if __name__ == "__main__":
    main()
