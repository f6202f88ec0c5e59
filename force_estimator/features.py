"""Features of the learned estimators (Ballesteros et al. 2020, eqs. 7-8), pure numpy.

Per sample: the measured joint angles relative to their value at grasp, their velocities
and accelerations by discrete differences smoothed by a causal moving average of size 3,
the servo current and PWM where the gripper reports them, and for the hybrid the analytical
wrench and each finger's lateral and z force (`AnalyticalModel.wrench_and_finger_forces`),
plus the analytical wrench's recent history: its exponential moving averages over the
`history` time constants, and its departure from the first of them. (The fingers' friction
and hysteresis make the estimate lag and hold; its history is what lets a correction see it.)
Computed identically offline on a whole recording (`batch`) and online one sample at a time
(`FeatureStream.step`): the same float operations in the same order.

The grasp reference: a grasp starts once every finger has touched the limb (θ2 at or above
the contact threshold) for `settle` consecutive samples; the reference is the mean of those
samples' angles. It lasts until no finger touches the limb any more. Outside a grasp there
are no features (the estimators output a zero wrench there, as for an open hand).
"""
from dataclasses import dataclass

import numpy as np

from msg_conventions.names import JOINT_ROLES, WRENCH_AXES

MOVING_AVERAGE = 3


@dataclass(frozen=True)
class FeatureSpec:
    n_fingers: int
    roles: tuple[str, ...]          # measured joint roles, e.g. ('actuator', 'proximal', 'distal')
    sample_period: float            # s, the recording's nominal period (differences divide by it)
    contact_threshold: float        # rad, on θ2
    actuators: bool                 # servo current and PWM among the features
    analytical: bool                # the analytical wrench among the features (hybrid)
    settle: int = 10                # samples of full contact that start a grasp
    history: tuple[float, ...] = ()  # s, time constants of the analytical wrench's moving averages

    @property
    def columns(self) -> list[int]:
        return [JOINT_ROLES.index(role) for role in self.roles]

    def names(self) -> list[str]:
        joints = [f'finger{f + 1}_{role}' for f in range(self.n_fingers) for role in self.roles]
        out = [f'{j}_angle' for j in joints] + [f'{j}_velocity' for j in joints]
        out += [f'{j}_acceleration' for j in joints]
        if self.actuators:
            out += [f'finger{f + 1}_current' for f in range(self.n_fingers)]
            out += [f'finger{f + 1}_pwm' for f in range(self.n_fingers)]
        if self.analytical:
            out += [f'analytical_{axis}' for axis in WRENCH_AXES]
            out += [f'analytical_finger{f + 1}_force_x' for f in range(self.n_fingers)]
            out += [f'analytical_finger{f + 1}_force_z' for f in range(self.n_fingers)]
            for tau in self.history:
                out += [f'analytical_{axis}_average_{tau:g}s' for axis in WRENCH_AXES]
            if self.history:
                out += [f'analytical_{axis}_change_{self.history[0]:g}s' for axis in WRENCH_AXES]
        return out

    def to_dict(self) -> dict:
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.__dict__.items()}

    @classmethod
    def from_dict(cls, data: dict) -> 'FeatureSpec':
        return cls(**{**data, 'roles': tuple(data['roles']), 'history': tuple(data.get('history', ()))})

    def history_weights(self) -> np.ndarray:
        """Per time constant, the weight of the past in one step of its moving average."""
        return np.exp(-self.sample_period / np.asarray(self.history, dtype=float))


def grasp_segments(joints: np.ndarray, spec: FeatureSpec) -> list[tuple[int, int, int]]:
    """(reference_start, first_feature_sample, end) of every grasp in a recording.

    The reference is the mean over joints[reference_start:first_feature_sample] (`settle`
    samples); features exist for samples first_feature_sample .. end-1.
    """
    theta_2 = joints[:, :, 2]
    all_touch = (theta_2 >= spec.contact_threshold).all(axis=1)
    none_touch = ~(theta_2 >= spec.contact_threshold).any(axis=1)
    segments, run, k, n = [], 0, 0, len(joints)
    while k < n:
        run = run + 1 if all_touch[k] else 0
        if run == spec.settle:
            start = k + 1
            released = np.flatnonzero(none_touch[start:])
            end = start + released[0] if released.size else n
            segments.append((start - spec.settle, start, int(end)))
            k, run = end, 0
            continue
        k += 1
    return segments


def _angles(joints: np.ndarray, spec: FeatureSpec) -> np.ndarray:
    return joints[..., spec.columns].reshape(*joints.shape[:-2], -1)


def _smoothed_difference(values: np.ndarray, previous_values: np.ndarray, history: np.ndarray,
                         period: float):
    """MA-3 of the discrete derivative: (d_k + d_{k-1} + d_{k-2}) / 3 with d = Δ / period."""
    d = (values - previous_values) / period
    return (d + history[0] + history[1]) / MOVING_AVERAGE, d


def _history_step(averages, wrench, weights):
    """One step of the moving averages (rows: time constants) of the analytical wrench."""
    return weights[:, None] * averages + (1.0 - weights[:, None]) * wrench


def _history_features(averages, wrench):
    return np.concatenate([averages.reshape(-1), wrench - averages[0]])


def batch(spec: FeatureSpec, joints, current=None, pwm=None, analytical=None):
    """(features (n, n_features), valid (n,)) for a whole recording; invalid rows are NaN."""
    joints = np.asarray(joints, dtype=float)
    n = len(joints)
    n_feat = len(spec.names())
    out = np.full((n, n_feat), np.nan)
    valid = np.zeros(n, dtype=bool)
    angles = _angles(joints, spec)
    for ref_start, start, end in grasp_segments(joints, spec):
        reference = angles[ref_start:start].mean(axis=0)
        seg = angles[start:end]
        # Differences start from zero at the grasp's first sample, as the stream does.
        prev = np.vstack([seg[:1], seg[:-1]])
        d = (seg - prev) / spec.sample_period
        d1 = np.vstack([np.zeros_like(d[:1]), d[:-1]])
        d2 = np.vstack([np.zeros_like(d[:2]), d[:-2]])[:len(d)]
        velocity = (d + d1 + d2) / MOVING_AVERAGE
        prev_v = np.vstack([velocity[:1], velocity[:-1]])
        a = (velocity - prev_v) / spec.sample_period
        a1 = np.vstack([np.zeros_like(a[:1]), a[:-1]])
        a2 = np.vstack([np.zeros_like(a[:2]), a[:-2]])[:len(a)]
        acceleration = (a + a1 + a2) / MOVING_AVERAGE
        parts = [seg - reference, velocity, acceleration]
        if spec.actuators:
            parts += [np.asarray(current, float)[start:end], np.asarray(pwm, float)[start:end]]
        if spec.analytical:
            parts.append(np.asarray(analytical, float)[start:end])
            if spec.history:
                # The same recursion, step for step, as the stream: identical numbers.
                wrench = np.asarray(analytical, float)[start:end, :3]
                weights = spec.history_weights()
                averages = np.tile(wrench[0], (len(weights), 1))
                rows = []
                for w in wrench:
                    averages = _history_step(averages, w, weights)
                    rows.append(_history_features(averages, w))
                parts.append(np.array(rows))
        out[start:end] = np.hstack(parts)
        valid[start:end] = True
    valid &= np.isfinite(out).all(axis=1)
    return out, valid


class FeatureStream:
    """The same features one sample at a time, with the grasp reference as state."""

    def __init__(self, spec: FeatureSpec):
        self.spec = spec
        self.reset()

    def reset(self):
        self._settling: list[np.ndarray] = []
        self.reference = None
        self._prev_angles = self._prev_velocity = None
        width = len(self.spec.columns) * self.spec.n_fingers
        self._d_hist = np.zeros((2, width))
        self._a_hist = np.zeros((2, width))
        self._averages = None

    def step(self, joints, current=None, pwm=None, analytical=None):
        """The feature vector of this sample, or None outside a grasp."""
        spec = self.spec
        theta_2 = joints[:, 2]
        angles = _angles(joints, spec)
        if self.reference is None:
            if (theta_2 >= spec.contact_threshold).all():
                self._settling.append(angles)
                if len(self._settling) == spec.settle:
                    self.reference = np.mean(self._settling, axis=0)
            else:
                self._settling = []
            return None
        if not (theta_2 >= spec.contact_threshold).any():
            self.reset()
            return None
        first = self._prev_angles is None
        prev = angles if first else self._prev_angles
        velocity, d = _smoothed_difference(angles, prev, self._d_hist, spec.sample_period)
        prev_v = velocity if first else self._prev_velocity
        acceleration, a = _smoothed_difference(velocity, prev_v, self._a_hist, spec.sample_period)
        self._d_hist = np.array([d, self._d_hist[0]])
        self._a_hist = np.array([a, self._a_hist[0]])
        self._prev_angles, self._prev_velocity = angles, velocity
        parts = [angles - self.reference, velocity, acceleration]
        if spec.actuators:
            parts += [np.asarray(current, float), np.asarray(pwm, float)]
        if spec.analytical:
            parts.append(np.asarray(analytical, float))
            if spec.history:
                wrench = np.asarray(analytical, float)[:3]
                weights = spec.history_weights()
                if self._averages is None:
                    self._averages = np.tile(wrench, (len(weights), 1))
                self._averages = _history_step(self._averages, wrench, weights)
                parts.append(_history_features(self._averages, wrench))
        return np.concatenate(parts)
