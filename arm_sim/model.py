"""The Franka Panda as a MuJoCo model, written from Franka's published parameters.

Kinematics: Franka's modified (Craig) Denavit-Hartenberg table of the Panda, one body per
link frame, `^{i-1}T_i = Rot_x(alpha) Trans_x(a) Rot_z(q_i) Trans_z(d)`, so body `panda_link{i}`
is the DH frame i (its hinge about its own z) and `panda_link8` the flange. Limits: Franka's
joint position, velocity, acceleration and torque limits. Inertia: the identified link
masses, centres of mass and inertia tensors of Gaz et al. (2019), given in the same DH frames.
The gripper is mounted on the flange as the URDF's mount says (docs/frames.md: rpy 0 0 pi/2
from `panda_link8`), `gripper_link` a site `-flange_z` in front of the flange.
docs/arm_sim.md says why the model is written here and not taken from a packaged MJCF.
"""
import math
from dataclasses import dataclass

import numpy as np

JOINTS = tuple(f'panda_joint{i}' for i in range(1, 8))
BASE_FRAME = 'panda_link0'
EE_SITE = 'gripper_link'

# (a [m], d [m], alpha [rad]) of joints 1..7 and the flange (Franka's DH table).
DH = ((0.0, 0.333, 0.0), (0.0, 0.0, -math.pi / 2), (0.0, 0.316, math.pi / 2),
      (0.0825, 0.0, math.pi / 2), (-0.0825, 0.384, -math.pi / 2), (0.0, 0.0, math.pi / 2),
      (0.088, 0.0, math.pi / 2))
FLANGE_D = 0.107
Q_MIN = np.array([-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973])    # rad
Q_MAX = np.array([2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973])          # rad
DQ_MAX = np.array([2.1750, 2.1750, 2.1750, 2.1750, 2.6100, 2.6100, 2.6100])          # rad/s
DDQ_MAX = np.array([15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0])                        # rad/s²
TAU_MAX = np.array([87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0])                       # N·m
# Franka's "ready" pose: the flange pointing down, in front of the base.
READY = (0.0, -math.pi / 4, 0.0, -3 * math.pi / 4, 0.0, math.pi / 2, math.pi / 4)

# Gaz et al. (2019): mass [kg], centre of mass [m], inertia (Ixx, Ixy, Ixz, Iyy, Iyz, Izz) [kg·m²].
LINK_INERTIA = (
    (4.970684, (3.875e-03, 2.081e-03, -0.04762), (0.70337, -1.39e-04, 6.772e-03, 0.70661, 1.9169e-02, 9.117e-03)),
    (0.646926, (-3.141e-03, -0.02872, 3.495e-03), (7.962e-03, -3.925e-03, 1.0254e-02, 2.811e-02, 7.04e-04, 2.5995e-02)),
    (3.228604, (2.7518e-02, 3.9252e-02, -6.6502e-02), (3.7242e-02, -4.761e-03, -1.1396e-02, 3.6155e-02, -1.2805e-02,
                                                       1.083e-02)),
    (3.587895, (-5.317e-02, 1.04419e-01, 2.7454e-02), (2.5853e-02, 7.796e-03, -1.332e-03, 1.9552e-02, 8.641e-03,
                                                       2.8323e-02)),
    (1.225946, (-1.1953e-02, 4.1065e-02, -3.8437e-02), (3.5549e-02, -2.117e-03, -4.037e-03, 2.9474e-02, 2.29e-04,
                                                        8.627e-03)),
    (1.666555, (6.0149e-02, -1.4117e-02, -1.0517e-02), (1.964e-03, 1.09e-04, -1.158e-03, 4.354e-03, 3.41e-04,
                                                        5.433e-03)),
    (7.35522e-01, (1.0517e-02, -4.252e-03, 6.1597e-02), (1.2516e-02, -4.28e-04, -1.196e-03, 1.0027e-02, -7.41e-04,
                                                         4.815e-03)),
)
# Assumed (not published): the motors' inertia reflected through the gears, per joint, and the
# gripper's mass (a solid cylinder between flange and palm, the URDF's visual).
ARMATURE = 0.1            # kg·m²
GRIPPER_MASS = 0.5        # kg
MOUNT_RPY = (0.0, 0.0, math.pi / 2)    # gripper_base in panda_link8 (docs/frames.md)
TIMESTEP = 0.001          # s: the physics step, Franka's 1 kHz control rate


def _quat_x(alpha: float) -> str:
    return f'{math.cos(alpha / 2):.12g} {math.sin(alpha / 2):.12g} 0 0'


def _origin(i: int) -> tuple:
    """Where body i (DH frame i; 8: the flange) sits in body i - 1."""
    if i == 8:
        return 0.0, 0.0, FLANGE_D
    a, d, alpha = DH[i - 1]
    return a, -math.sin(alpha) * d, math.cos(alpha) * d


def _shape(end) -> str:
    """A link's shape for the frames: a capsule to the next frame's origin (a sphere if it is here)."""
    x, y, z = end
    if math.hypot(x, y, z) < 1e-9:
        return '<geom type="sphere" size="0.06"/>'
    return f'<geom type="capsule" fromto="0 0 0 {x:.12g} {y:.12g} {z:.12g}" size="0.05"/>'


def _link(i: int, inner: str) -> str:
    _, _, alpha = DH[i - 1]
    mass, com, inertia = LINK_INERTIA[i - 1]
    ixx, ixy, ixz, iyy, iyz, izz = inertia
    pos = _origin(i)
    return (f'<body name="panda_link{i}" pos="{pos[0]:.12g} {pos[1]:.12g} {pos[2]:.12g}" quat="{_quat_x(alpha)}" '
            'gravcomp="1">'
            f'<inertial pos="{com[0]} {com[1]} {com[2]}" mass="{mass}" '
            f'fullinertia="{ixx} {iyy} {izz} {ixy} {ixz} {iyz}"/>'
            f'<joint name="panda_joint{i}" axis="0 0 1" range="{Q_MIN[i - 1]} {Q_MAX[i - 1]}" '
            f'actuatorfrcrange="{-TAU_MAX[i - 1]} {TAU_MAX[i - 1]}" actuatorgravcomp="true"/>'
            f'{_shape(_origin(i + 1))}{inner}</body>')


def panda_mjcf(flange_z: float, palm_z: float, forearm_radius: float = 0.028) -> str:
    """The MJCF text of the Panda with the gripper of mount `flange_z`, `palm_z` (the gripper
    description's, m; both negative: behind the grasp centre) on its flange, holding a forearm
    (a visual capsule along gripper Y; the person's arm carries its weight)."""
    length = palm_z - flange_z
    rx, ry, rz = MOUNT_RPY
    gripper = (
        f'<body name="panda_link8" pos="0 0 {FLANGE_D}">'
        f'<body name="gripper_base" euler="{rx} {ry} {rz}" gravcomp="1">'
        f'<inertial pos="0 0 {length / 2}" mass="{GRIPPER_MASS}" '
        f'diaginertia="{GRIPPER_MASS * (3 * 0.045 ** 2 + length ** 2) / 12} '
        f'{GRIPPER_MASS * (3 * 0.045 ** 2 + length ** 2) / 12} {GRIPPER_MASS * 0.045 ** 2 / 2}"/>'
        f'<geom type="cylinder" pos="0 0 {length / 2}" size="0.045 {length / 2}" rgba="0.3 0.3 0.35 1"/>'
        f'<site name="{EE_SITE}" pos="0 0 {-flange_z}" size="0.01"/>'
        f'<geom type="capsule" pos="0 0 {-flange_z}" euler="{math.pi / 2} 0 0" size="{forearm_radius} 0.12" '
        f'contype="0" conaffinity="0" mass="0" rgba="0.9 0.7 0.6 1"/>'
        '</body></body>')
    body = gripper
    for i in range(7, 0, -1):
        body = _link(i, body)
    # the joint controllers (arm.py sets their gains): the reference integrates the commanded
    # velocity (intvelocity: act' = ctrl, force = kp (act - q) - kv q'), a motor adds kv times
    # the commanded velocity; gravity is compensated through the actuators, the sum within
    # the joint's torque limit (actuatorfrcrange)
    actuators = ''.join(f'<intvelocity name="{j}" joint="{j}" kp="1" actrange="{lo} {hi}"/>'
                        for j, lo, hi in zip(JOINTS, Q_MIN, Q_MAX))
    actuators += ''.join(f'<motor name="{j}_feedforward" joint="{j}"/>' for j in JOINTS)
    return (
        '<mujoco model="panda_phri_gripper">'
        f'<compiler angle="radian" autolimits="true" balanceinertia="true"/>'
        f'<option timestep="{TIMESTEP}" integrator="implicitfast"/>'
        f'<default><joint armature="{ARMATURE}" damping="0"/>'
        '<geom contype="0" conaffinity="0" rgba="0.85 0.85 0.88 1"/></default>'
        '<visual><global offwidth="640" offheight="480"/></visual>'
        '<worldbody><light pos="0 -1 2" dir="0 0.5 -1"/><light pos="1 1 2" dir="-0.5 -0.5 -1"/>'
        '<geom type="plane" size="1.5 1.5 0.01" rgba="0.6 0.65 0.7 1"/>'
        f'<body name="{BASE_FRAME}">{_shape(_origin(1))}{body}</body>'
        f'</worldbody><actuator>{actuators}</actuator></mujoco>')


@dataclass(frozen=True)
class Pose:
    """gripper_link in panda_link0: position [m], rotation (3, 3) (columns: its axes)."""

    position: np.ndarray
    rotation: np.ndarray

    def quaternion(self) -> np.ndarray:
        """[x, y, z, w]."""
        import mujoco
        q = np.zeros(4)
        mujoco.mju_mat2Quat(q, self.rotation.ravel())
        return np.array([q[1], q[2], q[3], q[0]])


def dh_forward(q, flange_z: float) -> Pose:
    """gripper_link's pose from the DH table alone (no MuJoCo): what the model must agree with."""
    def rot_x(a):
        c, s = math.cos(a), math.sin(a)
        return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])

    def rot_z(a):
        c, s = math.cos(a), math.sin(a)
        return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])

    def trans(x, y, z):
        t = np.eye(4)
        t[:3, 3] = (x, y, z)
        return t

    t = np.eye(4)
    for (a, d, alpha), qi in zip(DH, q):
        t = t @ rot_x(alpha) @ trans(a, 0, 0) @ rot_z(qi) @ trans(0, 0, d)
    t = t @ trans(0, 0, FLANGE_D) @ rot_z(MOUNT_RPY[2]) @ trans(0, 0, -flange_z)
    return Pose(t[:3, 3].copy(), t[:3, :3].copy())
