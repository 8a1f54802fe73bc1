"""One serialized message appended to a ``rosbags`` MCAP bag being written, in one struct pack.

The recorder writes every message of the system (~5 per 1 kHz control cycle). ``rosbags``'
``Writer.write`` checks the connection against its list, then its MCAP storage builds the
Message record field by field through a scratch ``BytesIO`` (a dozen Python calls): ~10–16 µs
per message, a large part of the recorder's CPU. ``McapAppender.write`` does the same
bookkeeping (the bag's, the storage's and the chunk's time range, the channel and connection
counts, the chunk's message index) and appends the record, opcode 0x05 | length | channel id | sequence 0 | log time |
publish time | data, with one ``struct`` pack: the bytes ``rosbags`` writes, checked in
test/analysis/test_bag.py against its own path (byte for byte, across chunk boundaries).

``McapAppender.attach(writer)`` returns None if the writer is not the ``rosbags`` MCAP storage
this was written against (another storage, per-message compression, attributes missing): the
caller then uses ``Writer.write``.
"""

from __future__ import annotations

import struct

#: opcode, record length, channel id, sequence, log time, publish time (MCAP Message record)
MESSAGE_RECORD = struct.Struct("<BQHIQQ")
MESSAGE_OPCODE = 0x05
MESSAGE_FIELDS_SIZE = 22          # channel id, sequence, log time, publish time [bytes]
CHUNK_LIMIT = 2 ** 20             # rosbags closes a chunk past this many bytes
_STORAGE_ATTRIBUTES = ("chunk", "channel_stats", "message_start_time", "message_end_time",
                       "close_chunk")
_CHUNK_ATTRIBUTES = ("bio", "msgs", "message_start_time", "message_end_time")


class McapAppender:
    """Appends messages to an open ``rosbags.rosbag2.Writer`` with MCAP storage (see module)."""

    __slots__ = ("_writer", "_storage", "_counts")

    def __init__(self, writer):
        self._writer, self._storage, self._counts = writer, writer.storage, writer.counts

    @classmethod
    def attach(cls, writer) -> McapAppender | None:
        """An appender for ``writer`` (opened), or None where its own ``write`` must be used."""
        from rosbags.rosbag2.enums import CompressionMode
        storage = getattr(writer, "storage", None)
        chunk = getattr(storage, "chunk", None)
        if (type(storage).__name__ != "McapWriter"
                or getattr(writer, "compression_mode", None) != CompressionMode.NONE
                or not isinstance(getattr(writer, "counts", None), dict)
                or not all(hasattr(writer, a) for a in ("min_timestamp", "max_timestamp"))
                or not all(hasattr(storage, a) for a in _STORAGE_ATTRIBUTES)
                or not all(hasattr(chunk, a) for a in _CHUNK_ATTRIBUTES)):
            return None
        return cls(writer)

    def write(self, connection, timestamp: int, data: bytes) -> None:
        """Append ``data`` (serialized) on ``connection`` with log and publish time ``timestamp``."""
        storage, cid = self._storage, connection.id
        chunk = storage.chunk
        _widen(storage, "message_start_time", "message_end_time", timestamp)
        _widen(chunk, "message_start_time", "message_end_time", timestamp)
        _widen(self._writer, "min_timestamp", "max_timestamp", timestamp)
        storage.channel_stats[cid] += 1
        bio = chunk.bio
        chunk.msgs[cid].append((timestamp, bio.tell()))
        bio.write(MESSAGE_RECORD.pack(MESSAGE_OPCODE, MESSAGE_FIELDS_SIZE + len(data), cid, 0,
                                      timestamp, timestamp))
        bio.write(data)
        if bio.tell() > CHUNK_LIMIT:
            storage.close_chunk()
        self._counts[cid] += 1


def _widen(holder, first: str, last: str, timestamp: int) -> None:
    """Widen ``holder``'s time range (attributes ``first``, ``last`` [ns]) to ``timestamp``."""
    if timestamp < getattr(holder, first):
        setattr(holder, first, timestamp)
    if timestamp > getattr(holder, last):
        setattr(holder, last, timestamp)
