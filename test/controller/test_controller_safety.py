"""The safety supervisor offline: each stop reason, latching, re-enable, output limits."""
import numpy as np
import pytest

from compliance_controller.law import ComplianceLaw, ComplianceParams
from compliance_controller.safety import (
    DISABLED,
    FORCE_LIMIT,
    NON_FINITE,
    STALE,
    TORQUE_LIMIT,
    SafetyLimits,
    Supervisor,
)

DT = 0.01
PUSH = [5.0, 0.0, 0.6]   # inside every limit, outside every deadband


def running(limits=None):
    supervisor = Supervisor(ComplianceLaw(ComplianceParams()), limits or SafetyLimits())
    supervisor.set_enabled(True)
    return supervisor


def feed(supervisor, wrench, n, start=0.0):
    """N wrenches at 100 Hz from time `start` (stamp = receipt time) -> their decisions."""
    return [supervisor.on_wrench(wrench, ns(start + i * DT), start + i * DT) for i in range(n)]


def ns(seconds: float) -> int:
    return int(round(seconds * 1e9))


def test_starts_disabled_and_commands_nothing_until_enabled():
    supervisor = Supervisor()
    decisions = [supervisor.on_wrench(PUSH, ns(i * DT), i * DT) for i in range(50)]
    assert all(np.all(d.twist == 0.0) and d.stop_reason == DISABLED for d in decisions)
    supervisor.set_enabled(True)
    assert feed(supervisor, PUSH, 50, start=1.0)[-1].twist[0] > 0.0


def test_stale_input_gives_one_zero_twist_then_nothing_until_fresh_input():
    supervisor = running()
    feed(supervisor, PUSH, 30)
    last = 29 * DT
    timeout = supervisor.limits.stale_timeout
    assert supervisor.on_tick(last + 0.5 * timeout) is None       # not stale yet
    stop = supervisor.on_tick(last + timeout)
    assert stop is not None and np.all(stop.twist == 0.0) and stop.stop_reason == STALE and stop.new_stop
    assert all(supervisor.on_tick(last + timeout + k * DT) is None for k in range(1, 100))
    assert supervisor.trips[STALE] == 1
    # Fresh input resumes from rest: the first command is zero, then it ramps within a*dt.
    resumed = [d.twist[0] for d in feed(supervisor, PUSH, 30, start=5.0)]
    assert resumed[0] == 0.0 and resumed[-1] > 0.0
    assert np.all(np.diff(resumed) <= ComplianceParams().max_linear_accel * DT * (1 + 1e-9))


def test_no_stale_stop_before_any_input():
    assert Supervisor().on_tick(100.0) is None


def test_non_finite_wrench_gives_zero_twist_and_the_next_finite_one_starts_from_rest():
    supervisor = running()
    assert feed(supervisor, PUSH, 50)[-1].twist[0] > 0.0
    for bad in ([np.nan, 0.0, 0.0], [0.0, np.inf, 0.0], [0.0, 0.0, -np.inf]):
        decision = supervisor.on_wrench(bad, ns(1.0), 1.0)
        assert np.all(decision.twist == 0.0) and decision.stop_reason == NON_FINITE
    assert not supervisor.latched
    after = [d.twist[0] for d in feed(supervisor, PUSH, 30, start=1.01)]
    assert after[0] == 0.0 and after[-1] > 0.0
    assert np.all(np.diff(after) <= ComplianceParams().max_linear_accel * DT * (1 + 1e-9))


@pytest.mark.parametrize('wrench, reason', [
    ([60.5, 0.0, 0.0], FORCE_LIMIT),
    ([-45.0, 45.0, 0.0], FORCE_LIMIT),   # |(Fx, Fz)| = 63.6 N > 60 N, Fz's axis is off: still counts
    ([0.0, 0.0, 2.5], TORQUE_LIMIT),
])
def test_over_limit_latches_a_stop_until_re_enabled(wrench, reason):
    supervisor = running()
    feed(supervisor, PUSH, 30)
    trip = supervisor.on_wrench(wrench, ns(1.0), 1.0)
    assert np.all(trip.twist == 0.0) and trip.stop_reason == reason and trip.new_stop
    # Back to a normal wrench: still stopped (latched), for as long as nobody re-enables.
    latched = feed(supervisor, PUSH, 100, start=1.01)
    assert all(np.all(d.twist == 0.0) and d.stop_reason == reason for d in latched)
    assert supervisor.trips[reason] == 1 and supervisor.stops[reason] == 101
    assert 'cleared latched' in supervisor.set_enabled(True)
    assert feed(supervisor, PUSH, 30, start=3.0)[-1].twist[0] > 0.0


def test_limits_right_at_the_threshold_do_not_trip():
    limits = SafetyLimits()
    supervisor = running(limits)
    decision = supervisor.on_wrench([limits.force_limit, 0.0, limits.torque_limit], 0, 0.0)
    assert decision.stop_reason is None


def test_disable_gives_zero_twist_at_once():
    supervisor = running()
    assert feed(supervisor, PUSH, 50)[-1].twist[0] > 0.0
    supervisor.set_enabled(False)
    decisions = feed(supervisor, PUSH, 20, start=1.0)
    assert all(np.all(d.twist == 0.0) and d.stop_reason == DISABLED for d in decisions)
    assert decisions[0].new_stop and not any(d.new_stop for d in decisions[1:])


def test_output_never_exceeds_the_velocity_limit_nor_the_acceleration_limit():
    params = ComplianceParams()
    supervisor = Supervisor(ComplianceLaw(params), SafetyLimits())
    supervisor.set_enabled(True)
    rng = np.random.default_rng(7)
    previous, stamp = np.zeros(6), 0
    for i in range(3000):
        dt_ns = int(rng.integers(1_000_000, 50_000_000))
        dt, stamp = dt_ns * 1e-9, stamp + dt_ns
        wrench = rng.uniform(-1, 1, 3) * [42.0, 42.0, 2.3]   # |(Fx, Fz)| <= 59.4 N: inside the safety limits
        decision = supervisor.on_wrench(wrench, stamp, stamp * 1e-9)
        twist = decision.twist
        assert np.linalg.norm(twist[:3]) <= params.max_linear_speed * (1 + 1e-9)
        assert np.linalg.norm(twist[3:]) <= params.max_angular_speed * (1 + 1e-9)
        assert np.linalg.norm(twist[:3] - previous[:3]) <= params.max_linear_accel * dt * (1 + 1e-9)
        assert np.linalg.norm(twist[3:] - previous[3:]) <= params.max_angular_accel * dt * (1 + 1e-9)
        previous = twist
    assert supervisor.stops == {}


def test_stamps_that_do_not_advance_hold_the_command_and_are_counted():
    supervisor = running()
    feed(supervisor, PUSH, 20)
    before = supervisor.on_wrench(PUSH, ns(0.2), 0.2).twist
    again = supervisor.on_wrench(PUSH, ns(0.2), 0.21).twist   # same stamp: dt = 0
    back = supervisor.on_wrench(PUSH, ns(0.1), 0.22).twist    # earlier stamp: dt = 0
    assert np.array_equal(before, again) and np.array_equal(before, back)
    assert supervisor.non_monotonic_stamps == 2
