"""Frames end to end on the simulated Panda: a twist in gripper_link moves gripper_link along
its own axes in the base frame, in any arm pose, and a twist in panda_link0 along the base's.

Tolerances: away from a singularity (the poses here are below Servo's lower threshold but
one, which only slows the arm) the damped least squares is the exact inverse (no damping),
so the commanded motion of gripper_link is the twist itself; what bends the path is the
joint controllers' tracking error while the arm accelerates, which moves the point off the
line by a small fraction of its travel. 1° of direction (off-axis motion within 1.7 % of
the travel) is well above that and far below what a wrong frame gives (90° or more).
The travel itself: v (T + timeout) less the acceleration ramp, within 10 %.
"""
import math

import mujoco
import numpy as np
import pytest

from arm_sim.arm import ArmSim
from arm_sim.model import Q_MAX, Q_MIN, READY, dh_forward
from arm_sim.person import rotation_log
from arm_sim.servo import condition
from gripper_model.description import load_description

MOUNT = load_description('taislab_4f_compliant').mount
POSES = {'ready': READY,
         'turned aside': (1.0, -0.3, 0.5, -2.0, -0.4, 2.2, -0.3),
         'low, wrist rolled': (-0.8, 0.5, -0.3, -1.5, 0.6, 1.2, 1.5),
         'tilted': (0.3, -0.2, -0.9, -2.4, 1.2, 2.8, 0.2)}
HOLD, TIMEOUT = 0.3, 0.1          # s: how long the twist is sent; Servo's command timeout
DIRECTION = math.radians(1.0)


def hold_twist(arm, twist, frame, seconds=HOLD):
    for _ in range(int(round(seconds / 0.01))):
        assert arm.command(twist, frame) == ''
        arm.advance(0.01)
    arm.advance(0.5)               # the timeout stops it; the arm comes to rest


def angle(a, b) -> float:
    return math.acos(np.clip(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)), -1, 1))


@pytest.mark.parametrize('pose', list(POSES))
@pytest.mark.parametrize('axis', [0, 1, 2])
def test_a_push_along_a_gripper_axis_moves_gripper_link_along_that_axis(pose, axis):
    arm = ArmSim(MOUNT.flange_z, MOUNT.palm_z, start=POSES[pose])
    start = arm.pose()
    twist = np.zeros(6)
    twist[axis] = 0.05
    hold_twist(arm, twist, 'gripper_link')
    moved = arm.pose().position - start.position
    assert angle(moved, start.rotation[:, axis]) < DIRECTION, (moved, start.rotation[:, axis])
    assert np.degrees(np.linalg.norm(rotation_log(arm.pose().rotation @ start.rotation.T))) < 0.1
    if condition(arm.jacobian_at(np.array(POSES[pose]))) < 17:        # not slowed by a singularity
        assert np.linalg.norm(moved) == pytest.approx(0.05 * (HOLD + TIMEOUT), rel=0.1)


@pytest.mark.parametrize('pose', list(POSES))
def test_a_twist_about_gripper_z_turns_about_it_and_keeps_the_grasp_centre(pose):
    arm = ArmSim(MOUNT.flange_z, MOUNT.palm_z, start=POSES[pose])
    start = arm.pose()
    hold_twist(arm, [0, 0, 0, 0, 0, 0.3], 'gripper_link')
    turned = rotation_log(arm.pose().rotation @ start.rotation.T)
    assert angle(turned, start.rotation[:, 2]) < DIRECTION
    assert turned @ start.rotation[:, 2] > 0            # counter-clockwise about +Z: positive
    # about gripper_link's origin (Servo's twist about the end effector): it stays within 1 mm,
    # where a turn of 0.12 rad about the flange, 8 cm behind it, would move it 10 mm
    assert np.linalg.norm(arm.pose().position - start.position) < 1e-3


@pytest.mark.parametrize('pose', ['ready', 'turned aside'])
def test_a_twist_in_the_base_frame_moves_along_the_base_axes(pose):
    arm = ArmSim(MOUNT.flange_z, MOUNT.palm_z, start=POSES[pose])
    start = arm.pose()
    hold_twist(arm, [0, 0.05, 0, 0, 0, 0], 'panda_link0')
    assert angle(arm.pose().position - start.position, np.array([0, 1.0, 0])) < DIRECTION


def test_the_model_is_the_dh_table_with_the_urdf_mount():
    arm = ArmSim(MOUNT.flange_z, MOUNT.palm_z)
    rng = np.random.default_rng(5)
    for _ in range(20):
        q = rng.uniform(Q_MIN, Q_MAX)
        arm.data.qpos[:] = q
        mujoco.mj_forward(arm.model, arm.data)
        expected = dh_forward(q, MOUNT.flange_z)
        assert np.allclose(arm.pose().position, expected.position, atol=1e-9)
        assert np.allclose(arm.pose().rotation, expected.rotation, atol=1e-9)
    # Franka's ready pose: the flange 0.107 m + 0.088 m ahead and the tool pointing down;
    # gripper_link 0.080 m in front of the flange, so 0.5103 m high
    arm = ArmSim(MOUNT.flange_z, MOUNT.palm_z)
    pose = arm.pose()
    assert pose.position == pytest.approx([0.3069, 0.0, 0.5103], abs=1e-4)
    assert pose.rotation[:, 2] == pytest.approx([0, 0, -1], abs=1e-9)     # approach axis down
