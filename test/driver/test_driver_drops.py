"""What the parsers throw away: the counter by cause, and the physical-range check."""
import math

import numpy as np

from gripper_driver.protocols.drops import DropCounter, implausible
from gripper_model.description import load_description

LIMITS = load_description('taislab_4f_compliant').limits


def inside():
    """Joints, current and PWM in the middle of every range."""
    low, high = LIMITS.joint_bounds()
    return (np.tile((low + high) / 2, (4, 1)), np.full(4, sum(LIMITS.current) / 2),
            np.full(4, sum(LIMITS.pwm) / 2))


def test_values_on_and_within_every_bound_are_plausible_and_a_nan_is_left_to_the_node():
    joints, current, pwm = inside()
    assert implausible(LIMITS, joints, current, pwm) == ''
    assert implausible(None, joints + 1e6) == ''                       # no limits: nothing judged
    low, high = LIMITS.joint_bounds()
    for bound in (low, high):
        edge = np.tile(bound, (4, 1))
        assert implausible(LIMITS, edge, np.full(4, LIMITS.current[0]), np.full(4, LIMITS.pwm[1])) == ''
    joints[1, 2] = math.nan
    assert implausible(LIMITS, joints, current, pwm) == ''


def test_the_first_value_beyond_a_bound_is_named_with_its_finger_joint_and_range():
    low, high = LIMITS.joint_bounds()
    for column in range(3):
        for finger in (0, 3):
            for value in (np.nextafter(low[column], -np.inf), np.nextafter(high[column], np.inf)):
                joints, current, pwm = inside()
                joints[finger, column] = value
                assert implausible(LIMITS, joints.tolist(), current, pwm) == (
                    f'finger {finger + 1} joint {column} = {value:.4g} rad outside '
                    f'[{low[column]:g}, {high[column]:g}]')
    joints, current, pwm = inside()
    joints[2, 1] = joints[3, 0] = high[0] + 10.0
    assert implausible(LIMITS, joints).startswith('finger 3 joint 1')   # the first in order


def test_current_and_pwm_beyond_their_ranges_are_named_with_their_unit():
    joints, current, pwm = inside()
    current[2] = LIMITS.current[1] + 0.01
    lo, hi = LIMITS.current
    assert implausible(LIMITS, joints, current, pwm) == f'current {current.tolist()} outside [{lo:g}, {hi:g}] A'
    joints, current, pwm = inside()
    pwm[0] = LIMITS.pwm[0] - 0.01
    lo, hi = LIMITS.pwm
    assert implausible(LIMITS, joints, current, pwm) == f'PWM {pwm.tolist()} outside [{lo:g}, {hi:g}]'
    assert implausible(LIMITS, joints, current, None) == ''              # V8 reports no actuators


def test_drops_are_counted_by_cause_the_first_of_each_reported_and_benign_ones_no_fault():
    counter, first = DropCounter(), []
    counter.on_first = lambda cause, detail: first.append((cause, detail))
    counter.drop('partial_first_line', 'start')
    counter.drop('checksum', 'bad CRC', 3)
    counter.drop('checksum', 'bad CRC again')
    assert counter.counts == {'partial_first_line': 1, 'checksum': 4}
    assert counter.total == 5 and counter.faults == 4
    assert first == [('partial_first_line', 'start'), ('checksum', 'bad CRC')]
    assert counter.last_error == 'checksum: bad CRC again' and math.isfinite(counter.last_error_time)


def test_a_counter_that_dropped_nothing_has_no_reason_older_than_any_error():
    """/diagnostics shows the newer of the link's and the parser's last errors, by time: a
    parser that dropped nothing shows an empty reason and loses to any error."""
    fresh, dropped = DropCounter(), DropCounter()
    dropped.drop('checksum', 'bad CRC')
    assert fresh.last_error == '' and fresh.total == fresh.faults == 0
    assert fresh.last_error_time == -math.inf
    newest = max((fresh.last_error_time, fresh.last_error), (dropped.last_error_time, dropped.last_error))
    assert newest[1] == 'checksum: bad CRC'
