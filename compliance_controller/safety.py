"""The safety supervisor around the compliance law: every failure ends in a zero twist.

The arm moves a person's limb, so the supervisor decides, sample by sample, whether the
law may command motion at all:

- disabled (the start state, and after ~/enable false): every wrench gives a zero twist;
- stale input: no wrench for `stale_timeout` seconds (receipt time) gives one explicit zero
  twist at once (from `on_tick`) and nothing else until a wrench arrives again;
- a non-finite wrench component gives a zero twist for that sample; the next finite one
  resumes from rest;
- |(Fx, Fz)| > force_limit or |Tz| > torque_limit (raw wrench, every component, whether
  its axis is on or off) latches a stop: zero twists until ~/enable true re-arms it.

Limits: ISO/TS 15066 allows 160 N quasi-static contact on the lower arm; the default force
limit is 60 N, well inside it, and six times the 10 N of the paper's experiments. The
standard gives no torque limit; the default 2.4 N m is the torque whose reaction, opposite
lateral forces T / D on the two finger pairs D = 0.080 m apart, adds up to the same 60 N of
lateral contact force (2 T / D = 60 N), and is well above the paper's 1 N m.

Motion always starts from rest after a stop (the law is reset) and then obeys the law's
velocity and acceleration limits. A stop itself is the one exception to the acceleration
limit: it is a zero twist at once, and the arm's controller (e.g. MoveIt Servo's halt)
decelerates within the arm's own limits.
"""
from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, replace

import numpy as np

from .law import ComplianceLaw, Range

DISABLED = 'disabled'
STALE = 'stale_input'
NON_FINITE = 'non_finite_wrench'
FORCE_LIMIT = 'force_limit'
TORQUE_LIMIT = 'torque_limit'
STOP_REASONS = (DISABLED, STALE, NON_FINITE, FORCE_LIMIT, TORQUE_LIMIT)
LATCHING = (FORCE_LIMIT, TORQUE_LIMIT)

SAFETY_RANGES = {
    'stale_timeout': Range(0.02, 0.5, 's', 'no wrench for this long stops the arm'),
    'force_limit': Range(5.0, 140.0, 'N', 'a force beyond this latches a stop until re-enabled '
                         '(ISO/TS 15066 lower arm: 160 N quasi-static)'),
    'torque_limit': Range(0.1, 6.0, 'N m', 'a torque beyond this latches a stop until re-enabled'),
}


@dataclass(frozen=True)
class SafetyLimits:
    stale_timeout: float = 0.1
    force_limit: float = 60.0
    torque_limit: float = 2.4

    def __post_init__(self):
        for name, rng in SAFETY_RANGES.items():
            rng.check(name, float(getattr(self, name)))

    def with_changes(self, **changes) -> SafetyLimits:
        return replace(self, **changes)


ZERO_TWIST = np.zeros(6)


@dataclass
class Decision:
    """What to publish for one event: the twist, and why it is zero when it is stopped."""

    twist: np.ndarray
    stop_reason: str | None = None   # None: the law's command
    new_stop: bool = False           # this event started the stop (log it)


class Supervisor:
    """Gates a ComplianceLaw. `stamp_ns` is the wrench's sample time in integer nanoseconds
    (for the law's dt: a float of epoch seconds would only resolve 0.2 us), `now` a monotonic
    receipt time in seconds (for staleness)."""

    def __init__(self, law: ComplianceLaw | None = None, limits: SafetyLimits | None = None):
        self.law = law or ComplianceLaw()
        self.limits = limits or SafetyLimits()
        self.enabled = False
        self.latched: str | None = None
        self.stale = False
        self.last_receipt: float | None = None
        self.last_stamp: float | None = None
        self.stops = Counter()         # zero twists published, by reason
        self.trips = Counter()         # stop events (transitions into a stop), by reason
        self.last_stop_reason = ''
        self.non_monotonic_stamps = 0
        self._stopped_by: str | None = DISABLED

    @property
    def state(self) -> str:
        if self.latched:
            return f'latched ({self.latched})'
        if not self.enabled:
            return DISABLED
        if self.stale:
            return STALE
        return 'running'

    def set_enabled(self, enabled: bool) -> str:
        """~/enable: true arms (and clears a latched stop), false disables."""
        was_latched = self.latched
        self.enabled = enabled
        if enabled:
            self.latched = None
            self._stopped_by = None
            self._restart()
            return f'enabled (cleared latched {was_latched} stop)' if was_latched else 'enabled'
        return 'disabled'

    def set_limits(self, limits: SafetyLimits):
        self.limits = limits

    def on_wrench(self, wrench, stamp_ns: int, now: float) -> Decision:
        """One received wrench -> the twist to publish with its stamp (always one)."""
        wrench = np.asarray(wrench, dtype=float)
        self.last_receipt = now
        if self.stale:
            self.stale = False
            self._restart()
        reason = self._check(wrench)
        if reason is not None:
            self._restart()
            return self._stop(reason)
        dt = self._dt(int(stamp_ns))
        self._stopped_by = None
        return Decision(self.law.step(wrench, dt))

    def on_tick(self, now: float) -> Decision | None:
        """Periodic check: the single zero twist when the input has just gone stale."""
        if self.stale or self.last_receipt is None:
            return None
        if now - self.last_receipt < self.limits.stale_timeout:
            return None
        self.stale = True
        self._restart()
        return self._stop(STALE)

    def _check(self, wrench: np.ndarray) -> str | None:
        if self.latched:
            return self.latched
        if not self.enabled:
            return DISABLED
        if wrench.shape != (3,) or not np.all(np.isfinite(wrench)):
            return NON_FINITE
        if math.hypot(wrench[0], wrench[1]) > self.limits.force_limit:
            self.latched = FORCE_LIMIT
            return FORCE_LIMIT
        if abs(wrench[2]) > self.limits.torque_limit:
            self.latched = TORQUE_LIMIT
            return TORQUE_LIMIT
        return None

    def _dt(self, stamp_ns: int) -> float:
        """Time since the previous accepted sample, 0 for the first after a restart; a
        stamp that does not advance counts as dt = 0 (the state holds)."""
        previous, self.last_stamp = self.last_stamp, stamp_ns
        if previous is None:
            return 0.0
        dt = (stamp_ns - previous) * 1e-9
        if dt <= 0.0:
            self.non_monotonic_stamps += 1
            self.last_stamp = previous
            return 0.0
        return min(dt, self.limits.stale_timeout)

    def _restart(self):
        self.law.reset()
        self.last_stamp = None

    def _stop(self, reason: str) -> Decision:
        new = reason != self._stopped_by
        self._stopped_by = reason
        self.stops[reason] += 1
        if new:
            self.trips[reason] += 1
        self.last_stop_reason = reason
        return Decision(ZERO_TWIST.copy(), reason, new)
