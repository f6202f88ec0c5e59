"""The arm's recorded motion in the gripper's frame, compared with commanded twists.

The active-compliance recordings hold the Panda's end-effector pose (`/arm/ee_pose`, in
its base frame `panda_link0`). Its linear and angular velocity, by central differences of
the pose, are rotated into `gripper_link` through the recorded orientation and the
gripper's mounting on the end effector (docs/frames.md): the arm's motion and a twist
command compare axis by axis in one frame.
"""
from dataclasses import dataclass

import numpy as np

from compliance_controller.law import ComplianceLaw, ComplianceParams
from msg_conventions.pairing import values_at

from .bagio import BagError, header_stamp_ns, read_topics

EE_POSE = '/arm/ee_pose'
# gripper_link in the end-effector frame of the recordings (roll, pitch, yaw): X along the
# end effector's +y, Z along its +z (docs/frames.md derives it from the recordings).
RECORDED_MOUNT_RPY = (0.0, 0.0, np.pi / 2)


@dataclass
class ArmMotion:
    stamps_ns: np.ndarray      # (n,) of the pose messages with a valid orientation
    linear: np.ndarray         # (n, 3) m/s in gripper_link
    angular: np.ndarray        # (n, 3) rad/s in gripper_link

    def at(self, stamps_ns):
        """(linear, angular) at the given stamps (exact match), NaN where there is no pose."""
        return (values_at(stamps_ns, self.stamps_ns, self.linear),
                values_at(stamps_ns, self.stamps_ns, self.angular))


def rotation_from_quaternion(q) -> np.ndarray:
    """(..., 4) unit quaternions [x, y, z, w] -> (..., 3, 3) rotation matrices."""
    x, y, z, w = np.moveaxis(np.asarray(q, dtype=float), -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], -2)


def rotation_from_rpy(roll, pitch, yaw) -> np.ndarray:
    cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def rotation_vector(rotations) -> np.ndarray:
    """(..., 3, 3) rotation matrices -> (..., 3) axis times angle (the log map)."""
    r = np.asarray(rotations)
    cos_angle = np.clip((np.trace(r, axis1=-2, axis2=-1) - 1) / 2, -1.0, 1.0)
    angle = np.arccos(cos_angle)
    skew = np.stack([r[..., 2, 1] - r[..., 1, 2], r[..., 0, 2] - r[..., 2, 0],
                     r[..., 1, 0] - r[..., 0, 1]], -1)
    scale = np.where(angle > 1e-9, angle / (2 * np.sin(np.maximum(angle, 1e-9))), 0.5)
    return skew * scale[..., None]


def arm_motion(path, mount_rpy=RECORDED_MOUNT_RPY) -> ArmMotion:
    """The end effector's velocity in gripper_link from a bag's /arm/ee_pose."""
    _, rows = read_topics(path, lambda topic, msgtype: topic == EE_POSE)
    poses = rows.get(EE_POSE, [])
    if not poses:
        raise BagError(f'{path}: no {EE_POSE} messages: not an active-compliance recording')
    stamps = np.array([header_stamp_ns(m) for _, m in poses], dtype=np.int64)
    position = np.array([[m.pose.position.x, m.pose.position.y, m.pose.position.z] for _, m in poses])
    quaternion = np.array([[m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z,
                            m.pose.orientation.w] for _, m in poses])
    valid = np.abs(np.linalg.norm(quaternion, axis=1) - 1.0) < 1e-3   # the first ones are zeros
    stamps, position, quaternion = stamps[valid], position[valid], quaternion[valid]
    base_to_ee = rotation_from_quaternion(quaternion)
    base_to_gripper = base_to_ee @ rotation_from_rpy(*mount_rpy)
    t = (stamps - stamps[0]) * 1e-9
    dt = t[2:] - t[:-2]
    linear = (position[2:] - position[:-2]) / dt[:, None]
    angular = rotation_vector(base_to_ee[2:] @ np.swapaxes(base_to_ee[:-2], -1, -2)) / dt[:, None]
    to_gripper = np.swapaxes(base_to_gripper[1:-1], -1, -2)       # base -> gripper coordinates
    return ArmMotion(stamps[1:-1], np.einsum('nij,nj->ni', to_gripper, linear),
                     np.einsum('nij,nj->ni', to_gripper, angular))


@dataclass
class Agreement:
    correlation: float
    same_sign: float       # share of the samples where both move
    moving: int            # how many samples that is
    commanded: int         # samples where the controller commands motion on the axis


def commanded_twist(wrench, stamps_ns) -> np.ndarray:
    """The controller law with its default constant gains over a recording: (n, 6) twists in
    gripper_link (NaN where the estimate is missing: the node would have received no wrench).
    Constant, as the recordings' arm had it: a variable admittance replayed open loop would
    answer a person who pushed for a constant one."""
    valid = np.isfinite(wrench).all(axis=1)
    twist = np.full((len(wrench), 6), np.nan)
    law = ComplianceLaw(ComplianceParams(variable_admittance=False))
    twist[valid] = law.run(wrench[valid], stamps_ns[valid] * 1e-9)
    return twist


def agreement(command: np.ndarray, arm: np.ndarray, moving_above: float) -> Agreement:
    both = np.isfinite(command) & np.isfinite(arm)
    command, arm = command[both], arm[both]
    moving = (command != 0) & (np.abs(arm) > moving_above)
    return Agreement(float(np.corrcoef(command, arm)[0, 1]),
                     float(np.mean(np.sign(command[moving]) == np.sign(arm[moving]))),
                     int(moving.sum()), int((command != 0).sum()))
