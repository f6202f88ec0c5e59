"""Both protocols on the wire, byte for byte: where each decoded sample lies in the data
(the serial link back-dates its stamp from that), every host command, the heartbeat."""
import struct

import pytest

from gripper_driver.protocols import make_protocol
from gripper_driver.protocols.base import ProtocolError
from gripper_driver.protocols.framed import (
    CLOSE_CURRENT,
    HEARTBEAT,
    OPEN,
    RELAX,
    RawSample,
    crc32,
    encode_frame,
    encode_sample,
)
from phri_live.emulators import v8_line
from test.driver.test_driver_protocols import raw_sample


def test_v8_samples_know_their_place_and_length_in_the_data():
    lines = [v8_line([float(k)] * 12) for k in (1, 22, 333)]
    parser = make_protocol('taislab_v8', 4).parser()
    parser.feed(b'junk\r\n')
    data = b''.join(lines)
    decoded = parser.feed(data)
    ends = [sum(len(line) for line in lines[:k + 1]) for k in range(3)]
    assert [(d.end_offset, d.n_bytes) for d in decoded] == [(e, len(line)) for e, line in zip(ends, lines)]
    # a sample begun in an earlier read: its end counts from the start of this read's data
    head, tail = lines[0][:10], lines[0][10:] + lines[1]
    parser.feed(head)
    decoded = parser.feed(tail)
    assert [(d.end_offset, d.n_bytes) for d in decoded] == [(len(lines[0]) - 10, len(lines[0])),
                                                            (len(tail), len(lines[1]))]


def test_frames_know_their_place_and_length_in_the_data():
    frames = [encode_sample(raw_sample(s)) for s in range(3)]
    parser = make_protocol('phri_frame_v1', 4).parser()
    decoded = parser.feed(b'\x00\x01' + b''.join(frames))
    ends = [2 + sum(len(f) for f in frames[:k + 1]) for k in range(3)]
    assert [(d.end_offset, d.n_bytes) for d in decoded] == [(e, len(f)) for e, f in zip(ends, frames)]


def frame_fields(frame: bytes):
    assert frame[:2] == b'\xa5\x5a' and len(frame) == frame[2] + 7
    assert struct.unpack('<I', frame[-4:])[0] == crc32(frame[2:-4])
    return frame[3], struct.unpack('<H', frame[4:6])[0], frame[6:-4]


def test_every_host_command_and_the_heartbeat_on_the_wire():
    proto = make_protocol('phri_frame_v1', 4, heartbeat_timeout=0.3)
    # the heartbeat four times per device timeout (docs/protocol.md): one lost one never
    # lets the device relax while the host lives
    assert proto.keepalive_period == pytest.approx(0.3 / 4)
    commands = [proto.open(0.15), proto.close_current(0.35), proto.relax(), proto.keepalive()]
    fields = [frame_fields(c) for c in commands]
    assert [f[0] for f in fields] == [OPEN, CLOSE_CURRENT, RELAX, HEARTBEAT]
    assert len({f[1] for f in fields}) == 4                      # a new sequence number each
    assert struct.unpack('<B4h', fields[0][2]) == (4, 1500, 1500, 1500, 1500)   # duty x 10000
    assert struct.unpack('<B4h', fields[1][2]) == (4, 350, 350, 350, 350)       # mA
    assert fields[2][2] == b'' and struct.unpack('<H', fields[3][2]) == (300,)  # ms
    assert struct.unpack('<B4h', frame_fields(proto.close_current(32.767))[2])[1] == 32767
    for bad in (-0.001, 32.768, float('nan')):
        with pytest.raises(ProtocolError, match='current limit'):
            proto.close_current(bad)


def test_v8_commands_accept_the_whole_duty_range_and_nothing_beyond():
    v8 = make_protocol('taislab_v8', 4)
    assert v8.close_pwm(0.0) == b'0,0,0,0\n' and v8.open(1.0) == b'-885,-885,-885,-885\n'
    for bad in (-0.01, 1.01, float('inf')):
        with pytest.raises(ProtocolError, match='duty ratio'):
            v8.close_pwm(bad)


def test_a_frame_larger_than_its_length_byte_can_say_is_refused():
    # LEN (one byte) counts TYPE, SEQ and the payload: 252 payload bytes are the most
    assert frame_fields(encode_frame(OPEN, 1, bytes(252)))[2] == bytes(252)
    with pytest.raises(ProtocolError, match='does not fit one frame'):
        encode_frame(OPEN, 1, bytes(253))
    with pytest.raises(ProtocolError, match='does not fit one frame'):
        encode_sample(RawSample(0, 0, 0, 0, raw_sample(0, n=13).fingers))
