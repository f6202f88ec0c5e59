"""The driver against impossible values and its own failures: CRC-valid or well-formed
samples beyond the gripper's physical limits are dropped and counted, corrupt input is
logged once per cause, a baud rate no port or protocol can use is refused at start, and a
reader that fails is reported and restarted, never silently dead."""
import logging
import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray

from gripper_driver.backend import BackendError, GraspCommand
from gripper_driver.link import CONNECTED, FAILED, SerialLink
from gripper_driver.protocols import make_protocol
from gripper_driver.serial_backend import SerialBackend
from gripper_model.description import load_description
from msg_conventions import names
from phri_live.emulators import PtyPort, V8Emulator, v8_degrees_from_bag, v8_line
from test.support import hostile
from test.support.paths import REAL_BAGS
from test.support.rosutil import NodeProcess, TestNode

FOUR = load_description('taislab_4f_compliant')
INT32_MAX, INT16_MIN = 2 ** 31 - 1, -2 ** 15


frame = hostile.framed_sample


@pytest.mark.parametrize('field, value', [('servo_position', INT32_MAX), ('distal', -INT32_MAX),
                                          ('proximal', 2_700_000), ('current', INT16_MIN), ('pwm', 20_000)])
def test_a_crc_valid_frame_beyond_the_limits_is_dropped(field, value):
    parser = make_protocol('phri_frame_v1', 4, limits=FOUR.limits).parser()
    decoded = parser.feed(frame(1) + frame(2, **{field: value}) + frame(3))
    assert len(decoded) == 2 and parser.dropped == {'out_of_range': 1}
    unbounded = make_protocol('phri_frame_v1', 4).parser()          # what it did before
    assert len(unbounded.feed(frame(1) + frame(2, **{field: value}) + frame(3))) == 3


def test_a_well_formed_v8_line_beyond_the_limits_is_dropped():
    parser = make_protocol('taislab_v8', 4, limits=FOUR.limits).parser()
    good = v8_line([60.0] * 12)
    bad = v8_line([60.0] * 11 + [150.0])              # θa of finger 4: 2.6 rad, past its 1.6
    assert len(parser.feed(good + good + bad + good)) == 2       # (the first line is partial)
    assert parser.dropped == {'partial_first_line': 1, 'out_of_range': 1}


@pytest.mark.parametrize('protocol, baud, needle', [
    ('taislab_v8', 1, 'needs at least 98000 baud'),
    ('phri_frame_v1', 115200, 'needs at least 490000 baud'),
    ('taislab_v8', 9_999_999_999, 'at most 12000000'),
])
def test_a_baud_rate_that_cannot_carry_the_samples_is_refused_at_start(protocol, baud, needle):
    with pytest.raises(BackendError, match=needle):
        SerialBackend(protocol, 4, '/dev/null', baud, GraspCommand())


class FailingOnce:
    """A protocol whose parser raises once, the first time it is fed: a bug in the reader."""

    def __init__(self):
        self.protocol = make_protocol('taislab_v8', 4, limits=FOUR.limits)
        self.failed = False

    def __getattr__(self, name):
        return getattr(self.protocol, name)

    def parser(self):
        parser, outer = self.protocol.parser(), self

        def feed(data):
            if not outer.failed:
                outer.failed = True
                raise RuntimeError('parser bug')
            return type(parser).feed(parser, data)
        parser.feed = feed
        return parser


def test_a_failing_reader_is_reported_and_restarted(tmp_path, caplog):
    port = PtyPort(tmp_path / 'tty')
    samples, states = [], set()
    link = SerialLink(str(port.path), 500000, FailingOnce(), samples.append, reconnect_period=0.05,
                      logger=logging.getLogger('test_link'))
    degrees = v8_degrees_from_bag(REAL_BAGS / 'interT1')[700:]
    emulator = V8Emulator(port, degrees, rate=200).start()
    with caplog.at_level(logging.INFO, logger='test_link'):
        link.start()
        deadline = time.monotonic() + 10
        while len(samples) < 20 and time.monotonic() < deadline:
            states.add(link.state)
            time.sleep(0.001)
        link.stop()
    emulator.stop()
    port.close()
    assert FAILED in states and link.reader_failures == 1 and len(samples) >= 20
    assert link.last_error == 'serial reader failed: RuntimeError: parser bug'
    errors = [r for r in caplog.records if 'serial reader failed' in r.getMessage()]
    assert len(errors) == 1 and errors[0].levelno == logging.ERROR
    assert link.state != CONNECTED      # stopped


def test_the_driver_logs_corrupt_input_once_per_cause_and_counts_all(tmp_path):
    path = tmp_path / 'ttyV8'
    port = PtyPort(path)
    emulator = V8Emulator(port, v8_degrees_from_bag(REAL_BAGS / 'interT1')[700:], rate=100).start()
    batches, per_batch = 25, 20            # 500 of each cause; a batch (2.3 kB) fits the pty's buffer
    counts = {}

    def on_diagnostics(msg):
        for status in msg.status:
            if 'gripper_driver' in status.name:
                counts.update({kv.key: int(kv.value) for kv in status.values if kv.key.startswith('dropped_')})

    def counted(n):
        return lambda: all(counts.get(f'dropped_{cause}', 0) >= n for cause in ('garbage', 'field_count',
                                                                                'out_of_range'))
    try:
        with TestNode('bad_input_probe') as probe, NodeProcess(
                'gripper_driver.node', {'protocol': 'taislab_v8', 'port': str(path),
                                        'diagnostics_period': 0.1}) as driver:
            probe.node.create_subscription(DiagnosticArray, names.DIAGNOSTICS, on_diagnostics, 10)
            assert driver.wait_for_output('opened'), driver.text()
            for batch in range(1, batches + 1):
                for _ in range(per_batch):
                    emulator.inject(b'\xff\xfejunk\r\n')
                    emulator.inject(b'1.0\t' * 13 + b'\r\n')
                    emulator.inject(v8_line([60.0] * 11 + [150.0]))
                # the driver's own report says when a batch has arrived (and the buffer is free)
                assert probe.wait_until(counted(batch * per_batch), 30), (batch, counts)
            assert driver.stop() == 0
        text = driver.text()
        for cause in ('garbage', 'field_count', 'out_of_range'):
            assert text.count(f'dropping input ({cause})') == 1, text
        assert 'Traceback' not in text
    finally:
        emulator.stop()
        port.close()
