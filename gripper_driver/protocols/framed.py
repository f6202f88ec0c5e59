"""phri_frame_v1: the project's framed binary protocol (specified in docs/protocol.md).

Every frame, both directions, little-endian:
    A5 5A | LEN u8 | TYPE u8 | SEQ u16 | PAYLOAD (LEN-3 bytes) | CRC u32
LEN counts TYPE, SEQ and PAYLOAD; CRC is CRC-32 (the zlib / IEEE 802.3 one) over
LEN..PAYLOAD. Device to host: SAMPLE frames (status, last command acknowledged,
device clock, per finger servo position, velocity, present current, present PWM and both
passive-joint angles). Host to device: OPEN, CLOSE_PWM, CLOSE_CURRENT, RELAX, HEARTBEAT;
the device relaxes its servos when no valid host frame arrives within the heartbeat timeout.

The parser resynchronises by itself: bytes before a sync pair are garbage, a header with an
impossible LEN or a frame whose CRC fails costs one byte and the search starts again.
"""
import itertools
import struct
import zlib
from dataclasses import dataclass

import numpy as np

from msg_conventions.params import load_spec

from .base import Decoded, ProtocolError
from .drops import DropCounter, implausible

SYNC = b'\xa5\x5a'
CRC_BYTES = 4
OVERHEAD = 7                              # a frame is LEN + 7 bytes: sync 2, LEN 1, CRC 4

SAMPLE = 0x01
OPEN, CLOSE_PWM, CLOSE_CURRENT, RELAX, HEARTBEAT = 0x10, 0x11, 0x12, 0x13, 0x14

SAMPLE_HEAD = struct.Struct('<BHIB')      # status, ack_seq, time_us, n_fingers
FINGER = np.dtype([('servo_position', '<i4'), ('servo_velocity', '<i4'), ('current', '<i2'),
                   ('pwm', '<i2'), ('proximal', '<i4'), ('distal', '<i4')])
NOT_MEASURED = -2 ** 31                   # INT32_MIN in an angle field
MICRO = 1e-6                              # angles in µrad, velocities in µrad/s, time in µs
MILLI = 1e-3                              # current in mA
PWM_SCALE = 1e-4                          # PWM duty ratio x 10000

STATUS_MODE_MASK = 0x03
MODES = ('relaxed', 'open', 'close_pwm', 'close_current')
STATUS_WATCHDOG = 0x04                    # relaxed because the host's heartbeat stopped
STATUS_SERVO_FAULT = 0x08                 # servo fields of this frame are not valid
STATUS_ENCODER_FAULT = 0x10               # passive-joint fields of this frame are not valid
STATUS_RESERVED = 0xE0


def crc32(data) -> int:
    """CRC-32 (ISO-HDLC, as zlib): poly 0x04C11DB7 reflected, init and final XOR 0xFFFFFFFF.

    32 bits rather than 16: a corrupted frame passes a CRC-16 once in 65536, which at one
    corrupt frame a second on a noisy cable is one bad sample published every 18 hours."""
    return zlib.crc32(data)


def sample_len(n_fingers: int) -> int:
    return 3 + SAMPLE_HEAD.size + FINGER.itemsize * n_fingers


def encode_frame(frame_type: int, seq: int, payload: bytes = b'') -> bytes:
    length = 3 + len(payload)
    if length > 255:
        raise ProtocolError(f'payload of {len(payload)} bytes does not fit one frame')
    body = struct.pack('<BBH', length, frame_type, seq & 0xFFFF) + payload
    return SYNC + body + struct.pack('<I', crc32(body))


@dataclass(frozen=True)
class RawSample:
    """A SAMPLE frame's fields as integers on the wire (what a device encodes)."""

    seq: int
    status: int
    ack_seq: int
    time_us: int
    fingers: np.ndarray          # structured array of FINGER, one row per finger


def encode_sample(raw: RawSample) -> bytes:
    fingers = np.asarray(raw.fingers, dtype=FINGER)
    payload = SAMPLE_HEAD.pack(raw.status, raw.ack_seq, raw.time_us, len(fingers)) + fingers.tobytes()
    return encode_frame(SAMPLE, raw.seq, payload)


def _angles(values: np.ndarray) -> np.ndarray:
    return np.where(values == NOT_MEASURED, np.nan, values * MICRO)


def sample_values(fingers: np.ndarray):
    """Wire integers -> (joints (n,3) rad [θa, θ1, θ2], current A, PWM duty ratio)."""
    joints = np.stack([_angles(fingers['servo_position']), _angles(fingers['proximal']),
                       _angles(fingers['distal'])], axis=-1)
    return joints, fingers['current'] * MILLI, fingers['pwm'] * PWM_SCALE


class FrameParser:
    """Bytes in, decoded SAMPLE frames out; never raises on any input."""

    def __init__(self, n_fingers: int, limits=None):
        self.n_fingers = n_fingers
        self.limits = limits            # the description's SignalLimits: fields beyond are dropped
        self.frame_len = sample_len(n_fingers)
        self.drops = DropCounter()
        self.last_status: int | None = None
        self.last_ack_seq: int | None = None
        self.reset()

    def reset(self):
        self._buffer = bytearray()
        self._last_seq: int | None = None
        self._last_time_us: int | None = None
        self._time_us = 0            # device clock unwrapped across u32 wraps
        self._seen_frame = False     # bytes before the first frame after a (re)open are its tail

    @property
    def dropped(self) -> dict[str, int]:
        return self.drops.counts

    def feed(self, data: bytes) -> list[Decoded]:
        out = []
        buf = self._buffer
        base = len(buf)
        buf += data
        pos = 0
        while True:
            sync = buf.find(SYNC, pos)
            if sync < 0:
                # a sync may straddle feeds: keep a last 0xA5 that is not part of a frame already read
                keep = len(buf) - 1 if len(buf) > pos and buf[-1] == SYNC[0] else len(buf)
                self._garbage(keep - pos)
                pos = keep
                break
            self._garbage(sync - pos)
            pos = sync
            if len(buf) - pos < 3:
                break
            length = buf[pos + 2]
            if length != self.frame_len:
                self._drop('bad_length',
                           f'LEN {length}, a SAMPLE of {self.n_fingers} fingers has {self.frame_len}')
                pos += 1
                continue
            end = pos + length + OVERHEAD
            if end > len(buf):
                break
            body = bytes(buf[pos + 2:end - CRC_BYTES])
            if crc32(body) != int.from_bytes(buf[end - CRC_BYTES:end], 'little'):
                self._drop('checksum', f'CRC mismatch in a frame at byte {pos}')
                pos += 1
                continue
            decoded = self._frame(body, end - base)
            if decoded is not None:
                out.append(decoded)
            pos = end
        del buf[:pos]
        return out

    def _garbage(self, n_bytes: int):
        """One run of bytes outside any frame (including the rest of a corrupt one)."""
        if n_bytes:
            self._drop('garbage', f'{n_bytes} bytes outside any frame')

    def _drop(self, cause: str, detail: str):
        """Until the first valid frame after a (re)open, whatever fails is the remains of
        frames in flight when the port opened: expected, counted as partial_first_frame."""
        if self._seen_frame:
            self.drops.drop(cause, detail)
        else:
            self.drops.drop('partial_first_frame', f'{cause} before the first frame after (re)start: {detail}')

    def _frame(self, body: bytes, end_offset: int) -> Decoded | None:
        self._seen_frame = True
        _, frame_type, seq = struct.unpack_from('<BBH', body)
        if frame_type != SAMPLE:
            self.drops.drop('unknown_type', f'frame type 0x{frame_type:02x} from the device')
            return None
        status, ack_seq, time_us, n = SAMPLE_HEAD.unpack_from(body, 4)
        if n != self.n_fingers:
            self.drops.drop('wrong_finger_count', f'frame for {n} fingers, gripper has {self.n_fingers}')
            return None
        if not self._sequence(seq):
            return None
        device_time = self._device_time(time_us)
        self.last_status, self.last_ack_seq = status, ack_seq
        if status & (STATUS_SERVO_FAULT | STATUS_ENCODER_FAULT | STATUS_RESERVED):
            self.drops.drop('device_fault', f'device status 0x{status:02x}: {describe_status(status)}')
            return None
        fingers = np.frombuffer(body, dtype=FINGER, count=n, offset=4 + SAMPLE_HEAD.size)
        joints, current, pwm = sample_values(fingers)
        why = implausible(self.limits, joints, current, pwm)
        if why:       # CRC-valid but impossible (INT32_MAX µrad, -32.8 A): a device or firmware fault
            self.drops.drop('out_of_range', why)
            return None
        return Decoded(joints, current, pwm, device_time, end_offset, len(body) + 2 + CRC_BYTES, status)

    def _sequence(self, seq: int) -> bool:
        """Count frames lost in transit; refuse a repeated SEQ (a duplicate is not new)."""
        if self._last_seq is not None:
            if seq == self._last_seq:
                self.drops.drop('duplicate', f'SEQ {seq} received twice')
                return False
            lost = (seq - self._last_seq - 1) & 0xFFFF
            if lost >= 0x8000:       # SEQ went back: the device restarted; nothing was lost
                pass
            elif lost:
                self.drops.drop('sequence_gap', f'{lost} frames missing before SEQ {seq}', n=lost)
        self._last_seq = seq
        return True

    def _device_time(self, time_us: int) -> float:
        if self._last_time_us is None:
            self._time_us = time_us
        else:
            step = (time_us - self._last_time_us) & 0xFFFFFFFF
            # forward (incl. u32 wrap) if under half the range; else the device restarted
            self._time_us = self._time_us + step if step < 2 ** 31 else time_us
        self._last_time_us = time_us
        return self._time_us * MICRO


def describe_status(status: int) -> str:
    words = [MODES[status & STATUS_MODE_MASK]]
    if status & STATUS_WATCHDOG:
        words.append('relaxed by heartbeat timeout')
    if status & STATUS_SERVO_FAULT:
        words.append('servo fault')
    if status & STATUS_ENCODER_FAULT:
        words.append('encoder fault')
    if status & STATUS_RESERVED:
        words.append('reserved bits set')
    return ', '.join(words)


# [s] the driver's heartbeat_timeout default (gripper_driver/parameters.yaml)
HEARTBEAT_TIMEOUT = load_spec('gripper_driver').default('heartbeat_timeout')


class PhriFrameV1:
    name = 'phri_frame_v1'
    default_baud = 1000000
    nominal_period = 0.002

    def __init__(self, n_fingers: int, heartbeat_timeout: float = HEARTBEAT_TIMEOUT, limits=None):
        if not 1 <= n_fingers <= 12:
            raise ProtocolError(f'{self.name} carries 1 to 12 fingers per frame, not {n_fingers}')
        self.n_fingers = n_fingers
        self.heartbeat_timeout = heartbeat_timeout
        self.keepalive_period = heartbeat_timeout / 4
        self.limits = limits
        self.sample_bytes = sample_len(n_fingers) + OVERHEAD
        self._seq = itertools.count()

    def parser(self) -> FrameParser:
        return FrameParser(self.n_fingers, self.limits)

    def _command(self, frame_type: int, payload: bytes = b'') -> bytes:
        return encode_frame(frame_type, next(self._seq), payload)

    def _fingers(self, value, scale: float, what: str) -> bytes:
        """N, then one i16 per finger: `value` is one for all fingers or one per finger."""
        try:
            values = np.broadcast_to(np.asarray(value, dtype=float), (self.n_fingers,))
        except ValueError as exc:
            raise ProtocolError(f'{what}: one value or {self.n_fingers}, got {value!r}') from exc
        units = [round(v / scale) if np.isfinite(v) else -1 for v in values]
        if not all(0 <= u <= 32767 for u in units):
            raise ProtocolError(f'{what} must be finite, >= 0 and at most {32767 * scale:g}; got {value}')
        return struct.pack(f'<B{self.n_fingers}h', self.n_fingers, *units)

    def open(self, duty: float) -> bytes:
        if not duty <= 1.0:
            raise ProtocolError(f'opening duty ratio must be in [0, 1], got {duty}')
        return self._command(OPEN, self._fingers(duty, PWM_SCALE, 'opening duty ratio'))

    def close_pwm(self, duty) -> bytes:
        """CLOSE_PWM with a goal PWM duty ratio: one for all fingers or one per finger."""
        if not np.all(np.asarray(duty, dtype=float) <= 1.0):
            raise ProtocolError(f'closing duty ratio must be in [0, 1], got {duty}')
        return self._command(CLOSE_PWM, self._fingers(duty, PWM_SCALE, 'closing duty ratio'))

    def close_current(self, amps: float) -> bytes:
        return self._command(CLOSE_CURRENT, self._fingers(amps, MILLI, 'current limit [A]'))

    def relax(self) -> bytes:
        return self._command(RELAX)

    def keepalive(self) -> bytes:
        return self._command(HEARTBEAT, struct.pack('<H', int(round(self.heartbeat_timeout * 1000))))

    def describe_status(self, status) -> str:
        return 'no sample yet' if status is None else describe_status(status)
