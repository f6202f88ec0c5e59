"""The estimator core shared by the node and `phri estimate`: model choice, sample
validation with drop counting, and the tare. No rclpy.

Offline, `estimate_batch` runs the model once over a whole recording; online,
`estimate_one` runs its stream one sample at a time. Both give the same numbers.
"""
from collections import Counter, deque
from typing import Protocol

import numpy as np

from gripper_model.description import GripperDescription
from msg_conventions.names import JOINT_ROLES

from .analytical import AnalyticalModel
from .learned import ModelFileError, load_model

METHODS = ('analytical', 'learned', 'hybrid')


class EstimatorError(ValueError):
    """A configuration the estimator cannot run with (method, model file, gripper)."""


class SampleRejected(ValueError):
    """One sample that must not reach the output; `cause` names why, for the counters."""

    def __init__(self, cause: str, detail: str = ''):
        super().__init__(f'{cause}: {detail}' if detail else cause)
        self.cause = cause


class WrenchStream(Protocol):
    """A model's state for one stream of samples."""

    def step(self, joints, current=None, pwm=None):
        """The (3,) wrench of one sample (joints (n_fingers, len(joint_roles)))."""


class WrenchModel(Protocol):
    """What the estimator runs: the analytical model (`AnalyticalEstimate`) or a model file
    (`learned.LearnedModel`). Offline and online give the same numbers."""

    needs_actuators: bool            # reads servo current and PWM
    joint_roles: tuple[str, ...]     # the joint columns it reads, of JOINT_ROLES

    def predict_batch(self, joints, current=None, pwm=None):
        """(n, 3) wrenches of a whole recording."""

    def stream(self) -> WrenchStream:
        """A fresh state for estimating one sample at a time."""


class AnalyticalEstimate:
    """The analytical model behind the same interface as a learned one; it has no state."""

    needs_actuators = False
    joint_roles = JOINT_ROLES

    def __init__(self, description: GripperDescription):
        self.model = AnalyticalModel(description)

    def predict_batch(self, joints, current=None, pwm=None):
        return self.model.wrench(joints)

    def stream(self):
        return self

    def step(self, joints, current=None, pwm=None):
        return self.model.wrench(joints)


def make_model(description: GripperDescription, method: str, model_path: str = '') -> WrenchModel:
    if method not in METHODS:
        raise EstimatorError(f'unknown method {method!r}; expected one of {list(METHODS)}')
    if method == 'analytical':
        return AnalyticalEstimate(description)
    if not model_path:
        raise EstimatorError(f'method {method!r} needs model_path: a model file from `phri train`')
    try:
        model = load_model(model_path, description)
    except ModelFileError as exc:
        raise EstimatorError(str(exc)) from exc
    if model.method != method:
        raise EstimatorError(f'{model_path}: a {model.method} model, but method {method!r} was asked for')
    return model


class WrenchEstimator:
    """Validates samples, estimates their wrench and applies the tare offset."""

    def __init__(self, model: WrenchModel, tare_window: int = 10):
        self.model = model
        self.stream = model.stream()
        self.offset = np.zeros(3)
        self.dropped: Counter = Counter()
        self.estimated = 0
        self._recent = deque(maxlen=max(1, int(tare_window)))
        self._columns = [JOINT_ROLES.index(role) for role in model.joint_roles]

    @property
    def needs_actuators(self) -> bool:
        return self.model.needs_actuators

    @property
    def joint_roles(self) -> tuple[str, ...]:
        """The joints the model reads; the others may be absent (NaN)."""
        return self.model.joint_roles

    def valid_rows(self, joints, current=None, pwm=None) -> np.ndarray:
        """Rows of a batch whose inputs are all finite (the actuators only where needed)."""
        valid = np.isfinite(joints[..., self._columns]).all(axis=(-2, -1))
        if self.needs_actuators:
            valid &= np.isfinite(current).all(axis=-1) & np.isfinite(pwm).all(axis=-1)
        return valid

    def estimate_batch(self, joints, current=None, pwm=None):
        """(wrench (n, 3), valid (n,)) for a whole recording; invalid rows are NaN there.

        The invalid rows are left out of the model's input, as the node drops them, and
        the caller counts them by cause: it knows which it could not map.
        """
        joints = np.asarray(joints, dtype=float)
        valid = self.valid_rows(joints, current, pwm)
        wrench = np.full((len(joints), 3), np.nan)
        def valid_rows_of(values):
            return None if values is None else np.asarray(values, float)[valid]

        wrench[valid] = (self.model.predict_batch(joints[valid], valid_rows_of(current), valid_rows_of(pwm))
                         - self.offset)
        self.estimated += int(valid.sum())
        return wrench, valid

    def estimate_one(self, joints, current=None, pwm=None) -> np.ndarray:
        """The wrench [Fx, Fz, Tz] of one (n_fingers, 3) sample; SampleRejected if invalid."""
        if not np.isfinite(joints[:, self._columns]).all():
            raise SampleRejected('non_finite', 'a joint value is NaN or infinite')
        if self.needs_actuators and not (np.isfinite(current).all() and np.isfinite(pwm).all()):
            raise SampleRejected('non_finite', 'a servo current or PWM value is NaN or infinite')
        raw = self.stream.step(joints, current, pwm)
        self._recent.append(raw)
        self.estimated += 1
        return raw - self.offset

    def reject(self, cause: str, count: int = 1):
        self.dropped[cause] += count

    def tare(self) -> np.ndarray:
        """The present grasp becomes the zero: the mean of the latest estimates is the new
        offset, whatever the method. (A learned model also takes its own grasp reference
        for its features, automatically, when a grasp closes: see `features`.)"""
        if not self._recent:
            raise EstimatorError('no sample estimated yet: nothing to tare against')
        self.offset = np.mean(self._recent, axis=0)
        return self.offset
