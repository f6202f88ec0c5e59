"""msg_conventions.wire writes what rclpy reads as the same message, reads what rclpy
wrote, and finds bad bytes a WireError, never a wrong value. (Not a byte-for-byte
comparison: rclpy leaves its padding bytes and the tail of its buffer uninitialised.)"""
import math

import numpy as np
import pytest
from geometry_msgs.msg import TwistStamped, Vector3Stamped, WrenchStamped
from hypothesis import given
from hypothesis import strategies as st
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState

from msg_conventions.stamps import split_ns
from msg_conventions.wire import (
    JointStateWriter,
    VectorsWriter,
    WireError,
    decode_joint_state,
    decode_vectors,
    stamp_of,
)

texts = st.text(st.characters(blacklist_categories=('Cs',), blacklist_characters='\0'), max_size=12)
stamps = st.integers(0, 2**31 * 10**9 - 1)
doubles = st.floats(allow_nan=True, allow_infinity=True, width=64)


def joint_state(stamp_ns, frame_id, names, position, velocity, effort) -> JointState:
    msg = JointState(name=list(names), position=list(position), velocity=list(velocity), effort=list(effort))
    msg.header.stamp.sec, msg.header.stamp.nanosec = split_ns(stamp_ns)
    msg.header.frame_id = frame_id
    return msg


@st.composite
def joint_states(draw):
    names = draw(st.lists(texts, max_size=6))
    n = len(names)
    arrays = [draw(st.one_of(st.just([]), st.lists(doubles, min_size=n, max_size=n))) for _ in range(3)]
    return draw(stamps), draw(texts), names, *arrays


def same_floats(a, b) -> bool:
    return len(a) == len(b) and all(x == y or (math.isnan(x) and math.isnan(y)) for x, y in zip(a, b))


@given(joint_states())
def test_rclpy_reads_our_joint_state_as_sent(fields):
    """Every frame length, name list and empty or full array (each alignment case)."""
    stamp_ns, frame_id, names, position, velocity, effort = fields
    data = JointStateWriter(frame_id, names).encode(stamp_ns, position, velocity, effort)
    msg = deserialize_message(data, JointState)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == split_ns(stamp_ns) and stamp_of(data) == stamp_ns
    assert (msg.header.frame_id, msg.name) == (frame_id, names)
    for got, sent in ((msg.position, position), (msg.velocity, velocity), (msg.effort, effort)):
        assert same_floats(list(got), sent)


@given(joint_states())
def test_joint_state_decodes_what_rclpy_serialised(fields):
    stamp_ns, frame_id, names, position, velocity, effort = fields
    data = decode_joint_state(serialize_message(joint_state(*fields)))
    assert (data.stamp_ns, data.frame_id, data.name) == (stamp_ns, frame_id, tuple(names))
    for got, sent in ((data.position, position), (data.velocity, velocity), (data.effort, effort)):
        assert same_floats(got.tolist(), sent)


def vars3(vector):
    return vector.x, vector.y, vector.z


@pytest.mark.parametrize('msg_type, fields', [
    (WrenchStamped, lambda m: (*vars3(m.wrench.force), *vars3(m.wrench.torque))),
    (TwistStamped, lambda m: (*vars3(m.twist.linear), *vars3(m.twist.angular))),
    (Vector3Stamped, lambda m: vars3(m.vector)),
])
@given(stamp_ns=stamps, frame_id=texts, values=st.lists(doubles, min_size=6, max_size=6))
def test_stamped_vectors_round_trip_with_rclpy(msg_type, fields, stamp_ns, frame_id, values):
    n = 3 if msg_type is Vector3Stamped else 6
    msg = deserialize_message(VectorsWriter(frame_id, n).encode(stamp_ns, values[:n]), msg_type)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id) == (*split_ns(stamp_ns), frame_id)
    assert same_floats(fields(msg), values[:n])
    data = decode_vectors(serialize_message(msg), n, msg_type.__name__)
    assert (data.stamp_ns, data.frame_id) == (stamp_ns, frame_id) and same_floats(data.values, values[:n])


def test_big_endian_cdr_is_read():
    """Plain CDR from a big-endian host: the encapsulation says so, the values follow it."""
    body = (b'\x00\x00\x00\x07' b'\x00\x00\x00\x09' b'\x00\x00\x00\x03ab\x00' b'\x00'
            + np.array([1.5, -2.0, 0.0, 4.0, 5.0, 6.25], '>f8').tobytes())
    data = decode_vectors(b'\x00\x00\x00\x00' + body, 6, 'WrenchStamped')
    assert (data.stamp_ns, data.frame_id, data.values) == (7_000_000_009, 'ab', (1.5, -2.0, 0.0, 4.0, 5.0, 6.25))


def good_joint_state() -> bytes:
    """Stamp at bytes 4-11, the frame's length at 12-15, 'gripper_link' and its NUL at 16-28."""
    return JointStateWriter('gripper_link', ['a', 'b']).encode(5, [0.1, 0.2], [], [1.0, 2.0])


@pytest.mark.parametrize('damage, why', [
    (lambda b: b[:-1], 'does not fit'),                                # truncated effort
    (lambda b: b[:20], 'does not fit'),                                # truncated frame
    (lambda b: b[:8], 'end inside a field'),                           # truncated stamp
    (lambda b: b'', 'not plain CDR'),
    (lambda b: b'\x00\x07' + b[2:], 'not plain CDR'),                  # XCDR2
    (lambda b: b[:12] + b'\xff\xff\xff\x7f' + b[16:], 'does not fit'),   # frame length beyond the buffer
    (lambda b: b[:8] + b'\x00\xca\x9a\x3b' + b[12:], 'nanosec'),        # nanosec = 1e9
    (lambda b: b[:28] + b'x' + b[29:], 'without its terminating NUL'),
    (lambda b: b[:16] + b'\xff' + b[17:], 'not UTF-8'),
])
def test_malformed_bytes_are_a_wire_error(damage, why):
    decode_joint_state(good_joint_state())       # the undamaged message decodes
    with pytest.raises(WireError, match=why):
        decode_joint_state(damage(good_joint_state()))


def test_a_wrench_too_short_for_its_values_is_a_wire_error():
    data = VectorsWriter('gripper_link', 6).encode(1, [0.0] * 6)
    with pytest.raises(WireError, match='end inside a field'):
        decode_vectors(data[:-8], 6, 'WrenchStamped')
