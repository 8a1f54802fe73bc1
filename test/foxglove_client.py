"""A minimal Foxglove WebSocket client for the tests (``websockets``, the SDK's subprotocol
``foxglove.sdk.v1``): JSON control messages, binary message data with its log time.

Import from a test under ``test/`` (put this directory on the path, as for ``ros_helpers``).
"""

import asyncio
import json
import socket
import struct
import time

SUBPROTOCOL = "foxglove.sdk.v1"
OPCODE_MESSAGE_DATA = 1
TIMEOUT = 30.0          # s, the default bound of every wait
RECHECK_S = 0.5         # s: a wait re-checks its predicate at least this often


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


class Client:
    """A minimal Foxglove WebSocket client: JSON control messages, binary message data."""

    def __init__(self, ws):
        self.ws, self.server_info, self.channels, self.statuses = ws, None, {}, []
        self.messages = []          # (subscription id, log time ns, payload bytes)

    @classmethod
    async def connect(cls, port: int):
        import websockets
        ws = await asyncio.wait_for(websockets.connect(f"ws://127.0.0.1:{port}",
                                                       subprotocols=[SUBPROTOCOL],
                                                       max_size=None), TIMEOUT)
        return cls(ws)

    def _take(self, message) -> None:
        if isinstance(message, bytes):
            assert message[0] == OPCODE_MESSAGE_DATA, f"unexpected binary opcode {message[0]}"
            sub, log_time = struct.unpack_from("<IQ", message, 1)
            self.messages.append((sub, log_time, message[13:]))
            return
        op = json.loads(message)
        if op["op"] == "serverInfo":
            self.server_info = op
        elif op["op"] == "advertise":
            for channel in op["channels"]:
                self.channels[channel["topic"]] = channel
        elif op["op"] == "status":
            self.statuses.append(op)

    async def until(self, predicate, what: str, timeout: float = TIMEOUT) -> None:
        deadline = time.monotonic() + timeout
        while not predicate():
            left = deadline - time.monotonic()
            if left <= 0:
                raise AssertionError(f"timed out after {timeout} s waiting for {what}; "
                                     f"channels {sorted(self.channels)}, statuses {self.statuses}")
            try:
                self._take(await asyncio.wait_for(self.ws.recv(), min(left, RECHECK_S)))
            except asyncio.TimeoutError:
                continue

    async def subscribe(self, topics: dict[str, int]) -> None:
        """``{topic: subscription id}``, once the topics are advertised."""
        await self.until(lambda: all(t in self.channels for t in topics),
                         f"the channels {sorted(topics)}")
        await self.ws.send(json.dumps({"op": "subscribe", "subscriptions": [
            {"id": sub, "channelId": self.channels[t]["id"]} for t, sub in topics.items()]}))

    def payloads(self, sub: int) -> list[bytes]:
        return [data for s, _, data in self.messages if s == sub]

    def count(self, sub: int) -> int:
        return sum(1 for s, _, _ in self.messages if s == sub)
