"""taislab_v8: the line protocol of the TaISLab 4-finger gripper firmware `lecturaMotorEncoder_V8`.

Device to host, 500000 baud, one ASCII line every 10 ms: 12 decimal numbers in degrees,
each followed by a tab, then CR LF, in the order
    θ2 f1, θ1 f1, θ2 f2, θ1 f2, θ2 f3, θ1 f3, θ2 f4, θ1 f4, θa f1, θa f2, θa f3, θa f4.
The firmware applies each sensor's sign and offset; the driver converts degrees to radians
and does nothing else to the values.

Host to device: one ASCII line `p1,p2,p3,p4` + newline of integer goal PWM per finger (the firmware
applies each motor's sign; positive closes). Dynamixel XC430 PWM units: 885 = 100 % duty.

The protocol has no checksum. The parser accepts only lines of exactly the firmware's shape
(12 fields matching -?digits[.digits], a tab after each, CR LF) within ±360°, and drops the
first line after every (re)start because it may begin mid-line. A corruption that leaves a
well-formed line (a digit changed, a number cut right before the next line's first number)
cannot be told from a real line by any receiver: use phri_frame_v1 where that matters.
"""
import re

import numpy as np

from .base import Decoded, ProtocolError
from .drops import DropCounter, implausible

N_FINGERS = 4
N_FIELDS = 12
PWM_FULL_SCALE = 885          # XC430 PWM limit register: 885 units = 100 % duty
MAX_LINE_BYTES = 256          # a valid line is at most ~12 x 9 bytes; longer is not one
MAX_ABS_DEGREES = 360.0

_LINE = re.compile(rb'(?:-?[0-9]+(?:\.[0-9]+)?\t){12}\r')
_NUMBER = re.compile(rb'-?[0-9]+(?:\.[0-9]+)?')
_NON_FINITE = {b'nan', b'inf', b'-inf', b'ovf', b'-nan'}   # what Arduino's print(float) writes


class V8Parser:
    """Bytes in, decoded samples out; never raises on any input."""

    def __init__(self, nominal_period: float, limits=None):
        self.period = nominal_period
        self.limits = limits            # the description's SignalLimits: angles beyond are dropped
        self.drops = DropCounter()
        self.reset()

    def reset(self):
        """Start over, as after (re)opening the port: the next line may be partial."""
        self._buffer = bytearray()
        self._started = False        # seen the end of a first (possibly partial) line
        self._skipping = False       # inside an overlong line, discarding up to its LF
        self._ticks = 0              # line terminators seen: the firmware's 10 ms ticks

    @property
    def dropped(self) -> dict[str, int]:
        return self.drops.counts

    def feed(self, data: bytes) -> list[Decoded]:
        out = []
        base = len(self._buffer)     # data[k] is self._buffer[base + k]
        self._buffer += data
        start = 0
        while True:
            end = self._buffer.find(b'\n', start)
            if end < 0:
                break
            line = bytes(self._buffer[start:end])
            self._ticks += 1
            decoded = self._line(line, end + 1 - base)
            if decoded is not None:
                out.append(decoded)
            start = end + 1
        del self._buffer[:start]
        if len(self._buffer) > MAX_LINE_BYTES:
            if not self._skipping:
                self.drops.drop('overlong_line', f'no line end within {MAX_LINE_BYTES} bytes')
            self._skipping = True
            self._buffer.clear()
        return out

    def _line(self, line: bytes, end_offset: int) -> Decoded | None:
        if self._skipping:           # the tail of an overlong line, already counted
            self._skipping = False
            return None
        if not self._started:
            self._started = True
            if line:
                self.drops.drop('partial_first_line', 'first line after (re)start discarded')
            return None
        if len(line) > MAX_LINE_BYTES:
            self.drops.drop('overlong_line', f'a line of {len(line)} bytes')
            return None
        if _LINE.fullmatch(line) is None:
            self._classify(line)
            return None
        values = np.array([float(x) for x in line[:-2].split(b'\t')])
        if np.abs(values).max() > MAX_ABS_DEGREES:
            self.drops.drop('out_of_range', f'angle beyond ±{MAX_ABS_DEGREES:.0f}° in {line[:80]!r}')
            return None
        values = np.radians(values)
        joints = np.empty((N_FINGERS, 3))
        joints[:, 0] = values[8:12]        # θa
        joints[:, 1] = values[1:8:2]       # θ1
        joints[:, 2] = values[0:8:2]       # θ2
        why = implausible(self.limits, joints)
        if why:
            self.drops.drop('out_of_range', f'{why} in {line[:80]!r}')
            return None
        return Decoded(joints, None, None, self._ticks * self.period, end_offset, len(line) + 1)

    def _classify(self, line: bytes):
        shown = line[:80]
        if any(b < 0x09 or 0x0d < b < 0x20 or b > 0x7e for b in line):
            self.drops.drop('garbage', f'non-printable bytes in {shown!r}')
        elif not line.endswith(b'\t\r'):
            self.drops.drop('bad_terminator', f'line does not end with TAB CR LF: {shown!r}')
        else:
            fields = line[:-2].split(b'\t')
            if len(fields) != N_FIELDS:
                self.drops.drop('field_count', f'{len(fields)} fields, expected {N_FIELDS}: {shown!r}')
            elif any(f.strip().lower() in _NON_FINITE for f in fields):
                self.drops.drop('non_finite', f'non-finite value in {shown!r}')
            else:
                self.drops.drop('non_numeric', f'field not a decimal number in {shown!r}')


class TaislabV8:
    name = 'taislab_v8'
    default_baud = 500000
    nominal_period = 0.010
    keepalive_period = None
    sample_bytes = N_FIELDS * len(b'-359.99\t') + 2     # the firmware's longest line, with CR LF

    def __init__(self, n_fingers: int = N_FINGERS, heartbeat_timeout: float | None = None, limits=None):
        # (heartbeat_timeout: the V8 firmware has no heartbeat; accepted as every protocol's is)
        if n_fingers != N_FINGERS:
            raise ProtocolError(f'{self.name} speaks for {N_FINGERS} fingers; the gripper has {n_fingers}')
        self.limits = limits

    def parser(self) -> V8Parser:
        return V8Parser(self.nominal_period, self.limits)

    @staticmethod
    def _pwm_line(values) -> bytes:
        return (','.join(str(int(v)) for v in values) + '\n').encode('ascii')

    @staticmethod
    def _units(duty: float) -> int:
        if not np.isfinite(duty) or not 0.0 <= duty <= 1.0:
            raise ProtocolError(f'duty ratio must be in [0, 1], got {duty}')
        return int(round(duty * PWM_FULL_SCALE))

    def close_pwm(self, duty) -> bytes:
        """Close with a goal PWM duty ratio: one for all fingers or one per finger."""
        duties = np.broadcast_to(np.asarray(duty, dtype=float), (N_FINGERS,))
        return self._pwm_line([self._units(d) for d in duties])

    def open(self, duty: float) -> bytes:
        return self._pwm_line([-self._units(duty)] * N_FINGERS)

    def close_current(self, amps: float) -> bytes:
        raise ProtocolError(f'{self.name} commands goal PWM only; use close_mode pwm')

    def relax(self) -> bytes:
        return self._pwm_line([0] * N_FINGERS)

    def keepalive(self) -> bytes | None:
        return None

    def describe_status(self, status) -> str:
        return 'not reported by this protocol'
