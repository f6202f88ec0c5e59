"""The serial backend over real pseudo-terminals: the V8 emulator fed from a real recording,
the C reference device of phri_frame_v1, missing ports, pulled cables, silent devices."""
import subprocess
import sys
import threading
import time

import pytest

from gripper_driver.backend import OK, GraspCommand
from gripper_driver.link import CONNECTED, SILENT, WAITING
from gripper_driver.serial_backend import SerialBackend
from msg_conventions.joints import JointLayout
from phri_live.emulators import PtyPort, V8Emulator, v8_degrees_from_bag
from test.support.driver_oracle import device_log, frame_expected, v8_expected
from test.support.pty_devices import running_frame_device


class Recorder:
    """Collects delivered samples and log lines, thread-safe."""

    def __init__(self):
        self.samples = []
        self.lines = []
        self.lock = threading.Lock()

    def __call__(self, sample):
        with self.lock:
            self.samples.append(sample)

    # a logger with the interface the link uses
    def info(self, msg): self.lines.append(('info', msg))
    def warning(self, msg): self.lines.append(('warning', msg))
    def error(self, msg): self.lines.append(('error', msg))

    def flat(self, start=0):
        with self.lock:
            return [tuple(JointLayout(len(s.joints)).flat(s.joints)) for s in self.samples[start:]]


def wait_for(predicate, timeout=10.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.005)
    return predicate()


@pytest.fixture(scope='module')
def degrees():
    return v8_degrees_from_bag('bags/real/interZ1')[640:]


def v8_backend(port_path, recorder, **options):
    backend = SerialBackend('taislab_v8', 4, str(port_path), 0, GraspCommand(), logger=recorder,
                            reconnect_period=0.1, **options)
    backend.start(recorder)
    return backend


def test_v8_faults_pulled_cable_and_silence(tmp_path, degrees):
    path = tmp_path / 'ttyV8'
    recorder = Recorder()
    backend = v8_backend(path, recorder)      # started before the port exists
    link = backend.link                       # (stop() lets go of it)
    assert wait_for(lambda: any('not available' in m for _, m in recorder.lines), 5)
    failed_opens = set()                      # each failed open stamps last_error_time anew
    assert wait_for(lambda: failed_opens.add(backend.link.last_error_time) or len(failed_opens) >= 4, 5)
    assert sum('not available' in m for _, m in recorder.lines) == 1   # several retries, one log line
    port = PtyPort(path)
    emulator = V8Emulator(port, degrees, rate=200).start()
    try:
        assert wait_for(lambda: len(recorder.samples) >= 20)
        for fault in (b'\x00\x01garbage\xff\r\n', emulator.sent[-1][:30], b'1.0\t2.0\t\r\n',
                      b'1.0\t' * 11 + b'abc\t\r\n', b'inf\t' * 12 + b'\r\n', b'ovf\t' * 12 + b'\r\n'):
            emulator.inject(fault)
            assert wait_for(lambda n=len(recorder.samples): len(recorder.samples) >= n + 5)
        _, _, values = backend.diagnostics()
        for cause in ('garbage', 'field_count', 'non_numeric', 'non_finite'):
            assert values.get(f'dropped_{cause}', 0) >= 1, cause

        # pull the cable: noticed within 1 s, reopened when the port is back
        port.unplug()
        pulled = time.monotonic()
        assert wait_for(lambda: backend.link.state == WAITING, 1.0)
        noticed = time.monotonic() - pulled
        assert noticed <= 1.0
        assert any(level == 'error' and 'link lost' in m for level, m in recorder.lines)
        # nothing can be sent while the port is gone: a clear refusal, not an exception
        assert backend.link.write(b'0,0,0,0\n') is False
        assert backend.link.last_error == f'cannot send a command: {path} is not open (waiting_for_port)'
        before = len(recorder.samples)
        port.plug()
        back = time.monotonic()
        assert wait_for(lambda: len(recorder.samples) > before, 2.0), 'samples did not resume within 2 s'
        assert time.monotonic() - back <= 2.0

        # the same with the path re-pointed at once to a new pty (no missing-port gap)
        before = len(recorder.samples)
        port.unplug()
        port.plug()
        assert wait_for(lambda: backend.link.losses == 2 and len(recorder.samples) > before + 5, 2.0)
        assert backend.link.connects == 3                # the first open and one per loss

        # a silent device: reported, and nothing is delivered while it is silent: what
        # arrives after the silence is only lines the device sent after it
        emulator.silent = True
        assert wait_for(lambda: backend.link.state == SILENT, 2.5)
        during = len(recorder.samples)
        resumed_at = len(emulator.sent)
        emulator.silent = False
        assert wait_for(lambda: backend.link.state == CONNECTED and len(recorder.samples) > during + 5)
        after = {v8_expected(line) for line in emulator.sent[resumed_at:]}
        assert all(s in after for s in recorder.flat(during)), 'a sample was delivered while the device sent nothing'
    finally:
        backend.stop()
        wait_for(lambda: emulator.commands, 2.0)     # the emulator reads commands once a period
        emulator.stop()
        port.close()

    sent = {v8_expected(line) for line in emulator.sent}
    delivered = recorder.flat()
    assert link.samples == len(delivered)       # the count /diagnostics reports
    assert all(s in sent for s in delivered), 'a delivered sample is not a line the device sent'
    stamps = [s.stamp_ns for s in recorder.samples]
    assert all(b > a for a, b in zip(stamps, stamps[1:]))
    # each line is delivered at most once: as many samples as distinct lines sent while open
    assert len(delivered) <= len(emulator.sent)
    assert emulator.commands[-1] == b'0,0,0,0\n'      # stop() left the servos at zero PWM


def frame_backend(path, recorder, grasp=GraspCommand()):
    backend = SerialBackend('phri_frame_v1', 4, str(path), 0, grasp, logger=recorder,
                            heartbeat_timeout=0.3, reconnect_period=0.1)
    backend.start(recorder)
    return backend


def test_c_device_agrees_and_every_corruption_is_dropped(tmp_path, frame_device):
    path, log = tmp_path / 'ttyFrame', tmp_path / 'device.log'
    recorder = Recorder()
    with running_frame_device(frame_device, path, '--rate', 500, '--log', log, '--corrupt-every', 5,
                              '--garbage-every', 7, '--fault-every', 11):
        backend = frame_backend(path, recorder, GraspCommand(close_mode='current', close_current=0.35))
        try:
            assert wait_for(lambda: len(recorder.samples) >= 400, 20)
            assert backend.grip(True).startswith('sent')
            assert wait_for(lambda: any(s.current is not None and s.current[0] == pytest.approx(0.35)
                                        for s in recorder.samples[-20:]))
        finally:
            backend.stop()
            wait_for(lambda: device_log(log)[2][-1:] and device_log(log)[2][-1][0] == 0x13, 5)
    sent, bad, commands, _ = device_log(log)
    good = {}
    for fields in sent.values():
        if not fields['status'] & 0x18:       # frames flagged with a fault must be dropped too
            good[frame_expected(fields)[0]] = frame_expected(fields)
    assert bad, 'the device corrupted no frame: the test would prove nothing'
    for sample in recorder.samples:
        positions = tuple(JointLayout(4).flat(sample.joints))
        assert positions in good, 'a delivered sample is not an intact frame the device sent'
        _, current, pwm = good[positions]
        assert tuple(sample.current) == current and tuple(sample.pwm) == pwm
    types = [c[0] for c in commands]
    assert 0x14 in types                               # heartbeats arrived
    assert [c for c in commands if c[0] == 0x12][0][2:7] == [4, 350, 350, 350, 350]
    assert types[-1] == 0x13                           # stop() relaxed the servos


def test_c_device_relaxes_when_the_host_goes_silent(tmp_path, frame_device):
    path, log = tmp_path / 'ttyFrame', tmp_path / 'device.log'
    recorder = Recorder()
    with running_frame_device(frame_device, path, '--rate', 200, '--log', log):
        backend = frame_backend(path, recorder)
        assert wait_for(lambda: len(recorder.samples) >= 20)
        level, summary, values = backend.diagnostics()
        assert (level, summary) == (OK, "connected"), {k: v for k, v in values.items() if "drop" in k or "error" in k}
        # the device's decoder refuses garbage and a corrupted command, then takes a good one
        corrupted = bytearray(backend.protocol.close_pwm(0.9))
        corrupted[8] ^= 0x04
        backend.link.write(b'\xa5\x5a\x0c\x11junk' + bytes(corrupted))
        backend.grip(True)
        assert wait_for(lambda: recorder.samples[-1].pwm[0] == pytest.approx(0.28))
        closes = [c for c in device_log(log)[2] if c[0] == 0x11]
        assert [c[3:7] for c in closes] == [[2800] * 4]
        # while the host lives its heartbeats keep the device closing, however long: four
        # watchdog timeouts by the device's own clock, and it never let go
        closed_at = recorder.samples[-1].device_time
        timeout = backend.protocol.heartbeat_timeout
        assert wait_for(lambda: recorder.samples[-1].device_time >= closed_at + 4 * timeout, 5)
        assert device_log(log)[3] == 0, 'the device relaxed by its watchdog while the host was alive'
        assert recorder.samples[-1].pwm[0] == pytest.approx(0.28)
        backend.link.stop()            # the host dies: no relax, no more heartbeats
        assert wait_for(lambda: device_log(log)[3] == 1, 3.0)


def test_a_slow_device_is_not_silent_between_its_lines(tmp_path, degrees):
    # A device at 10 Hz leaves the port empty for 100 ms between lines, five read timeouts:
    # the link reports silence only after silence_timeout (1 s) without a byte.
    path = tmp_path / 'ttyV8slow'
    port = PtyPort(path)
    emulator = V8Emulator(port, degrees, rate=10).start()
    recorder = Recorder()
    backend = v8_backend(path, recorder)
    states = set()
    try:
        assert wait_for(lambda: states.add(backend.link.state) or len(recorder.samples) >= 8, 10)
    finally:
        backend.stop()
        emulator.stop()
        port.close()
    assert SILENT not in states
    assert not any('silent' in message for _, message in recorder.lines), recorder.lines


def test_a_link_left_running_does_not_keep_the_process_alive():
    # The reader is a daemon thread: a program that exits without stop() still exits.
    code = ("from gripper_driver.link import SerialLink\n"
            "from gripper_driver.protocols import make_protocol\n"
            "link = SerialLink('/nonexistent/ttyX', 500000, make_protocol('taislab_v8', 4), print,"
            " reconnect_period=0.05)\n"
            "link.start()\n"
            "print('started', flush=True)\n")
    run = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=60)
    assert run.returncode == 0 and 'started' in run.stdout, run.stderr
