"""The safety supervisor: one state machine between the wrenches and the arm.

A person's forearm is in the gripper and the arm moves where the wrench says, so nothing
reaches the law unless it is this controller's input, fresh, finite and within the limits,
and any fault stops the arm and stays stopped until a person re-arms it; only a short
dropout of the input (stale, never wrong) may resume by itself (paused, below).

States:

    disabled --enable (input clean, inside the deadbands)--> running
    running  --fault--> stopping --ramp done--> latched     (a NaN or a limit: latched at once)
    running  --stale input--> stopping --ramp done--> paused --resume_window over--> latched
    stopping, paused (stale input) --fresh input within resume_window--> running
    running  --disable--> stopping --ramp done--> disabled
    latched  --enable (input clean, inside the deadbands)--> running
    latched  --disable--> disabled

- disabled: silent. On disable the arm gets one zero twist (after the ramp), then nothing, so
  another source may command it.
- running: one twist per accepted wrench, with the wrench's stamp.
- stopping: the last command ramps to zero with a bounded deceleration, one twist per tick
  stamped now (so the arm does not discard it as stale); at most STOP_TIME for any velocity
  the speed ranges allow. A non-finite wrench or a force or torque beyond its limit skips the
  ramp: a zero twist at once.
- latched: silent, until ~/enable true (accepted only as from disabled) or false.
- paused: silent, after a stop for stale input (`RESUMABLE`: no accepted wrench for
  max_input_age, or a wrench stamped older than it). Fresh input within resume_window of
  the stop, with the enabling device held, and the law follows again from the velocity
  it is at (the ramp's, or rest), under its acceleration limits: no ~/enable, no jump.
  Later, it latches. Any other fault meanwhile latches at once; a stale wrench meanwhile is
  rejected and counted, not a fault (the dropout is still ending).

Every wrench is judged, in every state, in this order: finite (all six components), frame,
publisher (one source only), stamp (by the ROS clock: not older than max_input_age, not
ahead by more than MAX_STAMP_LEAD, later than the last accepted one), limits (the force norm
and the torque norm of all components, whether the law uses them or not). A rejected wrench
is counted by cause; while running it is a fault. Found without a wrench: no accepted wrench
for max_input_age (monotonic receipt time), a step of the ROS clock against the monotonic
one, more than one publisher on the wrench topic or another on the twist topic, and the
loop ringing (`RingingMonitor`: the gain is halved first, a second ringing stops).

The law's time step is the monotonic time between receipts; stamps are only judged.
Pure Python: the node passes in the clocks (`ros_ns` integer nanoseconds of the node's ROS
clock, `mono` seconds of time.monotonic()).
"""
from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, replace

import numpy as np

from .law import STOP_ANGULAR_DECEL, STOP_LINEAR_DECEL, ComplianceLaw, Range

DISABLED, RUNNING, STOPPING, LATCHED = 'disabled', 'running', 'stopping', 'latched'
PAUSED = 'paused'

# Causes a wrench is rejected for (in the order they are judged); while running each stops.
NON_FINITE = 'non_finite_wrench'
WRONG_FRAME = 'wrong_frame'
SECOND_PUBLISHER = 'second_wrench_publisher'
STAMP_TOO_OLD = 'stamp_too_old'
STAMP_IN_FUTURE = 'stamp_in_future'
STAMP_NOT_ADVANCING = 'stamp_not_advancing'
FORCE_LIMIT = 'force_limit'
TORQUE_LIMIT = 'torque_limit'
REJECTIONS = (NON_FINITE, WRONG_FRAME, SECOND_PUBLISHER, STAMP_TOO_OLD, STAMP_IN_FUTURE,
              STAMP_NOT_ADVANCING, FORCE_LIMIT, TORQUE_LIMIT)
# Faults found without a wrench.
INPUT_TIMEOUT = 'input_timeout'
CLOCK_JUMP = 'clock_jump'
WRENCH_PUBLISHERS = 'multiple_wrench_publishers'
TWIST_PUBLISHERS = 'other_twist_publisher'
OSCILLATION = 'oscillation'
DISABLE = 'disable'
FAULTS = REJECTIONS + (INPUT_TIMEOUT, CLOCK_JUMP, WRENCH_PUBLISHERS, TWIST_PUBLISHERS, OSCILLATION)
# Stops without the ramp: the data is garbage, or the person is being hurt.
IMMEDIATE = (NON_FINITE, FORCE_LIMIT, TORQUE_LIMIT)
# Stops that are only about time (input late, none of it wrong): fresh input within
# resume_window resumes; every other fault latches.
RESUMABLE = (INPUT_TIMEOUT, STAMP_TOO_OLD)
RESUMED = 'resumed'                    # events (logged each time, as the stops are)
RESUME_WINDOW_OVER = 'resume_window_over'

# The stop ramp: law.STOP_TIME at most, at law.STOP_LINEAR_DECEL and STOP_ANGULAR_DECEL.
# [s] a stamp ahead of the clock by more is rejected. Under use_sim_time the clock comes in
# steps on /clock (a player publishes it at tens of Hz, the data in between), so there a
# stamp may lead it by up to max_input_age.
MAX_STAMP_LEAD = 0.005
CLOCK_JUMP_TOLERANCE = 0.02            # [s] ROS clock against monotonic, between two ticks
ENABLE_MIN_ACCEPTED = 5                # consecutive accepted wrenches before ~/enable true
RINGING_GAIN_SCALE = 0.5               # the first ringing halves the gains, the second stops

SAFETY_RANGES = {
    'max_input_age': Range(0.02, 0.5, 's', 'a wrench older than this (stamp, ROS clock) is '
                           'rejected; no accepted wrench for this long (receipt, monotonic) stops'),
    'force_limit': Range(5.0, 140.0, 'N', 'a force norm beyond this latches a stop '
                         '(ISO/TS 15066 lower arm: 160 N quasi-static)'),
    'torque_limit': Range(0.1, 6.0, 'N m', 'a torque norm beyond this latches a stop'),
    'resume_window': Range(0.0, 1.0, 's', 'after a stop for stale input, fresh input within this '
                           'resumes following (enabling device held); later it latches (0: latch at once)'),
}


@dataclass(frozen=True)
class SafetyLimits:
    max_input_age: float = 0.1
    force_limit: float = 60.0
    torque_limit: float = 2.4
    resume_window: float = 0.5

    def __post_init__(self):
        for name, rng in SAFETY_RANGES.items():
            rng.check(name, float(getattr(self, name)))

    def with_changes(self, **changes) -> SafetyLimits:
        return replace(self, **changes)


@dataclass
class Command:
    """A twist to publish. stamp_ns None: the node stamps it with its clock as read for the
    monotonic time the command was computed at (a ramp's stamps step as its speeds)."""

    twist: np.ndarray
    stamp_ns: int | None = None
    reason: str | None = None     # why it is a stop (None: the law's command)


@dataclass
class Ramp:
    start: float                  # monotonic [s]
    velocity: np.ndarray          # the law's axis velocity (vx, vz, wz) when the stop began
    duration: float
    end_state: str

    def at(self, mono: float) -> np.ndarray:
        if self.duration <= 0.0:
            return np.zeros(3)
        return self.velocity * max(0.0, 1.0 - (mono - self.start) / self.duration)

    def done(self, mono: float) -> bool:
        return mono - self.start >= self.duration

    def travel_time(self, mono: float) -> float:
        """The time at the starting velocity that covers what the ramp travelled by `mono`."""
        if self.duration <= 0.0:
            return 0.0
        t = min(max(mono - self.start, 0.0), self.duration)
        return t - t * t / (2.0 * self.duration)


def ramp_duration(velocity: np.ndarray) -> float:
    """The time to zero at the stop decelerations (linear norm, angular)."""
    return max(float(np.hypot(velocity[0], velocity[1])) / STOP_LINEAR_DECEL,
               abs(float(velocity[2])) / STOP_ANGULAR_DECEL)


class RingingMonitor:
    """The loop ringing: `reversals` successive reversals of an axis' commanded velocity, the
    velocity beyond `speed_fraction` of its limit on both sides, each one either within
    `half_period` of the one before, or within `slow_half_period` with a larger swing than
    the one before (a growing oscillation). A person guiding the arm back and forth reverses
    it about once a second or less; an unstable loop rings near w_180 (docs/stability.md):
    3 Hz for a person much stiffer than the envelope's, above 1 Hz (a half period under
    0.5 s) for loop delays up to 0.2 s, and slower for longer ones, where it grows."""

    def __init__(self, half_period: float = 0.5, slow_half_period: float = 2.0, reversals: int = 2,
                 speed_fraction: float = 0.05):
        self.half_period, self.slow_half_period = half_period, slow_half_period
        self.reversals, self.speed_fraction = reversals, speed_fraction
        self.reset()

    def reset(self):
        self.sign = np.zeros(3)
        self.last_change = np.full(3, -math.inf)
        self.count = np.zeros(3, dtype=int)
        self.swing = np.zeros(3)          # the largest |v| since the last reversal
        self.last_swing = np.zeros(3)     # that of the half cycle before

    def update(self, mono: float, velocity: np.ndarray, speed_limits: np.ndarray) -> bool:
        significant = np.abs(velocity) > self.speed_fraction * speed_limits
        for axis in np.flatnonzero(significant):
            sign = math.copysign(1.0, velocity[axis])
            if self.sign[axis] != 0.0 and sign != self.sign[axis]:
                interval = mono - self.last_change[axis]
                growing = 0.0 < self.last_swing[axis] < self.swing[axis]
                ringing = interval <= self.half_period or (interval <= self.slow_half_period and growing)
                self.count[axis] = self.count[axis] + 1 if ringing else 1
                self.last_swing[axis], self.swing[axis] = self.swing[axis], 0.0
            if sign != self.sign[axis]:
                self.sign[axis], self.last_change[axis] = sign, mono
            self.swing[axis] = max(self.swing[axis], abs(velocity[axis]))
        if np.any(self.count >= self.reversals):
            self.count[:] = 0
            return True
        return False


LOOSER_WHEN_HIGHER = ('gain', 'virtual_mass', 'max_linear_speed', 'max_angular_speed',
                      'max_linear_accel', 'max_angular_accel', 'max_input_age', 'force_limit',
                      'torque_limit', 'max_travel', 'max_travel_angle', 'resume_window')
LOOSER_WHEN_LOWER = ('deadband', 'lowpass_cutoff_hz')
LOOSER_WHEN_ON = ('enabled',)
LOOSER_EITHER_WAY = ('deadband_release',)   # a stop threshold of the hysteresis: no safe side


def loosening(old: dict, new: dict) -> list[str]:
    """Why each changed parameter in `new` loosens safety against `old` (empty: it tightens
    or keeps it). Names are the node's: per-axis ones as 'force_x.gain'."""
    reasons = []
    for name, value in new.items():
        before = old.get(name)
        if before is None or value == before:
            continue
        quantity = name.rsplit('.', 1)[-1]
        if quantity in LOOSER_WHEN_HIGHER and value > before:
            reasons.append(f'{name} {before} -> {value} raises a limit')
        elif quantity in LOOSER_WHEN_LOWER and value < before:
            what = 'adds lag' if quantity == 'lowpass_cutoff_hz' else 'narrows a deadband'
            reasons.append(f'{name} {before} -> {value} {what}')
        elif quantity in LOOSER_WHEN_ON and value and not before:
            reasons.append(f'{name} switches an axis on')
        elif quantity in LOOSER_EITHER_WAY:
            reasons.append(f'{name} {before} -> {value} moves a stop threshold')
    return reasons


def wrench_components(force, torque) -> np.ndarray:
    """The law's three components (Fx, Fz, Tz) of a full wrench."""
    return np.array([force[0], force[2], torque[2]], dtype=float)


class Supervisor:
    """Gates a ComplianceLaw; see the module docstring. `wrench_frame` is the only frame
    accepted, `sim_time` says the ROS clock is /clock (any rate; a jump is a step back or ahead
    by more than max_input_age at once)."""

    def __init__(self, law: ComplianceLaw, limits: SafetyLimits | None = None,
                 wrench_frame: str = 'gripper_link', sim_time: bool = False):
        self.law = law
        self.limits = limits or SafetyLimits()
        self.wrench_frame = wrench_frame
        self.sim_time = sim_time
        self.state = DISABLED
        self.stop_reason = ''            # the fault (or disable) of the last stop
        self.rejected = Counter()        # wrenches rejected, by cause, in every state
        self.faults = Counter()          # stops, by cause
        self.events = []                 # (cause, detail) not yet logged: the node drains it
        self.ringing = RingingMonitor()
        self.ramp: Ramp | None = None
        self.publisher = None            # the source of the accepted wrenches
        self.last_stamp: int | None = None
        self.last_receipt: float | None = None
        self.last_rejection = ''
        self.latest = np.zeros(6)        # the last accepted wrench (Fx Fy Fz Tx Ty Tz)
        self.consecutive_accepted = 0
        self.graph_faults: dict[str, str] = {}
        self._law_receipt: float | None = None   # previous receipt fed to the law
        self._clock: tuple[int, float] | None = None
        self.resume_until: float | None = None   # monotonic: a stale-input stop may resume until
        self.resumed = Counter()         # resumes after a stop for stale input, by its cause

    @property
    def enabled(self) -> bool:
        return self.state != DISABLED

    # Wrenches ---------------------------------------------------------------------------
    def on_wrench(self, force, torque, frame_id: str, stamp_ns: int, publisher,
                  ros_ns: int, mono: float) -> Command | None:
        force, torque = np.asarray(force, dtype=float), np.asarray(torque, dtype=float)
        jump = self._clock_jump(int(ros_ns), mono)   # before anything is judged by the clock
        stop = None
        if jump:
            self.faults_seen(CLOCK_JUMP, jump)
            if self.state == RUNNING:
                stop = self._stop(CLOCK_JUMP, mono)
            self._forfeit_resume(CLOCK_JUMP)
        self._expire_resume(mono)
        cause, detail = self._judge(force, torque, frame_id, int(stamp_ns), publisher, ros_ns, mono)
        if cause is not None:
            self.rejected[cause] += 1
            self.consecutive_accepted = 0
            self.last_rejection = cause
            self.events.append((cause, detail))
            if self.state == RUNNING or (self.state == STOPPING and cause in IMMEDIATE):
                return self._stop(cause, mono)
            if cause not in RESUMABLE:
                self._forfeit_resume(cause)
            return stop
        self.consecutive_accepted += 1
        silence = None if self.last_receipt is None else mono - self.last_receipt
        self.last_stamp, self.last_receipt = int(stamp_ns), mono
        self.latest = np.concatenate([force, torque])
        if self.state in (STOPPING, PAUSED) and self._may_resume(mono):
            self._resume(mono, silence)
        if self.state != RUNNING:
            return stop
        dt = 0.0 if self._law_receipt is None else min(mono - self._law_receipt, self.limits.max_input_age)
        self._law_receipt = mono
        twist = self.law.step(wrench_components(force, torque), max(dt, 0.0))
        if self.ringing.update(mono, self.law.velocity, self._speed_limits()):
            if self.law.gain_scale > RINGING_GAIN_SCALE:
                self.law.gain_scale = RINGING_GAIN_SCALE
                self.events.append(('ringing', f'the loop rings: gains lowered to '
                                    f'{RINGING_GAIN_SCALE:.0%} until the next enable'))
            else:
                return self._stop(OSCILLATION, mono)
        return Command(twist, int(stamp_ns))

    def _judge(self, force, torque, frame_id, stamp_ns, publisher, ros_ns, mono):
        if force.shape != (3,) or torque.shape != (3,) or not (
                np.all(np.isfinite(force)) and np.all(np.isfinite(torque))):
            return NON_FINITE, 'a wrench component is NaN or infinite'
        if frame_id != self.wrench_frame:
            return WRONG_FRAME, f'frame_id {frame_id!r}, expected {self.wrench_frame!r}'
        if publisher is not None and publisher != self.publisher:
            silent = self.last_receipt is None or mono - self.last_receipt > self.limits.max_input_age
            if self.publisher is not None and not (self.state in (DISABLED, LATCHED) and silent):
                return SECOND_PUBLISHER, 'a wrench from a second publisher'
            self.publisher, self.last_stamp = publisher, None    # a first or restarted source
        age = (ros_ns - stamp_ns) * 1e-9
        if age > self.limits.max_input_age:
            return STAMP_TOO_OLD, (f'stamp {age:.3f} s old by the node clock '
                                   f'(max_input_age {self.limits.max_input_age} s)')
        lead = self.limits.max_input_age if self.sim_time else MAX_STAMP_LEAD
        if -age > lead:
            return STAMP_IN_FUTURE, f'stamp {-age:.3f} s ahead of the node clock (allowed {lead} s)'
        if self.last_stamp is not None and stamp_ns <= self.last_stamp:
            step = (stamp_ns - self.last_stamp) * 1e-9
            return STAMP_NOT_ADVANCING, f'stamp {step:+.9f} s after the last accepted one'
        force_norm, torque_norm = float(np.linalg.norm(force)), float(np.linalg.norm(torque))
        if force_norm > self.limits.force_limit:
            return FORCE_LIMIT, f'force norm {force_norm:.1f} N > force_limit {self.limits.force_limit} N'
        if torque_norm > self.limits.torque_limit:
            return TORQUE_LIMIT, f'torque norm {torque_norm:.2f} N m > torque_limit {self.limits.torque_limit} N m'
        return None, ''

    # Time -------------------------------------------------------------------------------
    def on_tick(self, ros_ns: int, mono: float) -> Command | None:
        jump = self._clock_jump(int(ros_ns), mono)
        if jump:
            self.faults_seen(CLOCK_JUMP, jump)
            if self.state == RUNNING:
                return self._stop(CLOCK_JUMP, mono)
            self._forfeit_resume(CLOCK_JUMP)
        self._expire_resume(mono)
        if self.graph_faults and self.state != RUNNING:
            self._forfeit_resume(next(iter(self.graph_faults)))
        if self.state == RUNNING:
            if self.graph_faults:
                cause = next(iter(self.graph_faults))
                return self._stop(cause, mono)
            if self.last_receipt is None or mono - self.last_receipt > self.limits.max_input_age:
                self.events.append((INPUT_TIMEOUT, f'no accepted wrench for {self.limits.max_input_age} s'))
                return self._stop(INPUT_TIMEOUT, mono)
        if self.state == STOPPING:
            return self._ramp_command(mono)
        return None

    def _clock_jump(self, ros_ns: int, mono: float) -> str:
        previous, self._clock = self._clock, (ros_ns, mono)
        if previous is None:
            return ''
        ros_step, mono_step = (ros_ns - previous[0]) * 1e-9, mono - previous[1]
        if self.sim_time:
            # /clock may run at any rate, but not back, nor ahead by more than max_input_age
            # at once (more than 20 times real time between two 5 ms ticks): a seek or a loop.
            if ros_step < -CLOCK_JUMP_TOLERANCE:
                return f'the simulated clock went back {-ros_step:.3f} s'
            if ros_step - mono_step > self.limits.max_input_age:
                return f'the simulated clock jumped ahead {ros_step:.3f} s in {mono_step:.3f} s'
            return ''
        if abs(ros_step - mono_step) > CLOCK_JUMP_TOLERANCE:
            return f'the clock stepped {ros_step - mono_step:+.3f} s against the monotonic clock'
        return ''

    def faults_seen(self, cause: str, detail: str):
        self.rejected[cause] += 1
        self.events.append((cause, detail))

    # The graph --------------------------------------------------------------------------
    def set_graph(self, wrench_publishers: int, twist_publishers: int):
        """Publisher counts on the wrench topic and on the twist topic (ours included)."""
        faults = {}
        if wrench_publishers > 1:
            faults[WRENCH_PUBLISHERS] = f'{wrench_publishers} publishers on the wrench topic'
        if twist_publishers > 1:
            faults[TWIST_PUBLISHERS] = f'{twist_publishers - 1} other publisher(s) on the twist topic'
        for cause, detail in faults.items():
            if cause not in self.graph_faults:
                self.faults_seen(cause, detail)
        self.graph_faults = faults

    def graph_error(self) -> str:
        """The publisher faults that are an ERROR now (another twist source is fine while
        disabled: that is what disabled is for)."""
        faults = {c: d for c, d in self.graph_faults.items()
                  if c == WRENCH_PUBLISHERS or self.state != DISABLED}
        return '; '.join(faults.values())

    # Enable -----------------------------------------------------------------------------
    def set_enabled(self, enable: bool, mono: float) -> tuple[bool, str, Command | None]:
        """~/enable: (accepted, message, a twist to publish now or None)."""
        if enable:
            if self.state == RUNNING:
                return True, 'already enabled', None
            if self.state == STOPPING:
                return False, f'refused: still stopping ({self.stop_reason})', None
            refusal = self.enable_refusal(mono)
            if refusal:
                return False, f'refused: {refusal}', None
            cleared = f' (cleared the {self.state} {self.stop_reason} stop)' if self.state in (LATCHED, PAUSED) else ''
            self._arm()
            return True, 'enabled' + cleared, None
        if self.state == DISABLED:
            return True, 'already disabled', None
        if self.state == RUNNING:
            return True, 'disabling: stopping', self._stop(DISABLE, mono, end_state=DISABLED)
        self.resume_until = None
        if self.state == STOPPING:
            self.ramp.end_state = DISABLED
            return True, 'disabling: stopping', None
        self.state = DISABLED
        return True, 'disabled', Command(np.zeros(6), None, DISABLE)

    def enable_refusal(self, mono: float) -> str:
        """Why ~/enable true must be refused now ('' when it may arm)."""
        if self.graph_faults:
            return '; '.join(self.graph_faults.values())
        if self.last_receipt is None:
            return 'no wrench accepted yet'
        if mono - self.last_receipt > self.limits.max_input_age:
            return f'no wrench accepted for {mono - self.last_receipt:.2f} s'
        if self.consecutive_accepted < ENABLE_MIN_ACCEPTED:
            return (f'wrenches are being rejected (last: {self.last_rejection}); needs '
                    f'{ENABLE_MIN_ACCEPTED} accepted in a row')
        p = self.law.params
        for axis, value, on, band in zip(('force_x', 'force_z', 'torque_z'),
                                         wrench_components(self.latest[:3], self.latest[3:]),
                                         p.enabled, p.deadband):
            if on and abs(value) > band:
                return f'{axis} reads {value:.2f}, outside its deadband {band}: let go first'
        return ''

    def _arm(self):
        self.law.reset()
        self.law.gain_scale = 1.0
        self.ringing.reset()
        self._law_receipt = None
        self.ramp = None
        self.resume_until = None
        self.state = RUNNING

    # Stops ------------------------------------------------------------------------------
    def _stop(self, reason: str, mono: float, end_state: str = LATCHED) -> Command:
        if reason != DISABLE:
            self.faults[reason] += 1
        self.stop_reason = reason
        velocity = self.law.velocity.copy()
        if self._law_receipt is not None:       # the arm held the last command until now
            self.law.travel(velocity, max(mono - self._law_receipt, 0.0))
            self._law_receipt = mono
        if self.ramp is not None and self.ramp.end_state == DISABLED:
            end_state = DISABLED           # a fault while disabling: still disabled after
        self.resume_until = None
        if reason in RESUMABLE and end_state == LATCHED and self.limits.resume_window > 0.0:
            end_state, self.resume_until = PAUSED, mono + self.limits.resume_window
        if reason in IMMEDIATE or not np.any(velocity):
            self.law.velocity[:] = 0.0
            self.ramp = None
            self.state = end_state
            return Command(np.zeros(6), None, reason)
        self.ramp = Ramp(mono, velocity, ramp_duration(velocity), end_state)
        self.state = STOPPING
        return self._ramp_command(mono)

    def _ramp_command(self, mono: float) -> Command:
        ramp = self.ramp
        if ramp.done(mono):
            self.state, self.ramp = ramp.end_state, None
            self.law.travel(ramp.velocity, ramp.travel_time(mono))
            self.law.velocity[:] = 0.0
            return Command(np.zeros(6), None, self.stop_reason)
        return Command(self.law.twist(ramp.at(mono)), None, self.stop_reason)

    # Resuming after stale input ------------------------------------------------------------
    def enabling_device_held(self, mono: float) -> bool:
        """Whether the person holds the enabling device now: resuming needs it. No device is
        read yet, so it counts as held."""
        return True

    def _may_resume(self, mono: float) -> bool:
        return (self.resume_until is not None and mono <= self.resume_until and not self.graph_faults
                and (self.ramp is None or self.ramp.end_state == PAUSED) and self.enabling_device_held(mono))

    def _resume(self, mono: float, silence: float | None):
        """Follow again from the velocity commanded now (the ramp's, or rest): the law's
        acceleration limits take it from there. The travel bound counts the ramp's motion."""
        velocity = np.zeros(3)
        if self.ramp is not None:
            velocity = self.ramp.at(mono)
            self.law.travel(self.ramp.velocity, self.ramp.travel_time(mono))
        self.law.velocity = velocity
        self._law_receipt, self.ramp, self.resume_until = None, None, None
        self.resumed[self.stop_reason] += 1
        self.events.append((RESUMED, f'fresh input after {silence or 0.0:.3f} s without: following again '
                            f'(the {self.stop_reason} stop, {self.limits.resume_window} s window)'))
        self.state = RUNNING

    def _forfeit_resume(self, cause: str):
        """A fault that is not about time during a stale-input stop: it latches."""
        if self.resume_until is None:
            return
        self.resume_until = None
        self.faults[cause] += 1
        self.stop_reason = cause
        if self.state == PAUSED:
            self.state = LATCHED
        elif self.state == STOPPING:
            self.ramp.end_state = LATCHED

    def _expire_resume(self, mono: float):
        if self.resume_until is None or mono <= self.resume_until:
            return
        self.resume_until = None
        self.events.append((RESUME_WINDOW_OVER, f'no fresh input within resume_window '
                            f'{self.limits.resume_window} s of the {self.stop_reason} stop: latched'))
        if self.state == PAUSED:
            self.state = LATCHED
        elif self.state == STOPPING:
            self.ramp.end_state = LATCHED

    def _speed_limits(self) -> np.ndarray:
        p = self.law.params
        return np.array([p.max_linear_speed, p.max_linear_speed, p.max_angular_speed])

    def set_limits(self, limits: SafetyLimits):
        self.limits = limits
