"""A real Foxglove WebSocket protocol client for the tests (the `websockets` library): it
connects with the protocol's subprotocol, collects the server's advertisements and the
binary message data of its subscriptions. No part of the server is mocked."""
import json
import socket
import struct
import threading
import time
from contextlib import ExitStack

from websockets.sync.client import connect

SUBPROTOCOL = 'foxglove.sdk.v1'      # foxglove-sdk 0.30's name of protocol v1
MESSAGE_DATA = 0x01                  # binary opcode: uint32 subscription id, uint64 log time, payload


def free_port() -> int:
    """A TCP port nobody listens on now, on the loopback."""
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


class Client:
    """One connection; a reader thread files every frame it receives."""

    def __init__(self, port: int, subprotocols=(SUBPROTOCOL,), timeout: float = 10.0):
        self._stack = ExitStack()
        self.ws = self._stack.enter_context(connect(f'ws://127.0.0.1:{port}', subprotocols=list(subprotocols),
                                                    open_timeout=timeout, proxy=None))
        self.server_info = json.loads(self.ws.recv(timeout))
        self.channels: dict[str, dict] = {}           # topic -> advertised channel
        self.statuses: list[dict] = []
        # subscription id -> (arrival here, monotonic s; the server's log time, ns; payload)
        self.messages: dict[int, list[tuple[float, int, bytes]]] = {}
        self.closed = threading.Event()
        self._lock = threading.RLock()   # wait_for holds it while its predicate counts
        self._subscription_topics: dict[int, str] = {}
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self):
        try:
            for frame in self.ws:
                if isinstance(frame, str):
                    self._on_json(json.loads(frame))
                elif frame and frame[0] == MESSAGE_DATA:
                    sid, log_time = struct.unpack_from('<IQ', frame, 1)
                    with self._lock:
                        self.messages.setdefault(sid, []).append((time.monotonic(), log_time, frame[13:]))
        except Exception:      # the connection closed under the reader
            pass
        finally:
            self.closed.set()

    def _on_json(self, message: dict):
        with self._lock:
            if message.get('op') == 'advertise':
                self.channels.update({c['topic']: c for c in message['channels']})
            elif message.get('op') == 'unadvertise':
                gone = set(message['channelIds'])
                self.channels = {t: c for t, c in self.channels.items() if c['id'] not in gone}
            elif message.get('op') == 'status':
                self.statuses.append(message)

    def wait_for(self, predicate, timeout: float = 15.0) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self._lock:
                if predicate():
                    return True
            time.sleep(0.02)
        with self._lock:
            return predicate()

    def subscribe(self, topics, first_id: int = 1) -> dict[str, int]:
        """Subscribe to advertised `topics`; {topic: subscription id}."""
        with self._lock:
            ids = {topic: first_id + i for i, topic in enumerate(topics)}
            subs = [{'id': sid, 'channelId': self.channels[topic]['id']} for topic, sid in ids.items()]
            self._subscription_topics.update({sid: topic for topic, sid in ids.items()})
        self.send({'op': 'subscribe', 'subscriptions': subs})
        return ids

    def send(self, message) -> None:
        self.ws.send(message if isinstance(message, (str, bytes)) else json.dumps(message))

    def received(self, sid: int) -> list[tuple[float, int, bytes]]:
        with self._lock:
            return list(self.messages.get(sid, []))

    def count(self, sid: int) -> int:
        with self._lock:
            return len(self.messages.get(sid, []))

    def close(self):
        self._stack.close()
        self._reader.join(timeout=5)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
