"""rosbag2 (MCAP) bags of this package's system: writing serialized messages, reading them back.

No ROS needed: ``rosbags`` writes and reads the bags, with the ROS 2 Jazzy message definitions
of its typestore (``Stores.ROS2_JAZZY``) and CDR serialization, so ``ros2 bag info``, Foxglove
and the ``mcap`` library read them too.

Writing (``BagWriter``): a rosbag2 directory ``<path>/metadata.yaml`` + ``<path>/<name>.mcap``.
The bag time of a message is whatever the caller gives; the recorder gives the receive time
(wall clock, ns), as rosbag2 does. ``flush()`` closes the pending MCAP chunk and hands it to
the OS, so a recorder killed with SIGKILL loses at most one flush period of data.

Reading (``read_bag``): with ``rosbags`` when the bag was closed cleanly; when it was not
(``metadata.yaml`` missing or the MCAP without its summary and footer, e.g. after SIGKILL) the
``.mcap`` is streamed with the ``mcap`` library up to the last complete record, and a warning
says so. Header stamps (simulated time) are kept beside the bag times: the analysis uses them.
"""

from __future__ import annotations

import warnings as _warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import BagError
from ..interface import (COMMANDS_TOPIC, CONTACT_TOPIC, DIAGNOSTICS_TOPIC, FORCE_DIRECTION_TOPIC,
                         HUMAN_BODY_POINTS_TOPIC, HUMAN_POSITION_TOPIC, JOINT_STATES_TOPIC,
                         ROBOT_DESCRIPTION_TOPIC, ROSOUT_TOPIC, TIP_POSITION_DESIRED_TOPIC,
                         TIP_POSITION_TOPIC, SYSTEM_TOPICS as _LAYOUT_TOPICS, command_state_stamp)

_NS = 1_000_000_000

# This package's system (docs/design.md "Interface contract"): topic -> message type.
SYSTEM_TOPICS = dict(_LAYOUT_TOPICS)


def typestore():
    """The ROS 2 Jazzy typestore of ``rosbags`` (cached)."""
    global _TYPESTORE
    if _TYPESTORE is None:
        from rosbags.typesys import Stores, get_typestore
        _TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
    return _TYPESTORE


_TYPESTORE = None


def message_definition(msgtype: str) -> str:
    """The ``ros2msg`` schema text of ``msgtype`` (e.g. ``sensor_msgs/msg/JointState``): its
    .msg with every dependency appended, exactly what ``BagWriter`` (rosbags' writer, from the
    same typestore) puts into the bag's MCAP schema. The live view (``foxglove_server``) serves
    this same text, so Foxglove decodes a live run and a bag alike."""
    return typestore().generate_msgdef(msgtype, ros_version=2)[0]


# --------------------------------------------------------------------------- writing

class BagWriter:
    """A rosbag2 MCAP bag being written from serialized (CDR) messages.

    Args:
        path: bag directory to create; must not exist (``BagError``).
        store: a ``rosbags`` typestore holding every message type added (default ROS 2 Jazzy).
    """

    def __init__(self, path: str | Path, store=None):
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.rosbag2.errors import WriterError
        self.path = Path(path)
        if self.path.exists():
            raise BagError(f"output {self.path} exists already; give a new path (bags are never "
                           "overwritten)")
        self.store = store or typestore()
        self._writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        try:
            self._writer.open()
        except (WriterError, OSError) as exc:
            raise BagError(f"cannot create bag {self.path}: {exc}") from None
        self.counts: dict[str, int] = {}
        self._closed = False
        # the messages appended in one struct pack where the storage allows (mcap_append)
        from .mcap_append import McapAppender
        self._appender = McapAppender.attach(self._writer)

    def add_topic(self, topic: str, msgtype: str, offered_qos_profiles=()):
        """Register ``topic`` of ``msgtype`` (e.g. ``sensor_msgs/msg/JointState``); returns the
        connection to pass to ``write``. ``BagError`` for a type the typestore lacks."""
        if msgtype not in self.store.fielddefs:
            raise BagError(f"message type {msgtype} of {topic} is not in the ROS 2 Jazzy typestore")
        self.counts.setdefault(topic, 0)
        return self._writer.add_connection(topic, msgtype, typestore=self.store,
                                           offered_qos_profiles=list(offered_qos_profiles))

    def write(self, connection, timestamp_ns: int, data: bytes) -> None:
        """Append one serialized message with bag time ``timestamp_ns``."""
        if self._appender is not None:
            self._appender.write(connection, int(timestamp_ns), data)
        else:
            self._writer.write(connection, int(timestamp_ns), data)
        self.counts[connection.topic] += 1

    def write_message(self, connection, timestamp_ns: int, message) -> None:
        """Serialize a ``rosbags`` message object (CDR) and append it."""
        self.write(connection, timestamp_ns, self.store.serialize_cdr(message, connection.msgtype))

    def flush(self) -> None:
        """Write the pending MCAP chunk (if it holds messages) and flush it to the OS.

        Uses the MCAP storage's ``chunk``/``close_chunk``/``bio`` of rosbags 0.11; if a future
        rosbags lacks them, flushing is skipped (data is then only safe after ``close``)."""
        storage = getattr(self._writer, "storage", None)
        chunk = getattr(storage, "chunk", None)
        if storage is None or chunk is None or not hasattr(storage, "close_chunk"):
            return
        if chunk.msgs:
            storage.close_chunk()
        storage.bio.flush()

    def set_custom_data(self, key: str, value: str) -> None:
        """A string stored under ``custom_data`` in metadata.yaml."""
        self._writer.set_custom_data(key, value)

    def close(self) -> None:
        """Write the MCAP summary and footer and ``metadata.yaml``. Idempotent."""
        if not self._closed:
            self._closed = True
            self._writer.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


# --------------------------------------------------------------------------- reading

@dataclass
class TopicRecord:
    """Everything read from one topic: its type, the bag times [ns] and, for the topics that
    were asked to be decoded, the messages (``rosbags`` message objects)."""

    msgtype: str
    log_times: list = field(default_factory=list)
    messages: list | None = None
    undecodable: int = 0

    @property
    def count(self) -> int:
        return len(self.log_times)


@dataclass
class BagContents:
    """A read bag: topics, how it was read (``rosbags`` or ``mcap-stream``) and warnings."""

    path: Path
    reader: str
    topics: dict[str, TopicRecord]
    warnings: list[str] = field(default_factory=list)

    def messages(self, topic: str) -> list:
        record = self.topics.get(topic)
        return [] if record is None or record.messages is None else record.messages


def _mcap_files(path: Path) -> list[Path]:
    return sorted(p for p in path.glob("*.mcap") if p.is_file())


def read_bag(path: str | Path, decode=tuple(SYSTEM_TOPICS)) -> BagContents:
    """Read a bag directory (or a bare ``.mcap`` file); decode the messages of ``decode``.

    Raises ``BagError`` (one line) when nothing can be read: the path does not exist, is not a
    bag, or holds no readable MCAP data.
    """
    path = Path(path)
    if not path.exists():
        raise BagError(f"{path}: no such bag (file or directory)")
    if path.is_file():
        if path.suffix != ".mcap":
            raise BagError(f"{path}: not a bag (expected a rosbag2 directory or an .mcap file)")
        return _read_stream(path, [path], set(decode), [])
    files = _mcap_files(path)
    metadata = path / "metadata.yaml"
    if not metadata.is_file():
        if not files:
            raise BagError(f"{path}: not a rosbag2 bag (no metadata.yaml and no .mcap file)")
        note = (f"{path.name}: metadata.yaml missing (recorder did not close the bag); "
                "read the .mcap directly")
        return _read_stream(path, files, set(decode), [note])
    try:
        return _read_rosbags(path, set(decode))
    except BagError:
        raise
    except Exception as exc:  # rosbags raises ReaderError and others for damaged bags
        if not files:
            raise BagError(f"{path}: cannot read bag: {' '.join(str(exc).split())}") from None
        note = (f"{path.name}: rosbags cannot read it ({' '.join(str(exc).split())}); "
                "read the .mcap directly")
        return _read_stream(path, files, set(decode), [note])


def deserialize(store, data, msgtype: str):
    """``store.deserialize_cdr``, tolerating trailing bytes after the last field.

    rclpy/Fast CDR serialize e.g. a JointState with empty ``velocity``/``effort`` (the
    controller's diagnostics) with 8 bytes beyond the last field, which the strict size check
    of ``rosbags`` rejects although every field reads correctly (as DDS readers do)."""
    from rosbags.serde import SerdeError
    try:
        return store.deserialize_cdr(data, msgtype)
    except SerdeError as exc:
        if "size mismatch" not in str(exc):
            raise
    msgdef = store.get_msgdef(msgtype)
    func = msgdef.deserialize_cdr_le if data[1] else msgdef.deserialize_cdr_be
    message, _ = func(bytes(data[4:]), 0, msgdef.cls, store)
    return message


def _decode(store, data, msgtype, record: TopicRecord):
    try:
        record.messages.append(deserialize(store, data, msgtype))
        return True
    except Exception:  # a damaged payload is counted, not fatal
        record.undecodable += 1
        record.log_times.pop()
        return False


def _read_rosbags(path: Path, decode: set) -> BagContents:
    from rosbags.rosbag2 import Reader
    store = typestore()
    topics: dict[str, TopicRecord] = {}
    with Reader(path) as reader:
        for conn in reader.connections:
            record = topics.setdefault(conn.topic, TopicRecord(conn.msgtype))
            if conn.topic in decode and conn.msgtype in store.fielddefs:
                record.messages = []
        for conn, timestamp, data in reader.messages():
            record = topics[conn.topic]
            record.log_times.append(timestamp)
            if record.messages is not None:
                _decode(store, data, conn.msgtype, record)
    contents = BagContents(path, "rosbags", topics)
    _undecodable_warnings(contents)
    return contents


def _read_stream(path: Path, files: list[Path], decode: set, notes: list) -> BagContents:
    """Stream MCAP records with the ``mcap`` library, stopping at the first incomplete one."""
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader
    store = typestore()
    topics: dict[str, TopicRecord] = {}
    channels: dict[int, tuple[str, str]] = {}
    schemas: dict[int, str] = {}
    read_any = False
    for file in files:
        complete = False
        try:
            with file.open("rb") as stream:
                for record in StreamReader(stream, record_size_limit=1 << 30).records:
                    read_any = True
                    if isinstance(record, Schema):
                        schemas[record.id] = record.name
                    elif isinstance(record, Channel):
                        msgtype = schemas.get(record.schema_id, "")
                        channels[record.id] = (record.topic, msgtype)
                        topic = topics.setdefault(record.topic, TopicRecord(msgtype))
                        if record.topic in decode and msgtype in store.fielddefs \
                                and topic.messages is None:
                            topic.messages = []
                    elif isinstance(record, Message) and record.channel_id in channels:
                        name, msgtype = channels[record.channel_id]
                        topic = topics[name]
                        topic.log_times.append(record.log_time)
                        if topic.messages is not None:
                            _decode(store, record.data, msgtype, topic)
            complete = True
        except Exception as exc:  # truncated or damaged file: keep what was read before it
            reason = type(exc).__name__
            if not read_any:
                raise BagError(f"{file}: not a readable MCAP file ({reason}: "
                               f"{' '.join(str(exc).split()) or 'no data'})") from None
        if not complete:
            total = sum(t.count for t in topics.values())
            notes.append(f"{file.name}: truncated MCAP (no summary/footer); read {total} complete "
                         "messages before the cut")
    contents = BagContents(path, "mcap-stream", topics, list(notes))
    _undecodable_warnings(contents)
    return contents


def _undecodable_warnings(contents: BagContents) -> None:
    for name, record in contents.topics.items():
        if record.undecodable:
            contents.warnings.append(f"{name}: {record.undecodable} messages could not be decoded "
                                     "and were skipped")


# --------------------------------------------------------------------------- run arrays

def stamp_ns(stamp) -> int:
    return stamp.sec * _NS + stamp.nanosec


@dataclass
class Series:
    """Stamped samples: ``stamp_ns`` (header stamps, int64), ``t`` [s] and ``values`` (N, k)."""

    stamp_ns: np.ndarray
    values: np.ndarray
    log_ns: np.ndarray | None = None   # bag (receive) times of the same samples, when known

    @property
    def t(self) -> np.ndarray:
        return self.stamp_ns / 1e9

    def __len__(self) -> int:
        return int(self.stamp_ns.size)


def _empty(width: int) -> Series:
    return Series(np.empty(0, dtype=np.int64), np.empty((0, width)))


@dataclass
class PointSets:
    """Stamped sets of points (/human/body_points: one PoseArray's positions per sample):
    ``stamp_ns`` (header stamps, int64), ``points`` (one (k, 3) array [m] per sample, k may
    change between samples), ``frames`` (header.frame_id) and the bag times ``log_ns``."""

    stamp_ns: np.ndarray
    points: list
    frames: list
    log_ns: np.ndarray

    def __len__(self) -> int:
        return int(self.stamp_ns.size)


def _point_sets(messages, log_times) -> PointSets:
    """Positions of PoseArray messages (orientations ignored), in the given (stamp) order."""
    stamps = np.fromiter((stamp_ns(m.header.stamp) for m in messages), dtype=np.int64,
                         count=len(messages))
    points = [np.array([(p.position.x, p.position.y, p.position.z) for p in m.poses],
                       dtype=float).reshape(-1, 3) for m in messages]
    return PointSets(stamps, points, [m.header.frame_id for m in messages],
                     np.asarray(list(log_times), dtype=np.int64))


@dataclass
class RunData:
    """The run rebuilt from a bag: arrays keyed by header stamps (simulated time)."""

    name: str
    contents: BagContents
    joint_names: list
    q: Series
    qd: Series
    effort: Series
    commands: list            # [(state stamp ns or None, log time ns, data tuple)]
    human: Series
    tip: Series
    tip_desired: Series
    force_direction: Series
    diagnostics: Series
    diagnostic_names: list
    robot_description: str | None
    rosout: list              # [(stamp ns, node name, level, text)]
    warnings: list
    # contact safety (absent from older bags: empty)
    body_points: PointSets | None = None      # /human/body_points
    contact: Series | None = None             # /posture_controller/contact values
    contact_names: list = field(default_factory=list)
    #: where tip, tip_desired and force_direction came from: a topic, or the diagnostics
    vector_sources: dict = field(default_factory=dict)

    @property
    def path(self) -> Path:
        return self.contents.path


def _point_series(messages, attr: str, log_times=None) -> Series:
    if not messages:
        return _empty(3)
    stamps = np.fromiter((stamp_ns(m.header.stamp) for m in messages), dtype=np.int64,
                         count=len(messages))
    values = np.array([(getattr(m, attr).x, getattr(m, attr).y, getattr(m, attr).z)
                       for m in messages], dtype=float)
    logs = None if log_times is None else np.asarray(log_times, dtype=np.int64)
    return Series(stamps, values, logs)


def _sorted_with_log_times(contents: BagContents, topic: str):
    """(messages, bag times) of ``topic`` sorted by header stamp."""
    record = contents.topics.get(topic)
    if record is None or not record.messages:
        return [], []
    pairs = sorted(zip(record.messages, record.log_times), key=lambda p: stamp_ns(p[0].header.stamp))
    return [p[0] for p in pairs], [p[1] for p in pairs]


def _joint_series(messages, joint_names, warnings: list, topic: str, log_times=()):
    """q, q̇, effort as (N, n) in ``joint_names`` order, matched by NAME in each message."""
    n = len(joint_names)
    rows_q, rows_qd, rows_e, stamps, logs = [], [], [], [], []
    skipped = 0
    index_cache: dict[tuple, list | None] = {}
    log_times = list(log_times) or [0] * len(messages)
    for m, log_time in zip(messages, log_times):
        names = tuple(m.name)
        idx = index_cache.get(names, ())
        if idx == ():
            lookup = {name: i for i, name in enumerate(names)}
            idx = [lookup[j] for j in joint_names] if all(j in lookup for j in joint_names) else None
            index_cache[names] = idx
        pos = np.asarray(m.position, dtype=float)
        if idx is None or pos.size != len(names):
            skipped += 1
            continue
        vel = np.asarray(m.velocity, dtype=float)
        eff = np.asarray(m.effort, dtype=float)
        stamps.append(stamp_ns(m.header.stamp))
        logs.append(log_time)
        rows_q.append(pos[idx])
        rows_qd.append(vel[idx] if vel.size == len(names) else np.full(n, np.nan))
        rows_e.append(eff[idx] if eff.size == len(names) else np.full(n, np.nan))
    if skipped:
        warnings.append(f"{topic}: {skipped} messages without all of {', '.join(joint_names)} "
                        "(or with mismatched lengths) skipped")
    if not stamps:
        return _empty(n), _empty(n), _empty(n)
    s, lg = np.asarray(stamps, dtype=np.int64), np.asarray(logs, dtype=np.int64)
    return (Series(s, np.array(rows_q), lg), Series(s, np.array(rows_qd), lg),
            Series(s, np.array(rows_e), lg))


def _diagnostics(messages, warnings: list, topic: str = DIAGNOSTICS_TOPIC):
    """A named-vector topic (JointState: name[i] labels position[i]) as (Series, names)."""
    if not messages:
        return _empty(0), []
    names = list(messages[0].name)
    rows, stamps, skipped = [], [], 0
    for m in messages:
        if list(m.name) != names or len(m.position) != len(names):
            skipped += 1
            continue
        stamps.append(stamp_ns(m.header.stamp))
        rows.append(np.asarray(m.position, dtype=float))
    if skipped:
        warnings.append(f"{topic}: {skipped} messages with other names "
                        "or lengths than the first skipped")
    return Series(np.asarray(stamps, dtype=np.int64), np.array(rows).reshape(len(rows), len(names))), names


def _vector_from_diagnostics(diagnostics: Series, names: list, prefix: str) -> Series | None:
    """The 3-vector ``<prefix>_x/_y/_z`` of the diagnostics (layout.TIP_DIAGNOSTICS), or None
    if the bag's controller did not publish those names (an older layout)."""
    keys = [f"{prefix}_{axis}" for axis in "xyz"]
    if not len(diagnostics) or not all(key in names for key in keys):
        return None
    return Series(diagnostics.stamp_ns, diagnostics.values[:, [names.index(k) for k in keys]])


def build_run(contents: BagContents, joint_names, name: str | None = None) -> RunData:
    """Arrays of one run from a read bag (messages sorted by header stamp per topic).

    The tip, desired tip and u come from the diagnostics when they carry them (every cycle;
    the topics are thinned to ``auxiliary_rate``), else from their own topics (older bags)."""
    warnings = list(contents.warnings)
    joint_msgs, joint_logs = _sorted_with_log_times(contents, JOINT_STATES_TOPIC)
    q, qd, effort = _joint_series(joint_msgs, list(joint_names), warnings, JOINT_STATES_TOPIC,
                                  joint_logs)
    record = contents.topics.get(COMMANDS_TOPIC)
    commands = []
    if record is not None and record.messages is not None:
        commands = [(command_state_stamp(m), ts, tuple(np.asarray(m.data, dtype=float)))
                    for m, ts in zip(record.messages, record.log_times)]

    sources = {}

    def points(topic, attr, prefix):
        series = _vector_from_diagnostics(diagnostics, diagnostic_names, prefix)
        if series is not None:
            sources[topic] = f"/posture_controller/diagnostics ({prefix}_x/y/z)"
            return series
        sources[topic] = topic
        msgs = sorted(contents.messages(topic), key=lambda m: stamp_ns(m.header.stamp))
        return _point_series(msgs, attr)

    diag_msgs = sorted(contents.messages(DIAGNOSTICS_TOPIC),
                       key=lambda m: stamp_ns(m.header.stamp))
    diagnostics, diagnostic_names = _diagnostics(diag_msgs, warnings)
    descriptions = contents.messages(ROBOT_DESCRIPTION_TOPIC)
    rosout = [(stamp_ns(m.stamp), m.name, int(m.level), m.msg) for m in contents.messages(ROSOUT_TOPIC)]
    person_messages, person_log_times = _sorted_with_log_times(contents, HUMAN_POSITION_TOPIC)
    body_messages, body_log_times = _sorted_with_log_times(contents, HUMAN_BODY_POINTS_TOPIC)
    contact_msgs = sorted(contents.messages(CONTACT_TOPIC), key=lambda m: stamp_ns(m.header.stamp))
    contact, contact_names = _diagnostics(contact_msgs, warnings, CONTACT_TOPIC)
    return RunData(
        name=name or contents.path.name, contents=contents, joint_names=list(joint_names),
        q=q, qd=qd, effort=effort, commands=commands,
        human=_point_series(person_messages, "point", person_log_times),
        tip=points(TIP_POSITION_TOPIC, "point", "tip"),
        tip_desired=points(TIP_POSITION_DESIRED_TOPIC, "point", "tip_desired"),
        force_direction=points(FORCE_DIRECTION_TOPIC, "vector", "force_direction"),
        diagnostics=diagnostics, diagnostic_names=diagnostic_names,
        robot_description=descriptions[-1].data if descriptions else None,
        rosout=rosout, warnings=warnings,
        body_points=_point_sets(body_messages, body_log_times) if body_messages else None,
        contact=contact if len(contact) else None, contact_names=contact_names,
        vector_sources=sources)


def load_run(path: str | Path, joint_names, name: str | None = None) -> RunData:
    """``build_run(read_bag(path))``."""
    with _warnings.catch_warnings():
        _warnings.simplefilter("ignore")
        contents = read_bag(path)
    return build_run(contents, joint_names, name)
