"""The driver's gate for `grip_cmd`: what a grip command may do to the actuators. No rclpy.

A grip command is a sensor_msgs/JointState whose `name` lists every actuator joint of the
gripper once (any order) and whose `effort` holds each one's closing goal PWM as a duty
ratio in [0, 1] (docs/grip_controller.md gives the unit per backend). The gate refuses,
with a cause for the counters, a command that names an unknown or repeated joint, misses
one, has another number of values, holds a non-finite value or one outside [0, 1]; one
that arrives while the grasp is open (a grip command never closes a hand someone opened);
and any, on a gripper whose description has no comfort bound. An accepted command is
capped at the description's comfort bound (`max_grip_pwm`) and counted as bounded when
that changed it. The driver forwards only what `accept` returns.
"""
import math

import numpy as np

from gripper_model.description import GripperDescription
from msg_conventions.names import actuator_joint_names


class GripCommandRefused(ValueError):
    """A grip command the driver does not forward; `cause` names why."""

    def __init__(self, cause: str, detail: str):
        super().__init__(f'{cause}: {detail}')
        self.cause = cause


class GripGate:

    def __init__(self, description: GripperDescription, closed: bool):
        self.names = actuator_joint_names(description.n_fingers)
        self.limit = None if description.comfort is None else description.comfort.max_grip_pwm
        self.closed = bool(closed)
        self.accepted = 0
        self.bounded = 0

    def accept(self, names, effort) -> np.ndarray:
        """The duties (n_fingers,) to send, in finger order; GripCommandRefused otherwise."""
        if self.limit is None:
            raise GripCommandRefused('no_comfort_bound', 'this gripper description has no comfort '
                                     'bound, so its grip is not regulated')
        names = list(names)
        unknown = sorted(set(names) - set(self.names))
        if unknown:
            raise GripCommandRefused('unknown_joint', f'not actuator joints of this gripper: {unknown}')
        if len(set(names)) != len(names) or len(names) != len(self.names):
            raise GripCommandRefused('wrong_joints', f'need each of {list(self.names)} once, got {names}')
        if len(effort) != len(names):
            raise GripCommandRefused('wrong_joints', f'{len(effort)} effort values for {len(names)} names')
        values = [float(v) for v in effort]
        if not all(math.isfinite(v) and 0.0 <= v <= 1.0 for v in values):
            raise GripCommandRefused('out_of_range', f'goal PWM duty ratios must be in [0, 1], got {values}')
        if not self.closed:
            raise GripCommandRefused('grasp_open', 'the grasp is open (~/grip false): a grip command '
                                     'does not close it')
        duty = np.array(values)[[names.index(n) for n in self.names]]
        bounded = np.minimum(duty, self.limit)
        self.bounded += int((bounded < duty).any())
        self.accepted += 1
        return bounded
