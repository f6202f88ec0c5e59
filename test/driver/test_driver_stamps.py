"""Sample stamps: they advance, and a stamp the driver would have to invent (the clock went
back) is a reported fault, never a sample. The guard alone, then the serial backend over a
real pseudo-terminal with the V8 emulator and a clock that steps back."""
import threading
import time

from gripper_driver.backend import ERROR, OK
from gripper_driver.stamp_guard import StampGuard
from phri_live.emulators import PtyPort, V8Emulator, v8_degrees_from_bag
from test.driver.test_driver_link import Recorder, v8_backend, wait_for


def test_the_guard_passes_advancing_stamps_splits_a_late_estimate_and_refuses_a_clock_back():
    guard = StampGuard()
    assert guard.stamp(1000, 1200) == 1000
    assert guard.stamp(2000, 2100) == 2000
    # The estimate fell behind (a burst) but the clock moved on: between the two.
    assert guard.stamp(1900, 2600) == 2300 and guard.clamped == 1
    # The clock reads no later than the last stamp: it went back. Nothing is made up.
    assert guard.stamp(1000, 2300) is None and guard.stamp(500, 600) is None
    assert guard.clock_went_back == 2
    assert guard.stamp(2400, 2500) == 2400          # the clock past the last stamp again


class SteppedClock:
    """The wall clock, which a test can step (as NTP or an operator would)."""

    def __init__(self):
        self.offset_ns = 0
        self.lock = threading.Lock()

    def __call__(self):
        with self.lock:
            return time.time_ns() + self.offset_ns

    def step(self, seconds):
        with self.lock:
            self.offset_ns += int(seconds * 1e9)


def test_a_clock_step_back_is_reported_and_no_sample_gets_an_invented_stamp(tmp_path):
    clock = SteppedClock()
    port = PtyPort(tmp_path / 'ttyV8')
    emulator = V8Emulator(port, v8_degrees_from_bag('bags/real/interZ1')[640:], rate=100).start()
    recorder = Recorder()
    backend = v8_backend(port.path, recorder, now_ns=clock)
    try:
        assert wait_for(lambda: len(recorder.samples) >= 30)
        backend.diagnostics()                       # the report before the step
        before = len(recorder.samples)
        clock.step(-0.5)
        assert wait_for(lambda: backend.link.stamps.clock_went_back >= 20, 5.0)
        level, summary, values = backend.diagnostics()
        assert level == ERROR and 'the clock went back' in summary, summary
        assert values['dropped_clock_went_back'] >= 20
        # the clock passes the last stamp again after 0.5 s: samples resume, reported OK
        assert wait_for(lambda: len(recorder.samples) > before + 20, 5.0)
        assert wait_for(lambda: backend.diagnostics()[0] == OK, 3.0)
        stamps = [s.stamp_ns for s in recorder.samples]
        steps = [b - a for a, b in zip(stamps, stamps[1:])]
        # advancing, and never by the 1 ns an invented stamp used to take (a burst of lines read
        # together is spread by its bytes on the wire: a fraction of a millisecond and up)
        assert min(steps) > 10_000, min(steps)
    finally:
        backend.stop()
        emulator.stop()
