"""The Servo-like twist interface on the simulated Panda: singularities, joint bounds, the
Panda's velocity and acceleration limits, the command timeout, bad commands."""
import numpy as np
import pytest

from arm_sim.arm import ArmSim
from arm_sim.model import DDQ_MAX, DQ_MAX, Q_MAX, READY
from arm_sim.servo import (
    DECELERATE_FOR_APPROACHING_SINGULARITY,
    HALT_FOR_SINGULARITY,
    JOINT_BOUND,
    NO_WARNING,
    ServoParams,
    condition,
)
from gripper_model.description import load_description

MOUNT = load_description('taislab_4f_compliant').mount
PERIOD = 0.01


def arm(**kw) -> ArmSim:
    return ArmSim(MOUNT.flange_z, MOUNT.palm_z, **kw)


def drive(a, twist, frame, seconds):
    """Send `twist` every period for `seconds`; the statuses seen and the Servo's commands."""
    statuses, commands = [], []
    for _ in range(int(round(seconds / PERIOD))):
        a.command(twist, frame)
        a.advance(PERIOD)
        statuses.append(a.status)
        commands.append(a.servo.command.copy())
    return statuses, np.array(commands)


def speed(a) -> float:
    return float(np.linalg.norm(a.velocity()[0]))


def test_approaching_a_singularity_slows_the_arm_down_before_the_hard_stop():
    a = arm()
    statuses, _ = drive(a, [0.1, 0, 0, 0, 0, 0], 'panda_link0', 6.0)    # reaching out: the arm stretches
    assert DECELERATE_FOR_APPROACHING_SINGULARITY in statuses
    cond = condition(a.jacobian_at(a.data.qpos))
    assert 17.0 < cond < 30.0                     # slowed to a stop between the thresholds
    assert speed(a) < 0.01 * 0.1                  # below 1 % of the commanded speed
    drive(a, [-0.1, 0, 0, 0, 0, 0], 'panda_link0', 0.5)                  # back: not slowed
    assert a.status == NO_WARNING and speed(a) == pytest.approx(0.1, rel=0.05)


def test_a_twist_toward_a_singularity_past_the_hard_stop_halts_and_one_away_from_it_moves():
    # thresholds below the ready pose's condition number (8.1): the ready pose is "past" them
    tight = ServoParams(lower_singularity_threshold=5.0, hard_stop_singularity_threshold=8.0)
    a = arm(servo=tight)
    start = a.pose().position
    statuses, _ = drive(a, [0.1, 0, 0, 0, 0, 0], 'panda_link0', 0.5)     # toward it
    assert set(statuses) == {HALT_FOR_SINGULARITY}
    assert np.linalg.norm(a.pose().position - start) < 1e-4
    statuses, _ = drive(a, [-0.1, 0, 0, 0, 0, 0], 'panda_link0', 0.5)    # away: leaving thresholds 10 and 16
    assert statuses[-1] == NO_WARNING and speed(a) == pytest.approx(0.1, rel=0.05)


def test_a_joint_at_its_bound_halts_the_arm_and_a_twist_back_moves_it():
    q = np.array(READY)
    q[0] = 2.70                                   # joint 1 within 0.2 rad of its bound
    a = arm(start=q)
    statuses, _ = drive(a, [0, 0, 0, 0, 0, 0.5], 'panda_link0', 1.5)     # turning joint 1 up
    assert statuses[-1] == JOINT_BOUND
    assert a.data.qpos[0] <= Q_MAX[0] - a.servo.params.joint_limit_margin + 0.01
    assert np.abs(a.data.qvel).max() < 1e-3
    statuses, _ = drive(a, [0, 0, 0, 0, 0, -0.5], 'panda_link0', 0.3)
    assert statuses[-1] == NO_WARNING and a.data.qvel[0] < -0.1


def test_joint_commands_keep_the_pandas_velocity_and_acceleration_limits():
    a = arm()
    _, commands = drive(a, [2.0, -1.0, 1.0, 0, 0, 3.0], 'gripper_link', 1.0)   # far beyond the arm
    assert (np.abs(commands) <= DQ_MAX * (1 + 1e-9)).all()
    assert np.isclose(np.abs(commands) / DQ_MAX, 1.0).any(axis=1)[-1]         # at the limit by the end
    change = np.abs(np.diff(np.vstack([np.zeros(7), commands]), axis=0)) / PERIOD
    assert (change <= DDQ_MAX * (1 + 1e-9)).all()


def test_commands_older_than_the_timeout_stop_the_arm():
    a = arm()
    drive(a, [0.05, 0, 0, 0, 0, 0], 'gripper_link', 0.3)
    a.advance(0.1 - PERIOD)                        # the last command still holds for the timeout
    commanded = a.jacobian_at(a.data.qpos) @ a.servo.command
    assert np.linalg.norm(commanded[:3]) == pytest.approx(0.05, rel=1e-3)
    a.advance(0.2)                                 # then the command ramps down to zero
    assert not a.servo.command.any() and a.counts['stale_stops'] == 1
    a.advance(0.3)
    assert speed(a) < 1e-4


def test_a_twist_in_an_unknown_frame_is_refused_and_counted_and_the_arm_stays():
    a = arm()
    start = a.pose().position
    for _ in range(30):
        assert 'tool0' in a.command([0.05, 0, 0, 0, 0, 0], 'tool0')
        a.advance(PERIOD)
    assert a.counts['unknown_frame'] == 30 and a.counts['commands'] == 0
    assert np.linalg.norm(a.pose().position - start) < 1e-6


def test_a_nan_twist_is_a_zero_twist():
    a = arm()
    drive(a, [0.05, 0, 0, 0, 0, 0], 'gripper_link', 0.3)
    statuses, commands = drive(a, [np.nan, 0, 0, 0, 0, 0], 'gripper_link', 0.3)
    assert a.counts['non_finite'] == 30
    assert not commands[-1].any()                  # stopped well before the timeout would
    a.advance(0.3)
    assert speed(a) < 1e-4
