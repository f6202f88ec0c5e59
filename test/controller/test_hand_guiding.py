"""Hand guiding in the supervisor, with exact clocks: the enabling device, the protective
stop, Servo's status and the arm's measured pose (docs/safety.md)."""
import math

import numpy as np
import pytest

from compliance_controller.arm import ANGLE_FLOOR, LAG_MARGIN, LEAK_TIME, POSITION_FLOOR, rotation_from_quaternion
from compliance_controller.law import STOP_TIME, ComplianceParams
from compliance_controller.safety import (
    ARM_MOVING,
    ARM_NOT_FOLLOWING,
    ARM_POSE_STALE,
    ARM_POSE_WRONG_FRAME,
    ARM_TRACKING_LAG,
    DEVICE_CHATTER,
    DEVICE_MAX_AGE,
    DEVICE_MIN_TOGGLE,
    DEVICE_PUBLISHERS,
    DEVICE_RELEASED,
    DEVICE_SILENT,
    DISABLED,
    INVALID_ARM_POSE,
    INVALID_SERVO_STATUS,
    LATCHED,
    PAUSED,
    PROTECTIVE_STOP,
    RUNNING,
    SERVO_HALT,
    STOP_PUBLISHERS,
    STOPPING,
    HandGuiding,
    SafetyLimits,
)
from test.controller.test_controller_safety import DT, Bench

PARAMS = ComplianceParams(variable_admittance=False)     # the Bench's constant law
GAIN, TORQUE_GAIN = PARAMS.gain[0], PARAMS.gain[2]
PUSH = 0.08 / GAIN               # [N]: the push that commands 0.08 m/s at the default gain
BASE_ROTATION = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])   # gripper x = base y


def quaternion(rotation):
    """(x, y, z, w) of a rotation matrix (its trace is > -1 here)."""
    w = math.sqrt(max(0.0, 1.0 + np.trace(rotation))) / 2.0
    return ((rotation[2, 1] - rotation[1, 2]) / (4 * w), (rotation[0, 2] - rotation[2, 0]) / (4 * w),
            (rotation[1, 0] - rotation[0, 1]) / (4 * w), w)


class Arm:
    """A velocity interface: the commanded (vx, vz, wz) through a first-order lag `lag`
    (0: at once), integrated in the turning gripper frame, its pose reported `delay` late;
    `scale` of the commanded speed; `blocked` stops it; `drift` [m/s] and `spin` [rad/s]
    move it by itself."""

    def __init__(self, lag=ARM_TRACKING_LAG, delay=0.0, scale=1.0):
        self.lag, self.delay, self.scale = lag, delay, scale
        self.position, self.yaw, self.velocity = np.array([0.4, 0.1, 0.5]), 0.0, np.zeros(3)
        self.command = np.zeros(3)
        self.blocked, self.drift, self.spin = False, np.zeros(3), 0.0
        self.history = []

    def step(self, dt, mono):
        if self.blocked:
            self.velocity = np.zeros(3)
        else:
            alpha = 1.0 if self.lag == 0 else 1.0 - math.exp(-dt / self.lag)
            self.velocity = self.velocity + (self.scale * self.command - self.velocity) * alpha
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        vx, vz, wz = self.velocity
        self.position = self.position + BASE_ROTATION @ (np.array([c * vx, s * vx, vz]) + self.drift) * dt
        self.yaw += (wz + self.spin) * dt
        self.history.append((mono, self.position.copy(), self.yaw))

    def pose(self, mono):
        """The pose measured `delay` ago."""
        _, position, yaw = ([h for h in self.history if h[0] <= mono - self.delay + 1e-12] or self.history)[-1]
        c, s = math.cos(yaw), math.sin(yaw)
        return position, quaternion(BASE_ROTATION @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]))


class Guided(Bench):
    """The Bench, with the device held and, if given, an arm that follows each command and
    reports its pose every 5 ms (the tick)."""

    def __init__(self, arm=None, guiding=None, **kw):
        super().__init__(guiding=guiding or HandGuiding(), **kw)
        self.arm, self.commands = arm, []
        self.fault_at = {}               # cause -> the monotonic time of its first event
        if arm is not None:
            arm.step(0.0, self.mono)

    def advance(self, seconds):
        steps = max(1, int(round(seconds / 0.005))) if self.arm is not None else 1
        for _ in range(steps):
            super().advance(seconds / steps)
            if self.arm is not None:
                self.arm.step(seconds / steps, self.mono)
                self.keep(self.sv.on_arm_pose(*self.arm.pose(self.mono), 'panda_link0', self.mono))

    def keep(self, command):
        for cause, _ in self.sv.events:
            self.fault_at.setdefault(cause, self.mono)
        if command is not None:
            self.commands.append(command)
            if self.arm is not None:
                self.arm.command = command.twist[[0, 2, 5]]
        return command

    def wrench(self, *a, **kw):
        return self.keep(super().wrench(*a, **kw))

    def tick(self, seconds=0.005):
        return self.keep(super().tick(seconds))

    def until(self, predicate, seconds, step=0.005):
        """Ticks until predicate() (at most `seconds`); the time it took."""
        start = self.mono
        while not predicate() and self.mono - start < seconds:
            self.tick(step)
        return self.mono - start

    def guide(self, seconds, fx=PUSH, tz=0.0):
        """A wrench every 10 ms with a tick between."""
        for _ in range(int(round(seconds / DT))):
            self.tick(0.005)
            self.tick(0.005)
            self.wrench(fx, 0.0, tz, advance=False)


def speeds(commands):
    return np.array([c.twist[0] for c in commands])


# -- the enabling device --------------------------------------------------------------------
def test_enable_is_refused_while_the_device_is_not_held_and_accepted_once_it_is():
    b = Guided()
    b.device = False
    b.stream(10, 0.0)
    b.sv.on_enabling_device(False, b'device', b.mono)
    ok, message, _ = b.sv.set_enabled(True, b.mono)
    assert not ok and message == 'refused: the enabling device is not held'
    b.device = True
    b.advance(2 * DEVICE_MIN_TOGGLE)              # pressed a moment later: a hand's pace
    b.stream(10, 0.0)
    assert b.sv.set_enabled(True, b.mono)[0]


def test_a_release_ramps_to_zero_and_a_fresh_press_follows_again_without_a_jump():
    b = Guided()
    b.running(PUSH)
    moving = b.sv.law.velocity[0]
    b.device = False
    first = b.keep(b.sv.on_enabling_device(False, b'device', b.mono))
    assert first.reason == DEVICE_RELEASED and b.sv.state == STOPPING and 0 < first.twist[0] <= moving
    ramp = [first] + [b.tick() for _ in range(int(STOP_TIME / 0.005) + 2)]
    sent = [c for c in ramp if c is not None]
    assert not np.any(sent[-1].twist) and np.all(np.diff(speeds(sent)) <= 0.0)
    assert b.sv.state == PAUSED and b.sv.faults == {} and b.sv.pauses[DEVICE_RELEASED] == 1
    assert all(c is None for c in b.stream(30, PUSH))             # released: pushing moves nothing
    b.device = True
    b.sv.on_enabling_device(True, b'device', b.mono)
    assert b.sv.state == RUNNING
    resumed = b.stream(30, PUSH)
    v = speeds(resumed)
    assert v[0] == 0.0 and v[-1] == pytest.approx(moving, rel=1e-3)   # from rest, up to the push's speed
    assert np.all(np.diff(v) <= PARAMS.max_linear_accel * DT * (1 + 1e-9))   # acceleration-limited


def test_a_press_while_the_input_is_away_waits_for_fresh_input_then_follows():
    b = Guided()
    b.running(PUSH)
    b.device = False
    b.sv.on_enabling_device(False, b'device', b.mono)
    b.until(lambda: b.sv.state == PAUSED, 0.2)
    b.until(lambda: False, 2 * b.sv.limits.max_input_age)    # the estimator is gone too
    b.device = True
    b.until(lambda: False, 0.5)                          # held, no wrench for 0.5 s: still paused
    assert b.sv.state == PAUSED and b.sv.faults == {}
    v = speeds(b.stream(30, PUSH))                       # the input is back: it follows, from rest
    assert b.sv.state == RUNNING and v[0] == 0.0 and v[-1] > 0.0


def test_a_press_during_the_ramp_follows_on_from_the_speed_the_ramp_reached():
    # At the default gains and limits a ramp is over before a hand can press again (38 ms
    # from the 0.12 m/s of the 60 N limit); at the highest the ranges allow it lasts 80 ms.
    params = ComplianceParams(gain=(0.0027, 0.0027, 0.043), lowpass_cutoff_hz=50.0, max_linear_speed=0.25,
                              max_angular_speed=1.0, max_travel=1.0)
    b = Guided(params=params, limits=SafetyLimits(force_limit=140.0, torque_limit=6.0))
    b.running(100.0)
    assert b.sv.law.velocity[0] == pytest.approx(0.25)
    b.device = False
    b.sv.on_enabling_device(False, b'device', b.mono)
    ramp = [b.tick() for _ in range(12)]                         # 60 ms of the ramp
    b.device = True
    b.sv.on_enabling_device(True, b'device', b.mono)
    assert b.sv.state == RUNNING
    reached = ramp[-1].twist[0]
    assert 0.0 < reached < 0.25
    following = speeds(b.stream(10, 100.0))
    assert following[0] == pytest.approx(reached, abs=params.max_linear_accel * DT)   # from there, no jump
    assert np.all(np.diff(np.concatenate([[reached], following])) <= params.max_linear_accel * DT * (1 + 1e-9))


def test_device_silence_pauses_after_its_age():
    b = Guided()
    b.running(PUSH)
    last = b.mono
    b.device = False                     # the device stops publishing; the wrenches go on
    stop = None
    while stop is None or stop.reason is None:
        stop = b.tick(0.005) or b.wrench(PUSH, advance=False)
    assert stop.reason == DEVICE_SILENT
    assert DEVICE_MAX_AGE < b.mono - last <= DEVICE_MAX_AGE + 0.005 + 1e-9
    b.until(lambda: b.sv.state == PAUSED, 0.2)
    assert b.sv.state == PAUSED and b.sv.pauses[DEVICE_SILENT] == 1
    b.device = True
    b.tick()
    assert b.sv.state == RUNNING and b.wrench(PUSH).twist[0] == 0.0   # from rest


def test_a_device_toggling_faster_than_a_hand_is_a_fault_and_a_hand_pace_is_not():
    b = Guided()
    b.running(PUSH)
    b.device = False
    b.sv.on_enabling_device(False, b'device', b.mono)
    b.advance(DEVICE_MIN_TOGGLE + 0.01)          # a hand's pace: a pause, then following again
    assert b.sv.on_enabling_device(True, b'device', b.mono) is None and b.sv.state == RUNNING
    b.stream(20, PUSH)
    b.sv.on_enabling_device(False, b'device', b.mono)
    b.mono += DEVICE_MIN_TOGGLE / 2              # then released again 25 ms after a press
    b.sv.on_enabling_device(True, b'device', b.mono)
    b.mono += DEVICE_MIN_TOGGLE / 2
    b.sv.on_enabling_device(False, b'device', b.mono)
    assert b.sv.faults[DEVICE_CHATTER] == 1
    b.device = True
    b.until(lambda: b.sv.state not in (STOPPING,), 0.2)
    assert b.sv.state == LATCHED and b.sv.stop_reason == DEVICE_CHATTER
    assert all(c is None for c in b.stream(20, PUSH))


def test_a_second_device_publisher_is_a_fault_never_motion():
    b = Guided()
    b.running(PUSH)
    command = b.keep(b.sv.on_enabling_device(True, b'intruder', b.mono))
    assert command.reason == DEVICE_PUBLISHERS and b.sv.state == STOPPING
    b.until(lambda: b.sv.state == LATCHED, 0.2)
    assert all(c is None for c in b.stream(20, PUSH))
    b2 = Guided()
    b2.stream(10, 0.0)
    b2.sv.set_graph(1, 1, device_publishers=2)
    ok, message, _ = b2.sv.set_enabled(True, b2.mono)
    assert not ok and '2 publishers on the enabling device topic' in message
    assert '2 publishers on the enabling device topic' in b2.sv.graph_error()    # an ERROR even disabled


def test_a_device_that_is_not_required_gates_nothing():
    b = Guided(guiding=HandGuiding(require_enabling_device=False))
    b.device = False
    b.running(PUSH)
    assert b.sv.state == RUNNING and b.wrench(PUSH).twist[0] > 0.0
    b.sv.on_enabling_device(False, b'device', b.mono)
    assert b.sv.state == RUNNING


# -- the protective stop ---------------------------------------------------------------------
def test_the_protective_stop_is_a_zero_at_once_and_latches_until_released_and_enabled():
    b = Guided()
    b.running(PUSH)
    command = b.keep(b.sv.on_protective_stop(True, b.mono))
    assert command.reason == PROTECTIVE_STOP and not np.any(command.twist) and b.sv.state == LATCHED
    assert all(c is None for c in b.stream(20, 0.0))
    ok, message, _ = b.sv.set_enabled(True, b.mono)
    assert not ok and 'protective stop is engaged' in message
    b.sv.on_protective_stop(False, b.mono)
    assert b.sv.state == LATCHED                                # released: still latched
    assert b.tick() is None
    assert b.sv.set_enabled(True, b.mono)[0]


def test_the_protective_stop_while_paused_latches_and_a_second_stop_publisher_is_a_fault():
    b = Guided()
    b.running(PUSH)
    b.device = False
    b.sv.on_enabling_device(False, b'device', b.mono)
    b.until(lambda: b.sv.state == PAUSED, 0.2)
    b.sv.on_protective_stop(True, b.mono)
    assert b.sv.state == LATCHED and b.sv.stop_reason == PROTECTIVE_STOP
    b2 = Guided()
    b2.running(PUSH)
    b2.sv.set_graph(1, 1, 1, stop_publishers=2)
    assert b2.tick().reason == STOP_PUBLISHERS


# -- Servo's status -------------------------------------------------------------------------
@pytest.mark.parametrize('code', [2, 5, 6])
def test_a_servo_halt_stops_at_once_latches_and_is_named(code):
    b = Guided()
    b.running(PUSH)
    command = b.keep(b.sv.on_servo_status(code, b.mono))
    assert command.reason == SERVO_HALT and not np.any(command.twist) and b.sv.state == LATCHED
    name = {2: 'halt for singularity', 5: 'halt for collision', 6: 'joint bound'}[code]
    assert any(cause == SERVO_HALT and name in detail for cause, detail in b.sv.events)
    assert not b.sv.set_enabled(True, b.mono)[0]                # refused while Servo halts
    b.sv.on_servo_status(0, b.mono)
    b.stream(10, 0.0)
    assert b.sv.set_enabled(True, b.mono)[0]


@pytest.mark.parametrize('code', [1, 3, 4])
def test_a_servo_decelerate_keeps_the_command_from_rising_while_it_lasts(code):
    b = Guided()
    b.running(0.02 / GAIN)                                       # 0.02 m/s
    held = b.sv.law.velocity[0]
    b.sv.on_servo_status(code, b.mono)
    rising = speeds(b.stream(30, PUSH))                          # the person pushes harder
    assert np.all(rising <= held + 1e-12) and b.sv.state == RUNNING
    falling = speeds(b.stream(30, 0.01 / GAIN))                  # and eases off: it may fall
    assert falling[-1] < held
    assert np.all(speeds(b.stream(10, PUSH)) <= falling[-1] + 1e-12)   # and not rise again
    b.sv.on_servo_status(0, b.mono)
    assert speeds(b.stream(30, PUSH))[-1] > held                 # over: it follows again


@pytest.mark.parametrize('code', [7, -2, 127])
def test_a_status_code_out_of_range_is_rejected_and_counted(code):
    b = Guided()
    b.running(PUSH)
    assert b.sv.on_servo_status(code, b.mono) is None
    assert b.sv.rejected[INVALID_SERVO_STATUS] == 1 and b.sv.state == RUNNING and b.sv.servo_code == 0


# -- the arm's measured pose ------------------------------------------------------------------
@pytest.mark.parametrize('arm', [Arm(), Arm(lag=0.0), Arm(lag=2 * ARM_TRACKING_LAG),
                                 Arm(lag=ARM_TRACKING_LAG, delay=ARM_TRACKING_LAG / 2), Arm(scale=0.97)],
                         ids=['lag', 'no lag', 'twice the lag', 'pose late', '3 % slow'])
def test_an_arm_that_follows_is_no_fault_over_a_guidance(arm):
    # Pushes at up to the speed limit and back, a twist, a release and a stop: every arm
    # whose lag is within the margin the tolerance covers follows without a fault.
    b = Guided(arm)
    b.running(0.02 / GAIN)
    for v, w, seconds in ((0.11, 0.0, 1.0), (-0.10, 0.0, 1.0), (0.0, 0.15, 1.0), (0.0, -0.15, 0.5),
                          (0.08, 0.0, 0.5), (0.0, 0.0, 1.0)):
        b.guide(seconds, v / GAIN, w / TORQUE_GAIN)
    assert b.sv.state == RUNNING and b.sv.faults == {}, b.sv.events[-3:]
    assert b.sv.arm.reference is not None and 0.0 < b.sv.arm.peak <= 1.0     # reported in /diagnostics
    assert max(abs(speeds(b.commands))) == pytest.approx(0.11, rel=1e-2)


def test_a_blocked_arm_is_stopped_within_the_time_its_missing_motion_takes_to_pass_the_tolerance():
    b = Guided(Arm())
    b.running(PUSH)
    b.guide(0.5)
    v = b.sv.law.velocity[0]
    b.arm.blocked = True
    blocked = b.mono
    b.guide(1.0)
    assert b.sv.faults[ARM_NOT_FOLLOWING] == 1 and b.sv.state in (STOPPING, LATCHED)
    assert any(c == ARM_NOT_FOLLOWING and 'does not follow' in d for c, d in b.sv.events)
    # The model's motion goes on (it is still catching up, lag v behind the command) while
    # the arm's stopped: the residual passes the tolerance after (floor + 1.5 lag v) / v
    # plus about one lag; one 10 ms sample more for the discrete steps.
    bound = (POSITION_FLOOR + LAG_MARGIN * ARM_TRACKING_LAG * v) / v + ARM_TRACKING_LAG + DT
    assert b.fault_at[ARM_NOT_FOLLOWING] - blocked <= bound


def test_an_arm_moving_on_its_own_while_commanded_still_is_stopped():
    b = Guided(Arm())
    b.running(0.0)                                       # inside the deadband: commanded still
    b.guide(0.5, 0.0)
    assert b.sv.state == RUNNING
    b.arm.drift = np.array([0.0, 0.0, 0.02])             # 2 cm/s down, by itself
    drifting = b.mono
    b.guide(1.0, 0.0)
    assert b.sv.faults[ARM_MOVING] == 1 and b.sv.state == LATCHED
    assert b.fault_at[ARM_MOVING] - drifting <= drift_found(POSITION_FLOOR, 0.02)


def drift_found(floor, rate):
    """When a leaking residual of a drift at `rate` passes `floor` (rate LEAK_TIME (1 -
    exp(-t / LEAK_TIME))), plus one 10 ms sample."""
    return -LEAK_TIME * math.log(1.0 - floor / (rate * LEAK_TIME)) + DT


def test_an_arm_a_few_per_cent_slow_over_the_whole_travel_and_a_rest_is_no_fault():
    # 3 % slow at 0.08 m/s: a residual of 2.4 mm once settled (leaked), under the 3 mm floor
    # at rest; without the leak the 9 mm it owes after 0.3 m would read as a drift.
    b = Guided(Arm(scale=0.97))
    b.running(0.0)
    b.guide(4.5)                                         # to the 0.3 m travel bound
    b.guide(1.5, 0.0)
    assert b.sv.state == RUNNING and b.sv.faults == {}, b.sv.events[-3:]
    assert np.linalg.norm(b.sv.arm.measured()[0]) > 0.95 * PARAMS.max_travel


def test_an_arm_drifting_while_the_device_is_released_is_stopped_too():
    b = Guided(Arm())
    b.running(PUSH)
    b.device = False
    b.sv.on_enabling_device(False, b'device', b.mono)
    b.until(lambda: b.sv.state == PAUSED, 0.2)
    b.guide(0.5)
    assert b.sv.state == PAUSED
    b.arm.drift = np.array([0.02, 0.0, 0.0])
    b.guide(1.0)
    assert b.sv.state == LATCHED and b.sv.stop_reason == ARM_MOVING


def test_the_arm_turning_on_its_own_is_found_on_the_angle():
    b = Guided(Arm())
    b.running(0.0)
    b.guide(0.3, 0.0)
    b.arm.spin = 0.2                                     # 0.2 rad/s about z, by itself
    turning = b.mono
    b.guide(0.5, 0.0)
    assert b.sv.faults[ARM_MOVING] == 1 and b.sv.stop_reason == ARM_MOVING
    assert b.fault_at[ARM_MOVING] - turning <= drift_found(ANGLE_FLOOR, 0.2)


def test_the_travel_bound_is_measured_on_the_arm_not_on_the_commands():
    # An arm 10 % faster than commanded (2 mm more over a 2 cm travel: within the tolerance)
    # stops at the bound where it is, not 2 mm beyond it where the commands would put it;
    # its lag is the model's, so it does not coast past either.
    params = PARAMS.with_changes(max_travel=0.02)
    b = Guided(Arm(scale=1.1), params=params)
    b.running(0.0)
    b.guide(1.5)
    assert b.sv.state == RUNNING and b.sv.faults == {}, b.sv.events[-3:]
    travelled = float(np.linalg.norm(b.sv.arm.measured()[0]))
    commanded = sum(c.twist[0] for c in b.commands if c.stamp_ns is not None) * DT
    assert commanded < params.max_travel / 1.05                 # the commands alone: short of it
    # the law's own one-sample prediction (v dt) brakes it up to 0.8 mm early
    assert params.max_travel - PUSH * PARAMS.gain[0] * DT - 2e-4 <= travelled <= params.max_travel + 2e-4


def test_with_require_arm_feedback_enable_needs_a_pose_and_a_stale_pose_stops():
    guiding = HandGuiding(require_arm_feedback=True)
    b = Guided(guiding=guiding)
    b.stream(10, 0.0)
    ok, message, _ = b.sv.set_enabled(True, b.mono)
    assert not ok and 'no fresh arm_pose' in message
    arm = Arm()
    b2 = Guided(arm, guiding=guiding)
    b2.running(PUSH)
    b2.arm = None                                        # the pose stops coming
    last = b2.mono
    while b2.sv.state == RUNNING:
        b2.tick()
        b2.wrench(PUSH, advance=False)
    assert b2.sv.stop_reason == ARM_POSE_STALE
    assert b2.mono - last <= b2.sv.limits.max_input_age + 0.005 + 1e-9


@pytest.mark.parametrize('position, q, frame, cause', [
    ((math.nan, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), 'panda_link0', INVALID_ARM_POSE),
    ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.5), 'panda_link0', INVALID_ARM_POSE),
    ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), 'world', ARM_POSE_WRONG_FRAME),
])
def test_a_bad_pose_is_rejected_and_counted(position, q, frame, cause):
    b = Guided(Arm())
    b.running(PUSH)
    before = b.sv.arm.latest
    assert b.sv.on_arm_pose(position, q, frame, b.mono) is None
    assert b.sv.rejected[cause] == 1 and b.sv.arm.latest is before and b.sv.state == RUNNING


def test_quaternion_convention():
    c, s = math.cos(0.3), math.sin(0.3)
    assert np.allclose(rotation_from_quaternion(0.0, 0.0, math.sin(0.15), math.cos(0.15)),
                       [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def test_disable_from_paused_sends_one_zero():
    b = Guided()
    b.running(PUSH)
    b.device = False
    b.sv.on_enabling_device(False, b'device', b.mono)
    b.until(lambda: b.sv.state == PAUSED, 0.2)
    ok, _, command = b.sv.set_enabled(False, b.mono)
    assert ok and not np.any(command.twist) and b.sv.state == DISABLED


def test_a_restarted_device_is_taken_once_the_old_one_has_been_silent():
    b = Guided()
    b.running(PUSH)
    b.device = False                                 # the device's node dies: a pause
    b.guide(0.3)
    assert b.sv.state == PAUSED and b.sv.faults == {}
    b.sv.on_enabling_device(True, b'restarted', b.mono)   # and comes back with a new GID
    assert b.sv.faults == {} and b.sv.state == RUNNING and b.sv.device_publisher == b'restarted'


def test_while_servo_decelerates_an_arm_slower_than_commanded_is_no_fault():
    # Servo slows the arm near a singularity (to half here): that is what the code says,
    # so the arm is not taken for a blocked one; once the code is 0 it is again.
    b = Guided(Arm())
    b.running(PUSH)
    b.guide(0.3)
    b.sv.on_servo_status(1, b.mono)
    b.arm.scale = 0.5
    b.guide(1.0)
    assert b.sv.state == RUNNING and b.sv.faults == {}, b.sv.events[-3:]
    b.sv.on_servo_status(0, b.mono)
    b.guide(1.0)
    assert b.sv.faults[ARM_NOT_FOLLOWING] == 1
