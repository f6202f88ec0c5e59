"""Parsers of both serial protocols and the velocity filter, offline (no port, no ROS)."""
import math
import struct

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gripper_driver.protocols import make_protocol
from gripper_driver.protocols.base import ProtocolError
from gripper_driver.protocols.framed import (
    FINGER,
    NOT_MEASURED,
    STATUS_ENCODER_FAULT,
    STATUS_SERVO_FAULT,
    RawSample,
    crc32,
    encode_sample,
)
from gripper_driver.velocity import VelocityFilter, filtered_velocity
from gripper_model.description import load_description
from msg_conventions.joints import JointLayout
from phri_live.emulators import v8_degrees_from_bag, v8_line
from test.support.driver_oracle import EDITS, mutate, v8_expected

BAG = 'bags/real/interY1'


@pytest.fixture(scope='module')
def bag_lines():
    degrees = v8_degrees_from_bag(BAG)
    return [v8_line(row) for row in degrees[600:1600]]   # spans the zeros and the grasp


def flat(decoded):
    return tuple(JointLayout(len(decoded.joints)).flat(decoded.joints))


def feed_in_chunks(parser, data: bytes, sizes):
    out, pos = [], 0
    for size in sizes:
        out += parser.feed(data[pos:pos + size])
        pos += size
    return out + parser.feed(data[pos:])


# -- taislab_v8 ------------------------------------------------------------------------------

def test_v8_real_recording_round_trip_in_any_chunking(bag_lines):
    stream = b''.join(bag_lines)
    rng = np.random.default_rng(3)
    parser = make_protocol('taislab_v8', 4).parser()
    decoded = feed_in_chunks(parser, stream, rng.integers(1, 200, size=len(stream) // 50))
    # the first line after a start is discarded (it may be partial); all others arrive
    assert [flat(d) for d in decoded] == [v8_expected(line) for line in bag_lines[1:]]
    assert parser.dropped == {'partial_first_line': 1}
    assert all(d.current is None and d.pwm is None for d in decoded)
    # device time counts the firmware's 10 ms ticks, one per line terminator
    assert [d.device_time for d in decoded[:3]] == pytest.approx([0.02, 0.03, 0.04])


def test_v8_after_a_reset_only_the_line_in_progress_is_lost(bag_lines):
    """A reconnect resets the parser: what arrives up to the first line end may be the tail
    of a line (or a whole one: the parser cannot tell), and only that is discarded; every
    line after it is delivered, its device time counted from the reconnect."""
    parser = make_protocol('taislab_v8', 4).parser()
    parser.feed(b''.join(bag_lines[:10]) + bag_lines[10][:17])        # a line left half read
    line = bag_lines[10]
    for cut in (0, 1, line.index(b'\t') + 1, len(line) - 2, len(line) - 1):
        parser.reset()
        tail = line[cut:] + b''.join(bag_lines[11:20])
        decoded = feed_in_chunks(parser, tail, [3] * (len(tail) // 3))
        assert [flat(d) for d in decoded] == [v8_expected(lines) for lines in bag_lines[11:20]], cut
        assert [d.device_time for d in decoded[:2]] == pytest.approx([0.02, 0.03])
    # counted once per start that discarded bytes (a bare LF after the reconnect loses nothing)
    assert parser.dropped == {'partial_first_line': 1 + 4}


GOOD = v8_line([1.25] * 12)
V8_FAULTS = {
    'garbage': b'\x00\xff\x13' + GOOD,
    'bad_terminator': GOOD[:-2] + b'\n',             # LF without CR
    'field_count': v8_line([1.0] * 11),
    'non_numeric': GOOD.replace(b'1.25', b'1,25', 1),
    'non_finite': v8_line([1.0] * 11).replace(b'\r\n', b'nan\t\r\n'),
    'out_of_range': v8_line([1.0] * 11 + [1234.5]),
    'overlong_line': b'1.00\t' * 80 + b'\r\n',
}


@pytest.mark.parametrize('cause', sorted(V8_FAULTS))
def test_v8_fault_is_dropped_and_counted_and_neighbours_survive(cause):
    before, after = v8_line([10.0] * 12), v8_line([-20.5] * 12)
    parser = make_protocol('taislab_v8', 4).parser()
    parser.feed(b'\r\n')                                      # past the start-up line
    decoded = parser.feed(before + V8_FAULTS[cause] + after)
    assert [flat(d) for d in decoded] == [v8_expected(before), v8_expected(after)]
    assert parser.dropped.get(cause) == 1
    # the reason names the cause and shows the line (diagnostics' last_error)
    reason = parser.drops.last_error
    assert reason.startswith(f'{cause}: ')
    shown = repr(V8_FAULTS[cause][:24])[:-1]
    assert shown in reason or (cause == 'overlong_line' and 'bytes' in reason), reason


def test_v8_truncated_line_merged_with_the_next_is_dropped(bag_lines):
    """A line cut mid-way runs into the next one. V8 has no checksum: a cut inside the first
    number leaves a well-formed line no receiver can reject, so cuts are made after the first
    tab; every such merge must be dropped (what phri_frame_v1's CRC exists for)."""
    parser = make_protocol('taislab_v8', 4).parser()
    parser.feed(b'\r\n')
    line, following = bag_lines[700], bag_lines[701]
    cuts = range(line.index(b'\t') + 1, len(line) - 1)
    for cut in cuts:
        assert parser.feed(line[:cut] + following) == [], line[:cut]
    assert parser.drops.total - parser.dropped['partial_first_line'] == len(cuts)


def test_v8_commands():
    v8 = make_protocol('taislab_v8', 4)
    assert v8.close_pwm(0.28) == b'248,248,248,248\n'       # 0.28 x 885 = 247.8
    assert v8.open(0.15) == b'-133,-133,-133,-133\n'
    assert v8.relax() == b'0,0,0,0\n'
    with pytest.raises(ProtocolError, match='^taislab_v8 commands goal PWM only; use close_mode pwm$'):
        v8.close_current(0.2)


def test_v8_a_line_beyond_printable_ascii_is_garbage():
    """DEL (0x7f) is no printable character: the line is garbage, not a bad number."""
    parser = make_protocol('taislab_v8', 4).parser()
    parser.feed(b'\r\n')
    good = v8_line([1.0] * 12)
    assert parser.feed(good.replace(b'1.00', b'1.0\x7f', 1) + good) != []
    assert parser.dropped == {'partial_first_line': 1, 'garbage': 1}


def test_v8_the_first_line_after_a_start_is_dropped_with_the_reason():
    parser = make_protocol('taislab_v8', 4).parser()
    first = []
    parser.drops.on_first = lambda cause, detail: first.append((cause, detail))
    assert parser.feed(b'.25\t1.00\t\r\n') == []
    assert first == [('partial_first_line', 'first line after (re)start discarded')]


def test_v8_an_overlong_line_over_several_reads_is_one_drop_and_its_tail_no_other():
    parser = make_protocol('taislab_v8', 4).parser()
    parser.feed(b'\r\n')
    good = v8_line([1.0] * 12)
    for _ in range(3):                              # 3 reads of 300 bytes with no line end
        assert parser.feed(b'1.00\t' * 60) == []
    decoded = parser.feed(b'1.00\t\r\n' + good)     # the tail of that line, then a good one
    assert [flat(d) for d in decoded] == [v8_expected(good)]
    assert parser.dropped == {'partial_first_line': 1, 'overlong_line': 1}


# -- phri_frame_v1 ---------------------------------------------------------------------------

def raw_sample(seq, n=4, status=2, seed=0):
    rng = np.random.default_rng(seed + seq)
    fingers = np.zeros(n, dtype=FINGER)
    for name in FINGER.names:
        info = np.iinfo(FINGER[name])
        fingers[name] = rng.integers(info.min + 1, info.max, size=n)
    return RawSample(seq, status, 7, 1000 * seq, fingers)


def expected_frame(raw):
    f = raw.fingers
    joints = np.stack([f['servo_position'], f['proximal'], f['distal']], axis=-1) * 1e-6
    return tuple(joints.reshape(-1)), tuple(f['current'] * 1e-3), tuple(f['pwm'] * 1e-4)


def frame_tuple(d):
    return flat(d), tuple(d.current), tuple(d.pwm)


def test_crc_is_crc32_iso_hdlc():
    assert crc32(b'123456789') == 0xCBF43926     # the catalogue check value of CRC-32/ISO-HDLC


def test_frames_round_trip_and_wrap_device_time():
    raws = [raw_sample(s) for s in range(5)]
    parser = make_protocol('phri_frame_v1', 4).parser()
    decoded = feed_in_chunks(parser, b''.join(map(encode_sample, raws)), [1, 2, 3, 50, 7])
    assert [frame_tuple(d) for d in decoded] == [expected_frame(r) for r in raws]
    assert parser.dropped == {}
    wrap = [RawSample(5 + i, 2, 0, (2 ** 32 - 1500 + 1000 * i) % 2 ** 32, raws[0].fingers) for i in range(3)]
    times = [d.device_time for d in parser.feed(b''.join(map(encode_sample, wrap)))]
    assert np.diff(times) == pytest.approx([1e-3, 1e-3])   # continuous across the u32 wrap


def test_every_single_bit_flip_is_caught():
    """A CRC detects every single-bit error; the stream resynchronises on the next frame."""
    good, victim = raw_sample(1), encode_sample(raw_sample(0))
    parser = make_protocol('phri_frame_v1', 4).parser()
    for bit in range(len(victim) * 8):
        parser.reset()
        mutated = bytearray(victim)
        mutated[bit // 8] ^= 1 << (bit % 8)
        decoded = parser.feed(bytes(mutated) + encode_sample(good))
        assert [frame_tuple(d) for d in decoded] == [expected_frame(good)], bit


def test_truncated_frames_garbage_faults_and_duplicates_are_dropped():
    parser = make_protocol('phri_frame_v1', 4).parser()
    frames = [encode_sample(raw_sample(s)) for s in range(6)]
    fault = encode_sample(raw_sample(6, status=STATUS_ENCODER_FAULT))
    stream = (frames[0] + frames[1][:40] + frames[2] + b'\xa5\x5a\x10garbage' + frames[3]
              + frames[3] + fault + encode_sample(raw_sample(7, n=2)) + frames[5])
    decoded = parser.feed(stream)
    assert [frame_tuple(d) for d in decoded] == [expected_frame(raw_sample(s)) for s in (0, 2, 3, 5)]
    for cause in ('checksum', 'duplicate', 'device_fault', 'bad_length', 'sequence_gap'):
        assert parser.dropped.get(cause, 0) >= 1, cause


def test_unmeasured_joint_is_nan():
    raw = raw_sample(0, n=2)
    raw.fingers['proximal'] = NOT_MEASURED
    (decoded,) = make_protocol('phri_frame_v1', 2).parser().feed(encode_sample(raw))
    assert np.isnan(decoded.joints[:, 1]).all() and np.isfinite(decoded.joints[:, [0, 2]]).all()


def test_commands_are_frames_with_checksums():
    proto = make_protocol('phri_frame_v1', 4)
    frame = proto.close_pwm(0.28)
    length = frame[2]
    assert frame[:2] == b'\xa5\x5a' and len(frame) == length + 7 and frame[3] == 0x11
    assert struct.unpack('<I', frame[-4:])[0] == crc32(frame[2:-4])
    assert struct.unpack('<B4h', frame[6:-4]) == (4, 2800, 2800, 2800, 2800)


# -- fuzz: random and mutated bytes ----------------------------------------------------------

FUZZ = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def assert_valid(decoded, n_fingers):
    """Shapes right, angles finite (NaN only where phri_frame_v1 says 'not measured'),
    actuator values finite and in their wire ranges."""
    for d in decoded:
        assert d.joints.shape == (n_fingers, 3)
        finite = d.joints[np.isfinite(d.joints)]
        assert not np.isinf(d.joints).any() and (np.abs(finite) <= 2 ** 31 * 1e-6).all()
        if d.current is None:                       # taislab_v8: angles only, never NaN
            assert d.pwm is None and np.isfinite(d.joints).all()
        else:
            assert d.current.shape == d.pwm.shape == (n_fingers,)
            assert (np.abs(d.current) <= 32.768).all() and (np.abs(d.pwm) <= 3.2768).all()


@FUZZ
@given(st.lists(st.binary(max_size=300), max_size=8))
def test_fuzz_random_bytes_never_raise_nor_yield_invalid(chunks):
    for name in ('taislab_v8', 'phri_frame_v1'):
        parser = make_protocol(name, 4).parser()
        for chunk in chunks:
            decoded = parser.feed(chunk)
            assert_valid(decoded, 4)
            if name == 'taislab_v8':
                assert all((np.abs(d.joints) <= math.radians(360)).all() for d in decoded)




@FUZZ
@given(EDITS, st.integers(1, 97))
def test_fuzz_mutated_frames_yield_only_frames_that_were_sent(edits, chunk):
    raws = [raw_sample(s) for s in range(6)]
    sent = {expected_frame(r) for r in raws}
    stream = mutate(b''.join(map(encode_sample, raws)), edits)
    parser = make_protocol('phri_frame_v1', 4).parser()
    decoded = feed_in_chunks(parser, stream, [chunk] * (len(stream) // chunk))
    assert_valid(decoded, 4)
    assert all(frame_tuple(d) in sent for d in decoded)


@FUZZ
@given(EDITS, st.integers(1, 97))
def test_fuzz_mutated_v8_lines_yield_only_well_formed_lines(edits, chunk):
    """Without a checksum a mutation can make another well-formed line (a digit changed);
    what must hold is that every sample is a well-formed line of the mutated stream."""
    lines = [v8_line(np.arange(12) * 7.25 - 30 + k) for k in range(6)]
    stream = mutate(b''.join(lines), edits)
    well_formed = set()
    for piece in stream.split(b'\n')[1:-1]:        # the first line is discarded at start
        try:
            well_formed.add(v8_expected(piece + b'\n'))
        except (AssertionError, ValueError, UnicodeDecodeError):
            pass
    parser = make_protocol('taislab_v8', 4).parser()
    decoded = feed_in_chunks(parser, stream, [chunk] * (len(stream) // chunk))
    assert_valid(decoded, 4)
    assert all(flat(d) in well_formed for d in decoded)


# -- velocity filter -------------------------------------------------------------------------

def test_velocity_online_equals_offline_bit_for_bit():
    rng = np.random.default_rng(1)
    t = np.cumsum(rng.uniform(0.008, 0.012, 400))
    t[200:] += 0.5                                    # a link outage: a new segment
    x = np.round(rng.normal(size=(400, 4, 3)).cumsum(axis=0) / 0.0015) * 0.0015   # quantised
    online = VelocityFilter(3, 0.1)
    rows = [online.update(ti, xi) for ti, xi in zip(t, x)]
    offline = filtered_velocity(t, x, 3, 0.1)
    for k, row in enumerate(rows):
        if row is None:
            assert np.isnan(offline[k]).all()
        else:
            assert np.array_equal(row, offline[k]), k
    assert rows[0] is None and rows[200] is None and rows[201] is not None


def test_velocity_is_the_mean_of_three_differences():
    """A ramp sampled by a quantised encoder: one-step differences jump between the
    neighbouring counts; the mean of three is the slope to within one count / (3 dt)."""
    count, dt, slope = math.radians(0.088), 0.01, 0.05    # 12-bit servo, 100 Hz, rad/s
    t = np.arange(300) * dt
    x = np.round(slope * t / count) * count
    v = filtered_velocity(t, x)[3:]
    raw = np.diff(x) / dt
    assert np.abs(v - slope).max() <= count / (3 * dt) + 1e-12
    assert np.std(v) < np.std(raw) / 2


def test_a_frame_ending_in_the_sync_byte_at_a_read_boundary_is_not_garbage():
    """Found by the link test: a frame whose last CRC byte is 0xA5, ending exactly where a
    read ends, must not leave that byte behind to be counted as garbage."""
    seq = next(s for s in range(5000) if encode_sample(raw_sample(s))[-1] == 0xA5)
    frames = [encode_sample(raw_sample(s)) for s in (seq, seq + 1)]
    parser = make_protocol('phri_frame_v1', 4).parser()
    assert len(parser.feed(frames[0])) == 1 and len(parser.feed(frames[1])) == 1
    assert parser.dropped == {}


@FUZZ
@given(st.lists(st.integers(1, 200), max_size=40), st.integers(0, 10 ** 6))
def test_fuzz_clean_streams_in_any_chunking_lose_and_drop_nothing(sizes, seed):
    raws = [raw_sample(s, seed=seed) for s in range(8)]
    parser = make_protocol('phri_frame_v1', 4).parser()
    decoded = feed_in_chunks(parser, b''.join(map(encode_sample, raws)), sizes)
    assert [frame_tuple(d) for d in decoded] == [expected_frame(r) for r in raws]
    assert parser.dropped == {}
    lines = [v8_line(np.arange(12) * 3.5 - 20 + k + seed % 100) for k in range(8)]
    v8 = make_protocol('taislab_v8', 4).parser()
    decoded = feed_in_chunks(v8, b''.join(lines), sizes)
    assert [flat(d) for d in decoded] == [v8_expected(line) for line in lines[1:]]
    assert v8.dropped == {'partial_first_line': 1}


# -- phri_frame_v1: what each drop counts and says ------------------------------------------
def test_bytes_before_the_first_frame_are_its_partial_tail_then_garbage_is_garbage():
    parser = make_protocol('phri_frame_v1', 4).parser()
    frames = [encode_sample(raw_sample(s)) for s in range(3)]
    assert len(parser.feed(frames[0][-10:] + frames[1])) == 1           # a port opened mid-frame
    assert parser.dropped == {'partial_first_frame': 1}
    assert parser.drops.last_error == ('partial_first_frame: garbage before the first frame after '
                                       '(re)start: 10 bytes outside any frame')
    assert len(parser.feed(b'noise' + frames[2])) == 1
    assert parser.dropped == {'partial_first_frame': 1, 'garbage': 1}
    parser.reset()                                                     # a reopen: a tail again
    parser.feed(frames[0][-3:] + encode_sample(raw_sample(9)))
    assert parser.dropped == {'partial_first_frame': 2, 'garbage': 1}


def test_a_sequence_gap_counts_every_frame_missing():
    parser = make_protocol('phri_frame_v1', 4).parser()
    parser.feed(encode_sample(raw_sample(0)) + encode_sample(raw_sample(4)))
    assert parser.dropped == {'sequence_gap': 3}
    assert parser.drops.last_error == 'sequence_gap: 3 frames missing before SEQ 4'


def test_a_device_fault_and_an_impossible_value_are_dropped_with_what_they_are():
    four = load_description('taislab_4f_compliant')
    parser = make_protocol('phri_frame_v1', 4, limits=four.limits).parser()
    parser.feed(encode_sample(raw_sample(0, status=2 | STATUS_SERVO_FAULT)))
    assert parser.dropped == {'device_fault': 1}
    assert parser.drops.last_error == 'device_fault: device status 0x0a: close_pwm, servo fault'
    raw = raw_sample(1)
    raw.fingers[['servo_position', 'proximal', 'distal']] = (0, 0, 0)
    raw.fingers['current'], raw.fingers['pwm'] = 0, 0
    raw.fingers['distal'][2] = 2 ** 31 - 1                           # 2147 rad: no angle
    assert parser.feed(encode_sample(raw)) == []
    assert parser.dropped == {'device_fault': 1, 'out_of_range': 1}
    assert parser.drops.last_error.startswith('out_of_range: finger 3 joint 2 = 2147 rad outside')


def test_commands_at_zero_are_valid_and_beyond_the_range_a_clear_error():
    proto = make_protocol('phri_frame_v1', 4)
    assert struct.unpack('<B4h', proto.close_pwm(0.0)[6:-4]) == (4, 0, 0, 0, 0)
    assert struct.unpack('<B4h', proto.open(0.0)[6:-4]) == (4, 0, 0, 0, 0)
    assert struct.unpack('<B4h', proto.close_current(0.0)[6:-4]) == (4, 0, 0, 0, 0)
    with pytest.raises(ProtocolError, match=r'^opening duty ratio must be in \[0, 1\], got 1.5$'):
        proto.open(1.5)
    with pytest.raises(ProtocolError, match=r'^closing duty ratio must be in \[0, 1\], got 1.2$'):
        proto.close_pwm(1.2)
    with pytest.raises(ProtocolError, match='opening duty ratio must be finite, >= 0'):
        proto.open(-0.1)
    # the longest sample on the wire, which sets the least baud, is one SAMPLE frame
    assert proto.sample_bytes == len(encode_sample(raw_sample(0)))
