"""The estimator core shared by the node and `phri estimate`: model choice, sample
validation with drop counting, and the tare. No rclpy.

Offline, `estimate_batch` runs the model once over a whole recording; online,
`estimate_one` runs its stream one sample at a time. Both give the same numbers, the
output filter's (filters.py) included: it runs on the model's output, before the tare.
"""
from collections import Counter, deque
from typing import Protocol

import numpy as np

from gripper_model.description import GripperDescription, SignalLimits
from msg_conventions.names import JOINT_ROLES
from msg_conventions.params import load_spec

from .analytical import AnalyticalModel
from .filters import NoFilter
from .learned import ModelFileError, load_model

METHODS = ('analytical', 'learned', 'hybrid')
# Why a sample is dropped (the counters' keys in /diagnostics and in the tools' reports).
NON_FINITE, OUT_OF_RANGE, NON_FINITE_ESTIMATE = 'non_finite', 'out_of_range', 'non_finite_estimate'
# ~/tare refuses a grasp that is not still: the peak-to-peak of the estimate over the tare
# window beyond this (Fx, Fz [N], Tz [N m]). In the real recordings, during grasps, ten
# samples spread 0.3 N, 0.2 N and 0.014 N m (medians): about three times that.
TARE_MAX_SPREAD = np.array([1.0, 1.0, 0.05])
# ... and an offset beyond this: a tare under a push would move the zero, and with it every
# force limit downstream, by the push (the controller's 60 N stop would become 100 N raw
# after a tare under 40 N). Within it, a limit moves by at most 10 N / 0.5 N m.
TARE_MAX_OFFSET = np.array([10.0, 10.0, 0.5])


class EstimatorError(ValueError):
    """A configuration the estimator cannot run with (method, model file, gripper)."""


class SampleRejected(ValueError):
    """One sample that must not reach the output; `cause` names why, for the counters."""

    def __init__(self, cause: str, detail: str = ''):
        super().__init__(f'{cause}: {detail}' if detail else cause)
        self.cause = cause


def input_causes(joints, current, pwm, columns, limits: SignalLimits | None, needs_actuators: bool) -> np.ndarray:
    """Per sample of (..., n_fingers, 3): '' when the model may read it, else why it must be
    dropped: NON_FINITE (a NaN or infinity among the values it reads) or OUT_OF_RANGE (a
    value outside the gripper's physical limits, e.g. a corrupt 1e308 rad)."""
    joints = np.asarray(joints, dtype=float)
    finite = np.isfinite(joints[..., columns]).all(axis=(-2, -1))
    within = limits.joints_within(joints, columns) if limits else np.ones_like(finite)
    if needs_actuators:
        current, pwm = np.asarray(current, dtype=float), np.asarray(pwm, dtype=float)
        finite &= np.isfinite(current).all(axis=-1) & np.isfinite(pwm).all(axis=-1)
        if limits:
            within &= limits.actuators_within(current, pwm)
    return np.where(~finite, NON_FINITE, np.where(within, '', OUT_OF_RANGE))


def out_of_range_detail(joints, limits: SignalLimits, columns) -> str:
    """Which joint of a sample lies outside its range, for the log and last_error."""
    low, high = limits.joint_bounds()
    for finger, row in enumerate(np.asarray(joints, dtype=float)):
        for column in columns:
            if not low[column] <= row[column] <= high[column]:
                return (f'finger{finger + 1}_{JOINT_ROLES[column]}_joint = {row[column]:.4g} rad, outside '
                        f'its physical range [{low[column]:g}, {high[column]:g}]')
    return f'servo current or PWM outside [{limits.current[0]:g}, {limits.current[1]:g}] A / ' \
           f'[{limits.pwm[0]:g}, {limits.pwm[1]:g}]'


class WrenchStream(Protocol):
    """A model's state for one stream of samples."""

    def step(self, joints, current=None, pwm=None):
        """The (3,) wrench of one sample (joints (n_fingers, len(joint_roles)))."""


class WrenchModel(Protocol):
    """What the estimator runs: the analytical model (`AnalyticalEstimate`) or a model file
    (`learned.LearnedModel`). Offline and online give the same numbers."""

    needs_actuators: bool            # reads servo current and PWM
    joint_roles: tuple[str, ...]     # the joint columns it reads, of JOINT_ROLES
    description: GripperDescription  # the gripper it was made for (its limits among others)

    def predict_batch(self, joints, current=None, pwm=None):
        """(n, 3) wrenches of a whole recording."""

    def stream(self) -> WrenchStream:
        """A fresh state for estimating one sample at a time."""


class AnalyticalEstimate:
    """The analytical model behind the same interface as a learned one; it has no state."""

    needs_actuators = False
    joint_roles = JOINT_ROLES

    def __init__(self, description: GripperDescription):
        self.description = description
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


TARE_WINDOW = load_spec('force_estimator').default('tare_window')   # the node's default


class WrenchEstimator:
    """Validates samples, estimates their wrench, filters it and applies the tare offset."""

    def __init__(self, model: WrenchModel, tare_window: int = TARE_WINDOW, contact_threshold: float | None = None,
                 output_filter=None):
        self.model = model
        self.filter = output_filter or NoFilter()
        self.contact_threshold = contact_threshold   # [rad] of the distal joint; None: unknown
        self.stream = model.stream()
        self.offset = np.zeros(3)
        self.dropped: Counter = Counter()
        self.estimated = 0
        self._recent = deque(maxlen=max(1, int(tare_window)))
        self._columns = [JOINT_ROLES.index(role) for role in model.joint_roles]
        self.limits = model.description.limits
        low, high = self.limits.joint_bounds()
        self._low, self._high = low[self._columns], high[self._columns]

    @property
    def needs_actuators(self) -> bool:
        return self.model.needs_actuators

    @property
    def joint_roles(self) -> tuple[str, ...]:
        """The joints the model reads; the others may be absent (NaN)."""
        return self.model.joint_roles

    def _plausible(self, joints, current, pwm) -> bool:
        """One sample's fast path: every value within its limits (a NaN is not)."""
        values = joints[:, self._columns]
        ok = bool((values >= self._low).all() and (values <= self._high).all())
        if ok and self.needs_actuators:
            limits = self.limits
            ok = bool((current >= limits.current[0]).all() and (current <= limits.current[1]).all()
                      and (pwm >= limits.pwm[0]).all() and (pwm <= limits.pwm[1]).all())
        return ok

    def row_causes(self, joints, current=None, pwm=None) -> np.ndarray:
        """Per sample: '' if usable, else the cause it is dropped for (see `input_causes`)."""
        return input_causes(joints, current, pwm, self._columns, self.limits, self.needs_actuators)

    def valid_rows(self, joints, current=None, pwm=None) -> np.ndarray:
        """Rows of a batch whose inputs are all finite and physically possible."""
        return self.row_causes(joints, current, pwm) == ''

    def _check_stamps(self, stamps_ns):
        if stamps_ns is None and self.filter.kind != 'none':
            raise EstimatorError(f'the {self.filter.kind} filter needs each sample\'s stamp')

    def estimate_batch(self, joints, current=None, pwm=None, counted=None, stamps_ns=None):
        """(wrench (n, 3), valid (n,)) for a whole recording; invalid rows are NaN there.

        The invalid rows are left out of the model's input (and the filter's), as the node
        drops them, and counted in `dropped` by cause, but for the `counted` rows (bool (n,)):
        the caller dropped and counted those already (joints it could not map). `stamps_ns`
        (n,): the samples' stamps, which a filter needs.
        """
        self._check_stamps(stamps_ns)
        joints = np.asarray(joints, dtype=float)
        causes = self.row_causes(joints, current, pwm)
        valid = causes == ''
        wrench = np.full((len(joints), 3), np.nan)

        def valid_rows_of(values):
            return None if values is None else np.asarray(values, float)[valid]

        wrench[valid] = self.model.predict_batch(joints[valid], valid_rows_of(current), valid_rows_of(pwm))
        bad_output = valid & ~np.isfinite(wrench).all(axis=1)
        causes[bad_output], wrench[bad_output] = NON_FINITE_ESTIMATE, np.nan
        valid &= ~bad_output
        wrench = self.filter.batch(wrench, stamps_ns, valid) - self.offset
        uncounted = ~valid if counted is None else ~valid & ~np.asarray(counted, bool)
        self.dropped.update(Counter(causes[uncounted].tolist()))
        self.estimated += int(valid.sum())
        return wrench, valid

    def estimate_one(self, joints, current=None, pwm=None, stamp_ns=None) -> np.ndarray:
        """The wrench [Fx, Fz, Tz] of one (n_fingers, 3) sample taken at `stamp_ns` (which a
        filter needs); SampleRejected if invalid."""
        cause = '' if self._plausible(joints, current, pwm) else str(self.row_causes(joints, current, pwm))
        if cause == NON_FINITE:
            raise SampleRejected(NON_FINITE, 'a joint, servo current or PWM value is NaN or infinite')
        if cause == OUT_OF_RANGE:
            raise SampleRejected(OUT_OF_RANGE, out_of_range_detail(joints, self.limits, self._columns))
        raw = self.stream.step(joints, current, pwm)
        if not np.isfinite(raw).all():
            raise SampleRejected(NON_FINITE_ESTIMATE, 'the model gave a non-finite wrench')
        self._recent.append(raw)
        self.estimated += 1
        if stamp_ns is None:
            self._check_stamps(stamp_ns)
        return self.filter.step(raw, stamp_ns) - self.offset

    def reject(self, cause: str, count: int = 1):
        self.dropped[cause] += count

    def grasping(self, joints) -> bool:
        """Whether any finger touches the limb (its distal joint at or past the contact
        threshold); True when the model does not read the distal joint (cannot tell)."""
        if self.contact_threshold is None or 'distal' not in self.joint_roles:
            return True
        distal = np.asarray(joints, float)[:, self.joint_roles.index('distal')]
        return bool(np.any(distal >= self.contact_threshold))

    def tare(self, grasping: bool = True) -> np.ndarray:
        """The present grasp becomes the zero: the mean of the latest estimates is the new
        offset, whatever the method (a learned model also takes its own grasp reference for
        its features, automatically, when a grasp closes: see `features`). Refused, with
        the reason, with the hand open, before the window is full, when the grasp is not still
        (TARE_MAX_SPREAD) or when the offset would exceed TARE_MAX_OFFSET."""
        if not self._recent:
            raise EstimatorError('no sample estimated yet: nothing to tare against')
        if not grasping:
            raise EstimatorError('refused: the hand is open (no finger touches the limb): nothing to tare')
        if len(self._recent) < self._recent.maxlen:
            raise EstimatorError(f'refused: {len(self._recent)} of the {self._recent.maxlen} samples '
                                 'of the tare window so far')
        window = np.array(self._recent)
        spread = np.ptp(window, axis=0)
        if np.any(spread > TARE_MAX_SPREAD):
            raise EstimatorError(
                f'refused: the grasp is not still (spread Fx {spread[0]:.2f} N, Fz {spread[1]:.2f} N, '
                f'Tz {spread[2]:.3f} N·m over the window; at most {TARE_MAX_SPREAD[0]:g} N, '
                f'{TARE_MAX_SPREAD[1]:g} N, {TARE_MAX_SPREAD[2]:g} N·m)')
        offset = window.mean(axis=0)
        if np.any(np.abs(offset) > TARE_MAX_OFFSET):
            raise EstimatorError(
                f'refused: the offset (Fx {offset[0]:.1f} N, Fz {offset[1]:.1f} N, Tz {offset[2]:.2f} N·m) '
                f'exceeds {TARE_MAX_OFFSET[0]:g} N / {TARE_MAX_OFFSET[2]:g} N·m: a tare under a push '
                'would shift every force limit by it')
        self.offset = offset
        return self.offset
