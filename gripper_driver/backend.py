"""The node's backend interface: what delivers samples and executes grasp commands.

A backend is any object with these five methods (see `Backend`); the node picks one by
its `backend` parameter. `serial_backend.SerialBackend` talks to hardware; a simulator
backend delivers simulated samples through the same interface.
"""
from dataclasses import dataclass
from typing import Callable, Protocol

import numpy as np

# Diagnostic levels, the same numbers as diagnostic_msgs/DiagnosticStatus.
from msg_conventions.names import ERROR, OK, WARN  # noqa: F401  (re-exported for the backends)
from msg_conventions.params import load_spec


class BackendError(RuntimeError):
    """A backend could not be configured (at start-up) or could not execute a command."""


@dataclass(frozen=True)
class Sample:
    """One sample of the gripper's proprioception, SI units, the core's layout.

    stamp_ns     time the sample was taken, ns on the node's clock (ROS time).
    joints       (n_fingers, 3) [θa, θ1, θ2] in rad; NaN for a joint the gripper does not
                 measure (the node computes θ1 of a rigid five-bar finger).
    current      (n_fingers,) servo present current [A], or None if not reported.
    pwm          (n_fingers,) servo present PWM as a duty ratio in [-1, 1], or None.
    device_time  seconds on the device's own clock, used to differentiate, or None (then
                 the node differentiates against stamp_ns).
    true_wrench  (3,) [Fx, Fz, Tz] the limb really exerts on the gripper, where the backend
                 knows it (the simulator), else None; published on ground_truth/wrench.
    true_limb_pose  (3,) [x, z, φ] the forearm's displacement in the grasp [m, m, rad], where
                 the backend knows it (the simulator), else None; ground_truth/limb_pose.
    """

    stamp_ns: int
    joints: np.ndarray
    current: np.ndarray | None = None
    pwm: np.ndarray | None = None
    device_time: float | None = None
    true_wrench: np.ndarray | None = None
    true_limb_pose: np.ndarray | None = None
    newer: int = 0      # samples read together with this one and after it: the reader is behind


_DEFAULTS = load_spec('gripper_driver').defaults()


@dataclass(frozen=True)
class GraspCommand:
    """What ~/grip sends: close by goal PWM (duty ratio) or by a current limit [A]; open by PWM."""

    # The defaults are the node's (gripper_driver/parameters.yaml).
    close_mode: str = _DEFAULTS['close_mode']          # 'pwm' or 'current'
    close_pwm: float = _DEFAULTS['close_pwm']          # 250 of the XC430's 885: Ruiz-Ruiz et al.'s
    close_current: float = _DEFAULTS['close_current']
    open_pwm: float = _DEFAULTS['open_pwm']

    def __post_init__(self):
        if self.close_mode not in ('pwm', 'current'):
            raise BackendError(f"close_mode must be 'pwm' or 'current', got {self.close_mode!r}")


class Backend(Protocol):
    def start(self, on_sample: Callable[[Sample], None]) -> None:
        """Begin delivering samples: on_sample(Sample) from any thread, one call per sample,
        never the same sample twice. Returns at once (a missing device is not an error)."""

    def relax(self) -> None:
        """Leave the actuators relaxed and keep delivering samples; raises BackendError
        when the command could not be sent."""

    def stop(self) -> None:
        """Leave the actuators safe (relaxed or zero PWM) and stop delivering. Idempotent."""

    def grip(self, close: bool) -> str:
        """Close (True) or open (False) the grasp; returns a message for the service
        response, raises BackendError when the command could not be sent."""

    def set_grip(self, duty: np.ndarray) -> str:
        """Squeeze by a closing goal PWM duty ratio per finger (a checked, bounded grip
        command); raises BackendError when it could not be sent."""

    def diagnostics(self) -> tuple[int, str, dict[str, str]]:
        """(level OK/WARN/ERROR, one-line summary, key -> value) for /diagnostics."""
