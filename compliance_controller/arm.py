"""Listening to the arm: its measured pose against the commands the controller sent it.

`arm_pose` is the measured pose of gripper_link in the arm's base frame. From the pose at
enable (the reference) it gives the travel in the law's coordinates (the gripper frame at
the reference, and the yaw about its z axis), and it shows whether the arm does what it was
told. The expected motion is a model of the arm's velocity interface: a first-order lag
of time constant `lag` (1 / its bandwidth) from the commanded velocity, integrated in the
frame turning with the commanded yaw, as the law integrates its travel. The residual (the
measured pose against the model's) must stay within

    floor + LAG_MARGIN lag |v|        (position [m], and the same for the angle [rad])

|v| the larger of the commanded and the modelled speed. LAG_MARGIN 1.5 covers an arm whose
lag is anywhere from none to twice the model's (a steady residual of at most lag |v|) plus
a pose that arrives up to lag / 2 late. The floor is the residual of an arm that follows
exactly: its measurement and the piecewise-constant commands between poses. Every residual
leaks away with time constant LEAK_TIME, so that an arm whose speed is off by a little does
not add up to a fault over a long guidance: its residual settles at (speed error) |v|
LEAK_TIME, below the floor for an error up to 3.75 % at 0.08 m/s (1.5 % at the 0.2 m/s
limit). A blocked arm is found when its missing motion passes the tolerance, within about
(floor + 1.5 lag |v|) / |v| + lag of the block (0.16 s at 0.08 m/s for the default 0.05 s
lag), for any |v| above floor / LEAK_TIME (3 mm/s, the speed at the deadband's edge); an
arm that drifts on its own faster than that while commanded still is found too.

The travel the law bounds is the measured pose plus the motion the lag still owes (`travel`):
a lagging arm, braked on its measured pose alone, would overshoot the bound by lag |v|.

Pure numpy, no ROS; the supervisor passes the monotonic time.
"""
from __future__ import annotations

import math

import numpy as np

POSITION_FLOOR = 0.003     # [m]
ANGLE_FLOOR = 0.03         # [rad]
LAG_MARGIN = 1.5
LEAK_TIME = 1.0            # [s]
STILL_SPEED = 1e-4         # [m/s or rad/s] below this the arm is commanded still
QUATERNION_TOLERANCE = 1e-3   # a pose's orientation must be a unit quaternion to this


def rotation_from_quaternion(x: float, y: float, z: float, w: float) -> np.ndarray:
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def pose_problem(position, quaternion) -> str:
    """Why a pose cannot be used ('' when it can)."""
    values = np.concatenate([np.asarray(position, dtype=float), np.asarray(quaternion, dtype=float)])
    if values.shape != (7,) or not np.all(np.isfinite(values)):
        return 'a pose component is NaN or infinite'
    norm = float(np.linalg.norm(values[3:]))
    if abs(norm - 1.0) > QUATERNION_TOLERANCE:
        return f'the orientation is not a unit quaternion (norm {norm:.4f})'
    return ''


def _rz(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _angle(rotation: np.ndarray) -> float:
    return math.acos(max(-1.0, min(1.0, (float(np.trace(rotation)) - 1.0) / 2.0)))


class ArmTracker:
    """The arm's measured pose, the travel on it, and the residual against the commands."""

    def __init__(self, lag: float):
        self.lag = lag
        self.peak = 0.0
        self.latest = None          # (position, rotation, mono) of the last accepted pose
        self.reference = None       # (position, rotation) at start(): None while not tracking
        self.command = np.zeros(3)  # the last commanded (vx, vz, wz), gripper frame

    def pose(self, position, quaternion, mono: float) -> tuple[str, str] | None:
        """An accepted pose. While tracking: (fault, detail) when the arm does not do what
        it was told, else None."""
        position = np.asarray(position, dtype=float)
        rotation = rotation_from_quaternion(*quaternion)
        self.latest = (position, rotation, mono)
        if self.reference is None:
            return None
        self._advance(mono)
        return self._judge()

    def age(self, mono: float) -> float:
        return math.inf if self.latest is None else mono - self.latest[2]

    def start(self, mono: float, fresh: bool):
        """Enable: the latest pose, if fresh, is the reference; the model starts at rest there."""
        self.reference = self.latest[:2] if fresh and self.latest is not None else None
        self.command = np.zeros(3)
        self.peak = 0.0                     # the largest residual / tolerance since start()
        self.velocity = np.zeros(3)         # the model's (vx, vz, wz)
        self.position = np.zeros(3)         # the model's, in the reference frame
        self.yaw = 0.0
        self.model_mono = mono

    def stop(self):
        self.reference = None

    def commanded(self, axis_velocity, mono: float):
        """The controller sent this (vx, vz, wz): the model follows it from now."""
        if self.reference is not None:
            self._advance(mono)
        self.command = np.asarray(axis_velocity, dtype=float).copy()

    def reanchor(self):
        """The arm is allowed to be slower than commanded (Servo decelerates): the model
        starts again at the measured pose."""
        if self.reference is not None:
            self.position, self.yaw = self.measured()

    def measured(self) -> tuple[np.ndarray, float]:
        """The latest pose in the reference frame: (displacement [m], yaw about z [rad])."""
        ref_position, ref_rotation = self.reference
        position, rotation = self.latest[:2]
        relative = ref_rotation.T @ rotation
        return ref_rotation.T @ (position - ref_position), math.atan2(relative[1, 0], relative[0, 0])

    def travel(self) -> tuple[np.ndarray, float]:
        """Where the arm will be once it has caught up with the commands sent: the measured
        pose plus the motion a first-order lag still owes (lag times its velocity: the
        integral of command minus response), in the reference frame."""
        position, yaw = self.measured()
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        vx, vz, wz = self.velocity
        return position + self.lag * np.array([c * vx, s * vx, vz]), yaw + self.lag * wz

    def _advance(self, mono: float):
        dt = max(0.0, mono - self.model_mono)
        self.model_mono = mono
        self.velocity += (self.command - self.velocity) * (1.0 - math.exp(-dt / self.lag))
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        vx, vz, wz = self.velocity
        self.position = self.position + np.array([c * vx, s * vx, vz]) * dt
        self.yaw += wz * dt
        leak = 1.0 - math.exp(-dt / LEAK_TIME)
        measured, yaw = self.measured()
        self.position = self.position + (measured - self.position) * leak
        self.yaw += (yaw - self.yaw) * leak

    def residual(self) -> tuple[float, float]:
        """(position [m], angle [rad]) of the measured pose against the model's."""
        measured, _ = self.measured()
        relative = self.reference[1].T @ self.latest[1]
        return (float(np.linalg.norm(measured - self.position)), _angle(_rz(self.yaw).T @ relative))

    def tolerance(self) -> tuple[float, float]:
        linear = max(math.hypot(*self.command[:2]), math.hypot(*self.velocity[:2]))
        angular = max(abs(self.command[2]), abs(self.velocity[2]))
        margin = LAG_MARGIN * self.lag
        return POSITION_FLOOR + margin * linear, ANGLE_FLOOR + margin * angular

    def _judge(self) -> tuple[str, str] | None:
        (linear, angular), (linear_tol, angular_tol) = self.residual(), self.tolerance()
        self.peak = max(self.peak, linear / linear_tol, angular / angular_tol)
        if linear <= linear_tol and angular <= angular_tol:
            return None
        still = not np.any(np.abs(self.command) > STILL_SPEED) and not np.any(
            np.abs(self.velocity) > STILL_SPEED)
        what = ('moves on its own while commanded still' if still
                else 'does not follow the commands (blocked, held or halted)')
        return ('still' if still else 'not_following',
                f'the arm {what}: {linear * 1e3:.1f} mm (allowed {linear_tol * 1e3:.1f}), '
                f'{math.degrees(angular):.2f} deg (allowed {math.degrees(angular_tol):.2f}) from '
                'where the commands put it')
