"""The active-compliance law: the interaction wrench becomes an end-effector twist.

Ruiz-Ruiz et al. (Machines 2022, Fig. 7) make the end effector's velocity proportional to
the estimated interaction force, so the arm accommodates the person's motion and cancels
the force. Per observable wrench axis a in (force_x, force_z, torque_z), in this order:

1. first-order low-pass of cut-off f_c [Hz], exact discretisation
   y += (1 - exp(-2 pi f_c dt)) (u - y), ahead of the deadband so that estimator noise does
   not chatter across the band's edge (Wettels et al. 2009's lesson: filter a noisy force, but keep the
   lag far below the 70 ms a person reacts in; 5 Hz adds a 32 ms time constant).
2. deadband d_a with release: an axis at rest starts to move only when the filtered
   component exceeds d_a (so nothing moves inside the deadband), and once moving it goes on
   until the component falls below r d_a (r = `deadband_release`, 0.5). The whole component
   is then used (a dead zone, not a shrinking band): the loop with a person settles in finite
   time with the force inside the band. The release below d_a is what keeps it there: at the
   stop the person's force, without the part their damping took while the arm moved, comes
   back up, and it must come back below d_a or the arm would restart (closed_loop.py derives
   the condition). The velocity steps at the thresholds go through the acceleration limit.
3. admittance M_a dv/dt + v / K_a = f: gain K_a [m/s/N or rad/s/(N m)] (the inverse of a
   virtual damping), optional virtual mass M_a [kg or kg m^2]; M_a = 0 is the paper's pure
   proportional law v = K_a f. Discretised exactly over dt, so stable for any step.
4. limits: the linear velocity's norm <= max_linear_speed, |omega| <= max_angular_speed, and
   the change per step <= max_linear_accel dt (norm) and max_angular_accel dt.

Axes that are off command zero whatever the wrench. The gripper-frame twist
(linear x, z from force x, z; angular z from torque z) is finally rotated into the arm's
command frame by a fixed rotation (roll, pitch, yaw of the gripper frame in the command
frame). Norm limits are invariant under that rotation.

Pure numpy, no ROS: `step()` serves the node one sample at a time; `run()` processes a
whole recording with the same numbers.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

AXES = ('force_x', 'force_z', 'torque_z')   # = msg_conventions.names.WRENCH_AXES
FORCE_X, FORCE_Z, TORQUE_Z = range(3)
# Where each wrench axis acts in the 6-vector twist [vx, vy, vz, wx, wy, wz].
TWIST_INDEX = (0, 2, 5)


class ParameterError(ValueError):
    """A parameter value outside its validated range; the message says which and why."""


@dataclass(frozen=True)
class Range:
    low: float
    high: float
    unit: str
    doc: str

    def check(self, name: str, value: float):
        if not (math.isfinite(value) and self.low <= value <= self.high):
            raise ParameterError(
                f'{name} = {value} is outside its validated range [{self.low}, {self.high}] {self.unit}')


# Validated ranges, the single source of the node's parameter descriptors too.
# Force axes in SI linear units, the torque axis in angular ones.
AXIS_RANGES = {
    'gain': {
        'force': Range(0.0, 0.05, 'm/s/N', 'admittance gain: commanded speed per newton '
                       '(0.05 m/s/N reaches the 0.25 m/s hand-guiding limit at 5 N)'),
        'torque': Range(0.0, 1.0, 'rad/s/(N m)', 'admittance gain: commanded angular speed '
                        'per newton-metre'),
    },
    'deadband': {
        'force': Range(0.0, 20.0, 'N', 'forces up to this magnitude command nothing'),
        'torque': Range(0.0, 2.0, 'N m', 'torques up to this magnitude command nothing'),
    },
    'virtual_mass': {
        'force': Range(0.0, 50.0, 'kg', 'virtual mass of the admittance (0: v = gain x force)'),
        'torque': Range(0.0, 5.0, 'kg m^2', 'virtual inertia of the admittance (0: w = gain x torque)'),
    },
}
RANGES = {
    'lowpass_cutoff_hz': Range(0.5, 50.0, 'Hz', 'cut-off of the first-order low-pass on the wrench'),
    'deadband_release': Range(0.1, 1.0, '1', 'a moving axis stops when its force falls below this '
                              'fraction of its deadband (1: no hysteresis)'),
    # ISO/TS 15066 and ISO 10218 collaborative hand guiding: at most 0.25 m/s.
    'max_linear_speed': Range(0.001, 0.25, 'm/s', 'limit of the commanded linear speed (norm)'),
    # A point of the forearm 0.25 m from the grasp (about the elbow) moves at
    # omega x 0.25 m: 1 rad/s keeps it within the same 0.25 m/s.
    'max_angular_speed': Range(0.001, 1.0, 'rad/s', 'limit of the commanded angular speed'),
    'max_linear_accel': Range(0.01, 2.5, 'm/s^2', 'limit of the change of commanded linear velocity'),
    'max_angular_accel': Range(0.01, 10.0, 'rad/s^2', 'limit of the change of commanded angular velocity'),
}


def axis_range(quantity: str, axis: str) -> Range:
    return AXIS_RANGES[quantity]['torque' if axis.startswith('torque') else 'force']


def rotation_from_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll) (REP 103 fixed-axis roll, pitch, yaw)."""
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch),
                              math.sin(pitch), math.cos(yaw), math.sin(yaw))
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


@dataclass(frozen=True)
class ComplianceParams:
    """Gains and limits, SI units; per-axis tuples are in AXES order.

    Defaults: force x and torque z on, force z off (its estimate is not reliable enough,
    Ruiz-Ruiz et al. 2022 Fig. 5b). Gains: 10 N commands 0.2 m/s (0.02 m/s/N), 1 N m
    commands 0.5 rad/s, the forces and torques of the paper's experiments. Deadbands just
    above the estimator's error (Fx RMSE 1.2 N, Tz RMSE 0.07 N m): 1.5 N and 0.1 N m.
    """

    enabled: tuple[bool, bool, bool] = (True, False, True)
    gain: tuple[float, float, float] = (0.02, 0.02, 0.5)
    deadband: tuple[float, float, float] = (1.5, 1.5, 0.1)
    virtual_mass: tuple[float, float, float] = (0.0, 0.0, 0.0)
    lowpass_cutoff_hz: float = 5.0
    deadband_release: float = 0.5
    max_linear_speed: float = 0.2
    max_angular_speed: float = 0.5
    max_linear_accel: float = 1.0
    max_angular_accel: float = 2.0
    # roll, pitch, yaw [rad] of the gripper frame in the arm's command frame.
    command_frame_rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotation: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        self.validate()
        object.__setattr__(self, 'rotation', rotation_from_rpy(*self.command_frame_rpy))

    def validate(self):
        for quantity in AXIS_RANGES:
            values = getattr(self, quantity)
            if len(values) != len(AXES):
                raise ParameterError(f'{quantity} needs {len(AXES)} values ({AXES}), got {values}')
            for axis, value in zip(AXES, values):
                axis_range(quantity, axis).check(f'{axis}.{quantity}', float(value))
        for name, rng in RANGES.items():
            rng.check(name, float(getattr(self, name)))
        if len(self.command_frame_rpy) != 3 or not all(map(math.isfinite, self.command_frame_rpy)):
            raise ParameterError(f'command_frame_rpy must be 3 finite angles, got {self.command_frame_rpy}')

    def with_changes(self, **changes) -> ComplianceParams:
        """A validated copy (raises ParameterError and leaves self unchanged on a bad value)."""
        return replace(self, **changes)


class ComplianceLaw:
    """Wrench [Fx, Fz, Tz] (gripper frame) -> twist [vx, vy, vz, wx, wy, wz] (command frame)."""

    def __init__(self, params: ComplianceParams | None = None):
        self.params = params or ComplianceParams()
        self.reset()

    def reset(self):
        """Forget the filter and the velocity: the next command starts from rest."""
        self.filtered = np.zeros(3)
        self.velocity = np.zeros(3)   # per-axis velocity in the gripper frame (vx, vz, wz)
        self.moving = np.zeros(3, dtype=bool)   # past the deadband, not yet below its release

    def set_params(self, params: ComplianceParams):
        """New gains and limits from the next step on; the state carries over."""
        self.params = params

    def step(self, wrench, dt: float) -> np.ndarray:
        """One sample. `wrench` must be finite (the safety supervisor sees to it); dt [s] >= 0
        is the time since the previous sample (0 for the first: the state stays at rest)."""
        p = self.params
        wrench = np.asarray(wrench, dtype=float)
        self.filtered += (1.0 - math.exp(-2.0 * math.pi * p.lowpass_cutoff_hz * dt)) * (
            wrench - self.filtered)
        enabled = np.asarray(p.enabled, dtype=bool)
        magnitude, deadband = np.abs(self.filtered), np.asarray(p.deadband)
        threshold = np.where(self.moving, p.deadband_release * deadband, deadband)
        self.moving = enabled & (magnitude > threshold)
        target = np.where(self.moving, np.asarray(p.gain) * self.filtered, 0.0)
        # An axis switched off (at run time) aims at rest at once, whatever its virtual mass.
        desired = np.where(enabled, self._admittance(target, dt), 0.0)
        self.velocity = self._limit(desired, dt)
        return self.twist(self.velocity)

    def _admittance(self, target: np.ndarray, dt: float) -> np.ndarray:
        """Exact step of M dv/dt + v/K = f, i.e. v -> K f with time constant M K (M = 0: at once)."""
        time_constant = np.asarray(self.params.virtual_mass) * np.asarray(self.params.gain)
        ratio = np.divide(dt, time_constant, out=np.full(3, np.inf), where=time_constant > 0)
        return target + (self.velocity - target) * np.exp(-ratio)

    def _limit(self, desired: np.ndarray, dt: float) -> np.ndarray:
        """Speed limits, then acceleration limits from the present velocity, then the speed
        limits again: a no-op unless a limit was lowered at run time while faster, and then
        the speed limit wins (the command drops to it at once)."""
        p = self.params
        linear = _clip_norm(desired[:2], p.max_linear_speed)
        angular = _clip_norm(desired[2:], p.max_angular_speed)
        linear = self.velocity[:2] + _clip_norm(linear - self.velocity[:2], p.max_linear_accel * dt)
        angular = self.velocity[2:] + _clip_norm(angular - self.velocity[2:], p.max_angular_accel * dt)
        return np.concatenate([_clip_norm(linear, p.max_linear_speed),
                               _clip_norm(angular, p.max_angular_speed)])

    def twist(self, axis_velocity: np.ndarray) -> np.ndarray:
        """Gripper-frame axis velocities (vx, vz, wz) -> command-frame 6-vector twist."""
        gripper = np.zeros(6)
        gripper[list(TWIST_INDEX)] = axis_velocity
        rotation = self.params.rotation
        return np.concatenate([rotation @ gripper[:3], rotation @ gripper[3:]])

    def run(self, wrenches, stamps_s) -> np.ndarray:
        """A whole recording: (n, 3) wrenches, (n,) stamps [s] -> (n, 6) twists, from rest."""
        wrenches = np.asarray(wrenches, dtype=float)
        stamps_s = np.asarray(stamps_s, dtype=float)
        self.reset()
        dts = np.diff(stamps_s, prepend=stamps_s[:1])
        return np.array([self.step(w, max(dt, 0.0)) for w, dt in zip(wrenches, dts)]).reshape(-1, 6)


def _clip_norm(vector: np.ndarray, limit: float) -> np.ndarray:
    norm = float(np.linalg.norm(vector))
    return vector if norm <= limit else vector * (limit / norm)
