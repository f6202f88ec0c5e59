"""The gripper's robot model for a viewer: the URDF expanded from urdf/<gripper>.urdf.xacro
and every link's transform from the joint angles. Pure Python and numpy, no rclpy.

There is no tf2 in the PyPI wheels, so the view computes what robot_state_publisher would:
each joint of the URDF tree as its origin (xyz, rpy) followed by its rotation about its
axis by the joint's angle. The angles come from `joint_states` through the gripper's
kinematics (`finger_angles`): a joint a gripper does not measure (θ1 of the 2-finger
gripper) is computed, as the estimator computes it.
"""
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from gripper_model.description import GripperDescription
from gripper_model.kinematics import five_bar_theta1
from msg_conventions.names import joint_names
from msg_conventions.share import share_path


def expand_xacro(gripper: str, prefix: str = '') -> str:
    """The URDF of a shipped gripper, as `xacro urdf/<gripper>.urdf.xacro prefix:=...` prints it."""
    import xacro
    path = share_path('urdf', f'{gripper}.urdf.xacro').resolve()
    return xacro.process_file(str(path), mappings={'prefix': prefix}).toprettyxml(indent='  ')


def quaternion_from_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """(x, y, z, w) of the URDF's fixed-axis roll, pitch, yaw (Rz(yaw) Ry(pitch) Rx(roll))."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return np.array([sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
                     cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy])


def quaternion_multiply(q: np.ndarray, r: np.ndarray) -> np.ndarray:
    x1, y1, z1, w1 = q
    x2, y2, z2, w2 = r
    return np.array([w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2, w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                     w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2, w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2])


def quaternion_about(axis, angle: float) -> np.ndarray:
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    return np.array([*(axis * math.sin(angle / 2)), math.cos(angle / 2)])


@dataclass(frozen=True)
class Joint:
    name: str
    kind: str                   # 'fixed', 'revolute', 'continuous', ...
    parent: str
    child: str
    xyz: np.ndarray
    rotation: np.ndarray        # the origin's (x, y, z, w)
    axis: np.ndarray


@dataclass(frozen=True)
class Transform:
    """The child link's pose in its parent link: translation [m], rotation (x, y, z, w)."""

    parent: str
    child: str
    translation: np.ndarray
    rotation: np.ndarray


class RobotModel:
    """The links and joints of a URDF, and the transforms a viewer needs."""

    def __init__(self, urdf: str):
        root = ET.fromstring(urdf)
        self.urdf = urdf
        self.links = frozenset(link.get('name') for link in root.iter('link'))
        self.joints = tuple(_joint(j) for j in root.iter('joint'))
        children = {j.child for j in self.joints}
        roots = sorted(self.links - children)
        if len(roots) != 1:
            raise ValueError(f'a URDF tree has one root link; this one has {roots}')
        self.root = roots[0]

    def transforms(self, angles: dict[str, float]) -> list[Transform]:
        """Every joint's child in its parent; a moving joint without a finite angle in
        `angles` is left out (a viewer keeps its last transform)."""
        out = []
        for j in self.joints:
            rotation = j.rotation
            if j.kind != 'fixed':
                angle = angles.get(j.name)
                if angle is None or not math.isfinite(angle):
                    continue
                rotation = quaternion_multiply(rotation, quaternion_about(j.axis, angle))
            out.append(Transform(j.parent, j.child, j.xyz, rotation))
        return out


def _numbers(text: str | None, default: str) -> np.ndarray:
    return np.array([float(v) for v in (text or default).split()], dtype=float)


def _joint(element) -> Joint:
    origin = element.find('origin')
    xyz = _numbers(None if origin is None else origin.get('xyz'), '0 0 0')
    rpy = _numbers(None if origin is None else origin.get('rpy'), '0 0 0')
    axis = element.find('axis')
    return Joint(element.get('name'), element.get('type'), element.find('parent').get('link'),
                 element.find('child').get('link'), xyz, quaternion_from_rpy(*rpy),
                 _numbers(None if axis is None else axis.get('xyz'), '1 0 0'))


def finger_angles(description: GripperDescription, joints: np.ndarray) -> np.ndarray:
    """(F, 3) [θa, θ1, θ2] with θ1 computed by the five-bar kinematics where it is not
    measured (NaN) and the finger has a rigid coupler."""
    joints = np.array(joints, dtype=float)
    geo = description.geometry
    if geo.c is not None:
        missing = ~np.isfinite(joints[:, 1])
        joints[missing, 1] = five_bar_theta1(geo, joints[missing, 0], joints[missing, 2])
    return joints


def joint_angles(description: GripperDescription, joints: np.ndarray, prefix: str = '') -> dict[str, float]:
    """{URDF joint name: angle} of one (F, 3) sample, θ1 completed by `finger_angles`."""
    values = finger_angles(description, joints).reshape(-1)
    return {prefix + name: float(v) for name, v in zip(joint_names(description.n_fingers), values)}
