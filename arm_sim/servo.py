"""A twist to joint velocities the way MoveIt Servo's twist mode does it. No rclpy, no MuJoCo.

Each period: the twist (base frame, the end effector's point) through the damped
least-squares inverse of the Jacobian, scaled down near a singularity (Servo's condition
number thresholds, with its look-ahead that tells approaching from leaving), held within
the joint velocity limits (uniform scaling: the direction stays) and the acceleration
limits (the change from the last command, also uniform), and halted where a joint would
pass a bound (Servo's joint limit margin). A stale command (older than the timeout) is a
zero twist: the arm decelerates to a stop within the acceleration limits.

Damped least squares (Nakamura and Hanafusa 1986) with the damping raised only near a
singularity (Chiaverini 1997): lambda² = (1 - (sigma_min / eps)²) lambda_max² below eps.
"""
from dataclasses import dataclass

import numpy as np

# MoveIt Servo's StatusCode (moveit_servo/utils/datatypes.hpp), as `servo_status` carries it.
NO_WARNING = 0
DECELERATE_FOR_APPROACHING_SINGULARITY = 1
HALT_FOR_SINGULARITY = 2
DECELERATE_FOR_LEAVING_SINGULARITY = 3
JOINT_BOUND = 6
LOOK_AHEAD = 0.01      # rad: the size of the joint step that tells approaching from leaving
STATUS_TEXT = {NO_WARNING: 'no warning',
               DECELERATE_FOR_APPROACHING_SINGULARITY: 'decelerating: approaching a singularity',
               HALT_FOR_SINGULARITY: 'halted: singularity',
               DECELERATE_FOR_LEAVING_SINGULARITY: 'decelerating: leaving a singularity',
               JOINT_BOUND: 'halted: a joint at its bound'}


@dataclass(frozen=True)
class ServoParams:
    period: float = 0.01                     # s: Servo's publish_period
    command_timeout: float = 0.1             # s: Servo's incoming_command_timeout
    lower_singularity_threshold: float = 17.0     # Servo's defaults (condition number of J)
    hard_stop_singularity_threshold: float = 30.0
    leaving_singularity_threshold_multiplier: float = 2.0
    joint_limit_margin: float = 0.1          # rad: Servo's joint_limit_margins
    damping: float = 0.02                    # lambda_max of the damped least squares
    damping_threshold: float = 0.05          # eps: damping starts below this smallest singular value

    def __post_init__(self):
        if not self.lower_singularity_threshold < self.hard_stop_singularity_threshold:
            raise ValueError('lower_singularity_threshold must be below hard_stop_singularity_threshold')


def condition(jacobian: np.ndarray) -> float:
    s = np.linalg.svd(jacobian, compute_uv=False)
    return float(s[0] / s[-1]) if s[-1] > 0 else float('inf')


def damped_inverse(jacobian: np.ndarray, damping: float, threshold: float) -> np.ndarray:
    """J^T (J J^T + lambda² I)^-1 through the SVD, lambda raised only near a singularity."""
    u, s, vt = np.linalg.svd(jacobian, full_matrices=False)
    low = s[-1]
    lam2 = (1.0 - (low / threshold) ** 2) * damping ** 2 if low < threshold else 0.0
    return vt.T @ np.diag(s / (s ** 2 + lam2)) @ u.T


class Servo:
    """One instance per arm. `update(...)` each period -> (joint velocity command, status).

    limits: (q_min, q_max, dq_max, ddq_max) arrays; jacobian_at(q): the 6 x n Jacobian
    (linear over angular, base frame) at joint positions q, for the look-ahead."""

    def __init__(self, params: ServoParams, limits, jacobian_at):
        self.params = params
        self.q_min, self.q_max, self.dq_max, self.ddq_max = (np.asarray(v, dtype=float) for v in limits)
        self.jacobian_at = jacobian_at
        self.command = np.zeros(len(self.q_min))
        self.status = NO_WARNING
        self.scale = 1.0

    def update(self, q, twist) -> tuple[np.ndarray, int]:
        """The next period's joint velocities for `twist` (6, base frame; None: stop) at q."""
        q = np.asarray(q, dtype=float)
        if twist is None:
            wanted, status = np.zeros_like(q), NO_WARNING
        else:
            jac = self.jacobian_at(q)
            wanted = damped_inverse(jac, self.params.damping, self.params.damping_threshold) @ twist
            self.scale, status = self._singularity_scale(q, jac, twist)
            wanted = wanted * self.scale
            if self._at_bound(q, wanted):
                wanted, status = np.zeros_like(q), JOINT_BOUND
        command = self._limited(wanted)
        self.command, self.status = command, status
        return command, status

    def _singularity_scale(self, q, jac, twist) -> tuple[float, int]:
        """Servo's velocityScalingFactorForSingularity: 1 far from one, down to 0 at the hard
        stop; which thresholds apply depends on whether the twist approaches it."""
        p = self.params
        u, s, _ = np.linalg.svd(jac)
        cond = s[0] / s[-1] if s[-1] > 0 else np.inf
        if cond <= p.lower_singularity_threshold:        # below both ways' thresholds: full speed
            return 1.0, NO_WARNING
        toward = u[:, -1]
        # the singular vector's sign is arbitrary: a small joint step along it (LOOK_AHEAD) tells
        # which way the condition number grows
        step = damped_inverse(jac, p.damping, p.damping_threshold) @ toward
        step *= LOOK_AHEAD / max(float(np.linalg.norm(step)), 1e-12)
        if condition(self.jacobian_at(q + step)) <= cond:
            toward = -toward
        approaching = float(toward @ twist) > 0
        lower, hard = p.lower_singularity_threshold, p.hard_stop_singularity_threshold
        code = DECELERATE_FOR_APPROACHING_SINGULARITY
        if not approaching:
            lower, hard = (v * p.leaving_singularity_threshold_multiplier for v in (lower, hard))
            code = DECELERATE_FOR_LEAVING_SINGULARITY
        if cond <= lower:
            return 1.0, NO_WARNING
        if cond >= hard:
            return 0.0, HALT_FOR_SINGULARITY
        return 1.0 - (cond - lower) / (hard - lower), code

    def _at_bound(self, q, wanted) -> bool:
        """A joint within the margin of a bound and commanded further toward it."""
        m = self.params.joint_limit_margin
        return bool(((q <= self.q_min + m) & (wanted < 0)).any() or ((q >= self.q_max - m) & (wanted > 0)).any())

    def _limited(self, wanted) -> np.ndarray:
        """Within the velocity limits, then the acceleration limits from the last command,
        each by one factor for all joints (the motion keeps its direction)."""
        over = np.max(np.abs(wanted) / self.dq_max)
        if over > 1.0:
            wanted = wanted / over
        change = wanted - self.command
        over = np.max(np.abs(change) / (self.ddq_max * self.params.period))
        if over > 1.0:
            change = change / over
        return self.command + change
