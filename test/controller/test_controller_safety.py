"""The safety supervisor offline: its states, every rejection cause, the stop ramps, enable,
publishers, clocks and the rules for run-time changes. Clocks are passed in, so every
timing here is exact."""
import math

import numpy as np
import pytest

from compliance_controller.law import STOP_ANGULAR_DECEL, STOP_LINEAR_DECEL, STOP_TIME, ComplianceLaw, ComplianceParams
from compliance_controller.safety import (
    CLOCK_JUMP,
    DISABLED,
    ENABLE_MIN_ACCEPTED,
    FORCE_LIMIT,
    INPUT_TIMEOUT,
    LATCHED,
    MAX_STAMP_LEAD,
    NON_FINITE,
    RUNNING,
    SECOND_PUBLISHER,
    STAMP_IN_FUTURE,
    STAMP_NOT_ADVANCING,
    STAMP_TOO_OLD,
    STOPPING,
    TORQUE_LIMIT,
    TWIST_PUBLISHERS,
    WRENCH_PUBLISHERS,
    WRONG_FRAME,
    SafetyLimits,
    Supervisor,
    loosening,
)

DT = 0.01
EPOCH_NS = 1_765_000_000 * 10**9
FRAME = 'gripper_link'
LIMITS = SafetyLimits()


class Bench:
    """A supervisor fed at 100 Hz; the ROS clock and the monotonic clock advance together
    unless a test steps one of them."""

    def __init__(self, params=None, sim_time=False, limits=LIMITS):
        self.sv = Supervisor(ComplianceLaw(params or ComplianceParams()), limits, FRAME, sim_time)
        self.mono = 100.0
        self.ros_ns = EPOCH_NS
        self.stamp_ns = EPOCH_NS

    def advance(self, seconds):
        self.mono += seconds
        self.ros_ns += int(round(seconds * 1e9))

    def wrench(self, fx=0.0, fz=0.0, tz=0.0, *, fy=0.0, tx=0.0, frame=FRAME, stamp_ns=None,
               publisher=b'estimator', advance=True):
        """One wrench, stamped now (unless told) and received now, then the tick after it."""
        if advance:
            self.advance(DT)
        stamp = self.ros_ns if stamp_ns is None else stamp_ns
        self.stamp_ns = stamp
        return self.sv.on_wrench((fx, fy, fz), (tx, 0.0, tz), frame, stamp, publisher, self.ros_ns, self.mono)

    def stream(self, n, *wrench, **kw):
        return [self.wrench(*wrench, **kw) for _ in range(n)]

    def tick(self, seconds=0.005):
        self.advance(seconds)
        return self.sv.on_tick(self.ros_ns, self.mono)

    def running(self, *push):
        """Enabled and moving under `push` for 0.5 s."""
        self.stream(ENABLE_MIN_ACCEPTED, 0.0)
        ok, message, _ = self.sv.set_enabled(True, self.mono)
        assert ok, message
        commands = self.stream(50, *push)
        assert all(c is not None for c in commands)
        return commands


def twist_of(command):
    return command.twist


def test_starts_disabled_and_silent():
    b = Bench()
    assert b.sv.state == DISABLED
    assert all(c is None for c in b.stream(20, 5.0))
    assert b.tick(1.0) is None


def test_enable_is_refused_without_input_under_a_push_and_after_a_rejection():
    b = Bench()
    ok, message, _ = b.sv.set_enabled(True, b.mono)
    assert not ok and 'no wrench accepted' in message
    b.stream(20, 30.0)                              # a 30 N push: outside the 1.5 N deadband
    ok, message, _ = b.sv.set_enabled(True, b.mono)
    assert not ok and 'force_x reads 30.00' in message and b.sv.state == DISABLED
    b.stream(20, 0.0, 0.0, 0.5)                     # a twist beyond the 0.1 N m deadband
    ok, message, _ = b.sv.set_enabled(True, b.mono)
    assert not ok and 'torque_z' in message
    b.stream(20, 0.0, 40.0)                         # force z is off: its deadband does not count
    b.wrench(frame='other')
    b.stream(ENABLE_MIN_ACCEPTED - 1, 0.0, 40.0)
    ok, message, _ = b.sv.set_enabled(True, b.mono)
    assert not ok and WRONG_FRAME in message
    b.wrench(0.0, 40.0)
    assert b.sv.set_enabled(True, b.mono)[0] and b.sv.state == RUNNING
    b.advance(2 * LIMITS.max_input_age)            # input went quiet: refused again
    b.sv.set_enabled(False, b.mono)
    ok, message, _ = b.sv.set_enabled(True, b.mono)
    assert not ok and 'no wrench accepted for' in message


def test_one_command_per_accepted_wrench_with_its_stamp():
    b = Bench()
    commands = b.running(5.0)
    assert [c.stamp_ns for c in commands[-3:]] == [b.ros_ns - 2 * 10**7, b.ros_ns - 10**7, b.ros_ns]
    assert twist_of(commands[-1])[0] == pytest.approx(ComplianceParams().gain[0] * 5.0, rel=1e-3)


@pytest.mark.parametrize('bad, cause', [
    ({'frame': 'some_other_frame'}, WRONG_FRAME),
    ({'stamp_ns': 'old'}, STAMP_TOO_OLD),
    ({'stamp_ns': 'future'}, STAMP_IN_FUTURE),
    ({'stamp_ns': 'repeat'}, STAMP_NOT_ADVANCING),
    ({'publisher': b'intruder'}, SECOND_PUBLISHER),
])
def test_each_rejection_stops_the_arm_with_a_ramp_and_latches(bad, cause):
    b = Bench()
    b.running(10.0)
    moving = b.sv.law.velocity[0]
    assert moving > 0.0
    stamps = {'old': b.ros_ns + DT * 1e9 - (LIMITS.max_input_age + 0.01) * 1e9,
              'future': b.ros_ns + DT * 1e9 + (MAX_STAMP_LEAD + 0.002) * 1e9,
              'repeat': b.stamp_ns}
    if 'stamp_ns' in bad:
        bad = {'stamp_ns': int(stamps[bad['stamp_ns']])}
    first = b.wrench(10.0, **bad)
    assert b.sv.rejected[cause] == 1 and b.sv.faults[cause] == 1
    assert b.sv.state == STOPPING and first.stamp_ns is None and first.reason == cause
    ramp = [first] + [b.tick() for _ in range(40)]
    speeds = [twist_of(c)[0] for c in ramp if c is not None]
    assert speeds[0] <= moving and speeds[-1] == 0.0
    assert np.all(np.diff(speeds) <= 0.0)                        # straight down, no step back up
    assert b.sv.state == LATCHED
    assert sum(1 for c in ramp if c is not None and not np.any(c.twist)) == 1   # one zero, then silence
    assert all(c is None for c in b.stream(20, 10.0))            # good input: nothing follows
    assert b.tick(1.0) is None


def test_the_stop_ramp_is_bounded_in_deceleration_and_time():
    # The highest linear speed, and the highest angular speed the gain and torque limits allow.
    params = ComplianceParams(gain=(0.0027, 0.0027, 0.043), lowpass_cutoff_hz=50.0, max_linear_speed=0.25,
                              max_angular_speed=1.0, max_travel=1.0, max_travel_angle=math.pi)
    b = Bench(params, limits=SafetyLimits(force_limit=140.0, torque_limit=6.0))
    b.running(139.0, 0.0, 5.9)
    assert b.sv.law.velocity[0] == pytest.approx(0.25) and b.sv.law.velocity[2] == pytest.approx(0.043 * 5.9)
    commands, times = [], []
    while b.sv.state != LATCHED:
        command = b.tick(0.005)
        if command is not None:
            commands.append(command)
            times.append(b.mono)
    assert commands[0].reason == INPUT_TIMEOUT
    linear = np.array([c.twist[0] for c in commands])
    angular = np.array([c.twist[5] for c in commands])
    dts = np.diff(times)
    assert np.all(-np.diff(linear) <= STOP_LINEAR_DECEL * dts * (1 + 1e-9))
    assert np.all(-np.diff(angular) <= STOP_ANGULAR_DECEL * dts * (1 + 1e-9))
    assert times[-1] - times[0] <= STOP_TIME + 0.005 + 1e-9      # at most one tick late
    assert linear[-1] == 0.0 and angular[-1] == 0.0


def test_input_timeout_starts_the_stop_after_max_input_age_of_silence():
    b = Bench()
    b.running(10.0)
    last = b.mono
    stop = None
    while stop is None:
        stop = b.tick(0.005)
    assert stop.reason == INPUT_TIMEOUT
    assert LIMITS.max_input_age < b.mono - last <= LIMITS.max_input_age + 0.005 + 1e-9


@pytest.mark.parametrize('cause, wrench', [
    (NON_FINITE, {'fx': math.nan}),
    (NON_FINITE, {'tx': math.inf}),                  # a component the law ignores
    (FORCE_LIMIT, {'fx': 10.0, 'fy': 500.0}),        # the norm of every component
    (TORQUE_LIMIT, {'tx': 3.0}),
])
def test_a_nan_or_a_limit_goes_to_zero_at_once_and_latches(cause, wrench):
    b = Bench()
    b.running(10.0)
    command = b.wrench(**wrench)
    assert command.reason == cause and not np.any(command.twist)
    assert b.sv.state == LATCHED
    assert all(b.tick() is None for _ in range(20))


@pytest.mark.parametrize('step', [+1.0, -1.0])
def test_a_clock_step_in_motion_stops_within_the_ramp_and_nothing_follows(step):
    b = Bench()
    b.running(10.0)
    b.tick(0.0)
    b.ros_ns += int(step * 1e9)                   # the system clock steps; monotonic does not
    t0 = b.mono
    commands = []
    for _ in range(30):
        # the driver's next samples, stamped by the stepped clock: judged, never followed
        commands.append(b.wrench(10.0, advance=False))
        commands.append(b.tick())
    assert b.sv.faults[CLOCK_JUMP] == 1
    zero_at = next(i for i, c in enumerate(commands) if c is not None and not np.any(c.twist))
    assert (zero_at // 2 + 1) * 0.005 <= 0.15 and b.sv.state == LATCHED
    assert all(c is None or c.stamp_ns is None for c in commands)   # no law command after the step
    assert b.mono - t0 < 1.0


def test_sim_time_at_any_rate_is_no_jump_but_going_back_is():
    b = Bench(sim_time=True)
    b.running(5.0)
    for _ in range(20):                           # /clock at 4x real time
        b.mono += 0.005
        b.ros_ns += 20_000_000
        assert b.sv.on_tick(b.ros_ns, b.mono) is None or b.sv.state == RUNNING
        b.sv.on_wrench((5.0, 0, 0), (0, 0, 0), FRAME, b.ros_ns, b'estimator', b.ros_ns, b.mono)
    assert b.sv.state == RUNNING and b.sv.faults[CLOCK_JUMP] == 0
    b.ros_ns -= 10**9                             # a bag looped back to its start
    b.tick()
    assert b.sv.faults[CLOCK_JUMP] == 1 and b.sv.state in (STOPPING, LATCHED)


def test_the_law_steps_by_receipt_time_not_by_stamps():
    # Stamps 5 ms apart (a clock running at half speed) but received 10 ms apart: the law
    # steps by 10 ms, the receipt time, exactly as a law stepped by hand.
    b = Bench()
    b.stream(ENABLE_MIN_ACCEPTED, 0.0)
    assert b.sv.set_enabled(True, b.mono)[0]
    reference = ComplianceLaw(ComplianceParams())
    stamp = b.ros_ns
    for k in range(15):
        stamp += 5_000_000
        command = b.wrench(10.0, stamp_ns=stamp)
        assert command.stamp_ns == stamp
        assert command.twist == pytest.approx(reference.step([10.0, 0.0, 0.0], 0.0 if k == 0 else DT))
    assert command.twist[0] > 0.0


def test_more_than_one_wrench_publisher_or_another_twist_publisher_stops_and_blocks_enable():
    b = Bench()
    b.running(10.0)
    b.sv.set_graph(wrench_publishers=2, twist_publishers=1)
    assert b.tick().reason == WRENCH_PUBLISHERS
    while b.sv.state == STOPPING:
        b.tick()
    assert b.sv.state == LATCHED and 'publishers on the wrench topic' in b.sv.graph_error()
    b.sv.set_enabled(False, b.mono)
    b.stream(10, 0.0)
    ok, message, _ = b.sv.set_enabled(True, b.mono)
    assert not ok and '2 publishers' in message
    b.sv.set_graph(1, 2)                          # a teleop on the twist topic: fine while disabled
    assert b.sv.graph_error() == ''
    assert not b.sv.set_enabled(True, b.mono)[0]
    b.sv.set_graph(1, 1)
    assert b.sv.set_enabled(True, b.mono)[0]
    b.sv.set_graph(1, 2)
    assert b.tick().reason == TWIST_PUBLISHERS


def test_interleaved_publishers_are_caught_at_the_first_foreign_message():
    b = Bench()
    b.running(10.0)
    command = b.wrench(10.0, publisher=b'second')
    assert command.reason == SECOND_PUBLISHER and b.sv.state == STOPPING


def test_a_restarted_estimator_is_accepted_while_disabled_after_the_old_one_went_quiet():
    b = Bench()
    b.stream(10, 0.0)
    b.wrench(0.0, publisher=b'restarted')         # right away: a second source
    assert b.sv.rejected[SECOND_PUBLISHER] == 1
    b.advance(2 * LIMITS.max_input_age)
    b.stream(10, 0.0, publisher=b'restarted')
    assert b.sv.rejected[SECOND_PUBLISHER] == 1 and b.sv.set_enabled(True, b.mono)[0]


def test_disable_ramps_to_one_zero_then_silence():
    b = Bench()
    b.running(10.0)
    ok, message, first = b.sv.set_enabled(False, b.mono)
    assert ok and b.sv.state == STOPPING and first.twist[0] > 0.0
    commands = [first] + [b.tick() for _ in range(30)]
    sent = [c for c in commands if c is not None]
    assert sum(1 for c in sent if not np.any(c.twist)) == 1 and not np.any(sent[-1].twist)
    assert b.sv.state == DISABLED
    assert all(c is None for c in b.stream(20, 10.0))
    b2 = Bench()
    b2.running(0.0)                              # at rest: the one zero at once
    ok, _, zero = b2.sv.set_enabled(False, b2.mono)
    assert ok and not np.any(zero.twist) and b2.sv.state == DISABLED


def test_enable_after_a_latch_needs_the_same_clean_input():
    b = Bench()
    b.running(10.0)
    b.wrench(70.0)
    assert b.sv.state == LATCHED
    assert not b.sv.set_enabled(True, b.mono)[0]   # the last wrench was rejected
    b.stream(10, 8.0)
    ok, message, _ = b.sv.set_enabled(True, b.mono)
    assert not ok and 'outside its deadband' in message
    b.stream(10, 0.5)
    ok, message, _ = b.sv.set_enabled(True, b.mono)
    assert ok and 'cleared the latched force_limit stop' in message


def test_loosening_rules():
    old = {'force_limit': 60.0, 'force_x.gain': 0.002, 'force_x.deadband': 1.5, 'force_z.enabled': False,
           'lowpass_cutoff_hz': 5.0, 'max_input_age': 0.1, 'max_linear_accel': 1.0, 'max_travel': 0.3,
           'deadband_release': 0.5, 'force_x.virtual_mass': 0.0}
    loose = {'force_limit': 140.0, 'force_x.gain': 0.0025, 'force_x.deadband': 1.0, 'force_z.enabled': True,
             'lowpass_cutoff_hz': 0.5, 'max_input_age': 0.2, 'max_linear_accel': 2.0, 'max_travel': 0.5,
             'deadband_release': 0.6, 'force_x.virtual_mass': 1.0}
    reasons = loosening(old, loose)
    assert len(reasons) == len(loose)
    assert any('lowpass_cutoff_hz' in r and 'lag' in r for r in reasons)
    tight = {'force_limit': 40.0, 'force_x.gain': 0.001, 'force_x.deadband': 2.0, 'force_z.enabled': False,
             'lowpass_cutoff_hz': 10.0, 'max_input_age': 0.05, 'max_linear_accel': 0.5, 'max_travel': 0.1,
             'deadband_release': 0.5, 'force_x.virtual_mass': 0.0}
    assert loosening(old, tight) == []


def test_sim_time_jumping_ahead_at_once_is_a_jump_too():
    b = Bench(sim_time=True)
    b.running(5.0)
    b.tick(0.0)
    b.ros_ns += 10**9                             # a seek: +1 s of /clock in one step
    command = b.tick()
    assert b.sv.faults[CLOCK_JUMP] == 1 and command.reason == CLOCK_JUMP
