"""The per-sample messages in their wire form: CDR bytes, as the middleware carries them.

The chain publishes and receives its per-sample topics (joint_states, the actuator
topics, interaction_wrench, intent, contact_forces, twist_cmd) as serialised messages:
rclpy's `publish(bytes)` and `raw=True` subscriptions. Building an rclpy message in
Python and converting it to C, then back to Python at the receiver, is where a hop spends
a third of its time at 100 Hz (bench.hop); these writers produce bytes rclpy reads as the
same message, and the decoders read any plain-CDR message back with every bound checked,
so a malformed buffer is a `WireError`, never a crash or a wrong number.

The format is the one ROS 2's middlewares use for these types: a 4-byte encapsulation
header (plain CDR, little- or big-endian), then the fields in order, each aligned to its
own size counted from the end of that header; strings and sequences carry a uint32 length
(strings with their terminating NUL).
"""
from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np

from .stamps import NS_PER_SECOND, split_ns, to_ns

CDR_LE = b'\x00\x01\x00\x00'
_BYTE_ORDERS = {b'\x00\x01': '<', b'\x00\x00': '>'}     # plain CDR, little / big endian
_BODY = 4            # alignment is counted from the end of the encapsulation header


class WireError(ValueError):
    """Bytes that are not a well-formed message of the expected type."""


def _pad(buf: bytearray, size: int) -> None:
    buf += bytes(-(len(buf) - _BODY) % size)


def _string(buf: bytearray, text: str) -> None:
    data = text.encode() + b'\0'
    _pad(buf, 4)
    buf += struct.pack('<I', len(data))
    buf += data


def _doubles(buf: bytearray, values) -> None:
    """A float64 sequence: its length, then (aligned to 8) the values."""
    array = np.asarray(values, dtype='<f8').reshape(-1)
    _pad(buf, 4)
    buf += struct.pack('<I', array.size)
    if array.size:
        _pad(buf, 8)
        buf += array.tobytes()


def _header(frame_id: str) -> bytearray:
    """Encapsulation, a zero stamp (filled in per message) and the frame."""
    buf = bytearray(CDR_LE + bytes(8))
    _string(buf, frame_id)
    return buf


def _set_stamp(buf: bytearray, stamp_ns: int) -> None:
    struct.pack_into('<iI', buf, _BODY, *split_ns(stamp_ns))


class JointStateWriter:
    """sensor_msgs/JointState bytes for one frame and one list of joint names."""

    def __init__(self, frame_id: str, names):
        self._start = _header(frame_id)
        _pad(self._start, 4)
        self._start += struct.pack('<I', len(names))
        for name in names:
            _string(self._start, name)

    def encode(self, stamp_ns: int, position=(), velocity=(), effort=()) -> bytes:
        buf = bytearray(self._start)
        _set_stamp(buf, stamp_ns)
        for values in (position, velocity, effort):
            _doubles(buf, values)
        return bytes(buf)


class VectorsWriter:
    """Bytes of a stamped message whose body is float64 fields only: geometry_msgs
    WrenchStamped and TwistStamped (6 values), Vector3Stamped (3)."""

    def __init__(self, frame_id: str, n_values: int):
        self._start = _header(frame_id)
        _pad(self._start, 8)
        self._format = f'<{n_values}d'
        self._values_at = len(self._start)
        self._start += bytes(8 * n_values)

    def encode(self, stamp_ns: int, values) -> bytes:
        buf = bytearray(self._start)
        _set_stamp(buf, stamp_ns)
        struct.pack_into(self._format, buf, self._values_at, *map(float, values))
        return bytes(buf)


@dataclass(frozen=True)
class JointStateData:
    """A decoded JointState; the arrays are read-only views of the bytes."""

    stamp_ns: int
    frame_id: str
    name: tuple[str, ...]
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray


@dataclass(frozen=True)
class VectorsData:
    """A decoded stamped message of float64 fields (see VectorsWriter)."""

    stamp_ns: int
    frame_id: str
    values: tuple[float, ...]


class _Reader:

    def __init__(self, data: bytes, what: str):
        self.what = what
        self.data = bytes(data)
        self.order = _BYTE_ORDERS.get(self.data[:2])
        if self.order is None:
            raise WireError(f'{what}: not plain CDR (encapsulation {self.data[:4].hex() or "missing"})')
        self.at = _BODY

    def _take(self, size: int, align: int) -> int:
        start = self.at + (-(self.at - _BODY) % align)
        if start + size > len(self.data):
            raise WireError(f'{self.what}: {len(self.data)} bytes end inside a field at byte {start}')
        self.at = start + size
        return start

    def unpack(self, fields: str, align: int) -> tuple:
        layout = struct.Struct(self.order + fields)
        return layout.unpack_from(self.data, self._take(layout.size, align))

    def count(self, item_size: int) -> int:
        (n,) = self.unpack('I', 4)
        if n * item_size > len(self.data) - self.at:
            raise WireError(f'{self.what}: a sequence of {n} does not fit in {len(self.data)} bytes')
        return n

    def string(self) -> str:
        n = self.count(1)
        start = self._take(n, 1)
        raw = self.data[start:start + n]
        if n == 0 or raw[-1] != 0:
            raise WireError(f'{self.what}: a string without its terminating NUL')
        try:
            return raw[:-1].decode()
        except UnicodeDecodeError as exc:
            raise WireError(f'{self.what}: a string that is not UTF-8 ({exc.reason})') from None

    def stamp(self) -> int:
        sec, nanosec = self.unpack('iI', 4)
        if nanosec >= NS_PER_SECOND:
            raise WireError(f'{self.what}: nanosec {nanosec} of a stamp is not below 1e9')
        return to_ns(sec, nanosec)

    def doubles(self) -> np.ndarray:
        n = self.count(8)
        if n == 0:
            return np.empty(0)
        return np.frombuffer(self.data, self.order + 'f8', n, self._take(8 * n, 8))


def stamp_of(data: bytes) -> int:
    """The header stamp [ns] of a stamped message's bytes (every type here starts with one)."""
    reader = _Reader(data, 'a stamped message')
    return reader.stamp()


def decode_joint_state(data: bytes) -> JointStateData:
    """The fields of sensor_msgs/JointState bytes, or WireError."""
    reader = _Reader(data, 'JointState')
    stamp_ns, frame_id = reader.stamp(), reader.string()
    names = tuple(reader.string() for _ in range(reader.count(5)))    # 5: a length and a NUL
    return JointStateData(stamp_ns, frame_id, names, reader.doubles(), reader.doubles(), reader.doubles())


def decode_vectors(data: bytes, n_values: int, what: str) -> VectorsData:
    """The stamp, frame and `n_values` float64 fields of a VectorsWriter type, or WireError."""
    reader = _Reader(data, what)
    stamp_ns, frame_id = reader.stamp(), reader.string()
    return VectorsData(stamp_ns, frame_id, reader.unpack(f'{n_values}d', 8))
