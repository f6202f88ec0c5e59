"""Filters on the estimator's outputs (the wrench and the contact forces), one column per
quantity. Pure numpy, no rclpy.

    none            the raw per-sample estimate (the default)
    moving_average  the mean of the latest `window` samples
    kalman          a random-walk Kalman filter per column: the quantity x drifts as white
                    noise of intensity q [unit²/s] (dx = w dt, E[w²] = q), each sample
                    measures it with white noise of variance r [unit²]; the time between
                    samples comes from their stamps, so the filter is the same at 100 and
                    at 500 Hz

The noises are those of the real recordings, fitted by `fit_random_walk` (docs/filter.md):
r is the estimate's variance while the grasp is still, q the slope of the estimate's
variogram between 50 and 200 ms (its white noise cancels in the slope).

Every filter runs on the model's output before the tare offset (the offset is subtracted
after), so a tare moves the output by the offset at once and adds no transient. A sample
that is dropped is not fed in; after more than RESET_GAP without a sample, or a stamp that
goes back, the filter forgets its state and starts again from the next sample (what it
held is older than anything the controller would follow).

`step` (one sample, online) and `batch` (a whole recording, offline) give the same numbers
bit for bit: the moving average is a difference of running sums both ways, the Kalman
filter the same recursion (a recursion over time, run once per sample offline too).
"""
from collections import deque

import numpy as np

from msg_conventions.names import MAX_INPUT_AGE
from msg_conventions.params import load_spec

FILTERS = ('none', 'moving_average', 'kalman')
RESET_GAP = MAX_INPUT_AGE   # [s] the controllers' max_input_age; a longer gap resets the filter
MAX_WINDOW = int(load_spec('force_estimator')['filter_window'].bounds[1])   # [samples]


class FilterError(ValueError):
    """A filter the estimator cannot run with (unknown kind, bad window or noises)."""


def _resets(stamps_ns) -> np.ndarray:
    """Per sample (valid ones only): True where the filter starts again before it."""
    stamps_ns = np.asarray(stamps_ns, dtype=np.int64)
    gap = np.diff(stamps_ns, prepend=stamps_ns[:1])
    starts = (gap < 0) | (gap > RESET_GAP * 1e9)
    if len(starts):
        starts[0] = True
    return starts


class _Gap:
    """The online side of `_resets`: whether this sample starts the filter again."""

    def __init__(self):
        self.last = None

    def restart(self, stamp_ns: int) -> bool:
        previous, self.last = self.last, int(stamp_ns)
        return previous is None or not 0 <= self.last - previous <= RESET_GAP * 1e9

    def forget(self):
        self.last = None


class NoFilter:
    kind = 'none'

    def step(self, value, stamp_ns=None):
        return np.asarray(value, dtype=float)

    def batch(self, values, stamps_ns=None, valid=None):
        return np.asarray(values, dtype=float)

    def reset(self):
        pass


class MovingAverage:
    """The mean of the latest `window` samples (fewer just after a start)."""

    kind = 'moving_average'

    def __init__(self, window: int):
        if not 1 <= int(window) <= MAX_WINDOW:
            raise FilterError(f'filter window must be 1 to {MAX_WINDOW} samples, got {window}')
        self.window = int(window)
        self.reset()

    def reset(self):
        self._gap = _Gap()
        self._sums = deque(maxlen=self.window + 1)    # running sums, the oldest first

    def step(self, value, stamp_ns):
        value = np.asarray(value, dtype=float)
        if self._gap.restart(stamp_ns):
            self._sums.clear()
        total = value if not self._sums else self._sums[-1] + value
        self._sums.append(total)
        if len(self._sums) <= self.window:
            return total / len(self._sums)
        return (total - self._sums[0]) / self.window

    def batch(self, values, stamps_ns, valid=None):
        """(n, k) filtered values; rows not `valid` are NaN and not fed in."""
        values = np.asarray(values, dtype=float)
        out = np.full(values.shape, np.nan)
        rows = np.flatnonzero(np.ones(len(values), bool) if valid is None else valid)
        stamps = np.asarray(stamps_ns, dtype=np.int64)[rows]
        starts = np.flatnonzero(_resets(stamps))
        if len(rows) and not self._gap.restart(stamps[0]):
            starts = starts[1:]                 # the first stretch continues the online state
        for begin, end in zip([0, *starts], [*starts, len(rows)]):
            if begin == end:
                continue
            if begin in starts:
                self._sums.clear()
            out[rows[begin:end]] = self._stretch(values[rows[begin:end]])
        if len(rows):
            self._gap.last = int(stamps[-1])
        return out

    def _stretch(self, values):
        """Samples without a restart among them, after the running sums held: `step`'s numbers."""
        held = np.array(self._sums).reshape(-1, values.shape[1])
        first = values[:1] + held[-1] if len(held) else values[:1]
        history = np.vstack([held, np.cumsum(np.vstack([first, values[1:]]), axis=0)])
        index = np.arange(len(held), len(history))
        count = np.minimum(index + 1, self.window + 1)[:, None]     # sums held, this one included
        full = (history[index] - history[np.maximum(index - self.window, 0)]) / self.window
        self._sums.clear()
        self._sums.extend(history[-(self.window + 1):])
        return np.where(count <= self.window, history[index] / np.minimum(count, self.window), full)


class RandomWalkKalman:
    """Per column the random-walk Kalman filter: predict P += q dt, update with gain
    K = P / (P + r). The first sample after a start is taken as it is (P = r)."""

    kind = 'kalman'

    def __init__(self, process_noise, measurement_noise):
        self.q = np.asarray(process_noise, dtype=float)
        self.r = np.asarray(measurement_noise, dtype=float)
        if self.q.shape != self.r.shape or not (np.isfinite(self.q).all() and np.isfinite(self.r).all()) \
                or (self.q <= 0).any() or (self.r <= 0).any():
            raise FilterError('the Kalman filter needs one positive, finite process and measurement '
                              f'noise per column, got q {self.q.tolist()}, r {self.r.tolist()}')
        self.reset()

    def reset(self):
        self._gap = _Gap()
        self._x = self._p = None
        self._last = None

    def step(self, value, stamp_ns):
        value = np.asarray(value, dtype=float)
        if self._gap.restart(stamp_ns):
            self._x, self._p = value.copy(), self.r.copy()
        else:
            predicted = self._p + self.q * ((stamp_ns - self._last) * 1e-9)
            gain = predicted / (predicted + self.r)
            self._x = self._x + gain * (value - self._x)
            self._p = (1.0 - gain) * predicted
        self._last = int(stamp_ns)
        return self._x.copy()

    def batch(self, values, stamps_ns, valid=None):
        """(n, k) filtered values; rows not `valid` are NaN and not fed in."""
        values = np.asarray(values, dtype=float)
        out = np.full(values.shape, np.nan)
        stamps = np.asarray(stamps_ns, dtype=np.int64)
        for row in np.flatnonzero(np.ones(len(values), bool) if valid is None else valid):
            out[row] = self.step(values[row], int(stamps[row]))
        return out


def make_filter(kind: str, window: int = 1, noise=None):
    """A fresh filter: `window` for the moving average, `noise` = (q, r) for the Kalman."""
    if kind not in FILTERS:
        raise FilterError(f'unknown filter {kind!r}; expected one of {list(FILTERS)}')
    if kind == 'moving_average':
        return MovingAverage(window)
    if kind == 'kalman':
        if noise is None:
            raise FilterError('the Kalman filter needs the noises fitted for this gripper '
                              '(force_estimator.filters.KALMAN_NOISE); there are none')
        return RandomWalkKalman(*noise)
    return NoFilter()


# ------------------------------------------------------------------ the noises, from recordings
STILL_WINDOW = 50                    # samples (0.5 s at 100 Hz) of a still grasp, for r
STILL_SPREAD = (1.0, 1.0, 0.05)      # Fx, Fz [N], Tz [N m]: still as ~/tare takes it
VARIOGRAM_LAGS = (0.05, 0.2)         # s: the variogram's slope between these lags is q


def still_samples(wrench, window: int = STILL_WINDOW, spread=STILL_SPREAD) -> np.ndarray:
    """(n,) int: the number of the still window each sample lies in, -1 outside one.
    Consecutive windows of `window` samples whose raw wrench (n, 3) is finite, not the
    open hand's zero, and spreads at most `spread` per axis (as ~/tare wants it)."""
    wrench = np.asarray(wrench, dtype=float)
    n = len(wrench) // window * window
    blocks = wrench[:n].reshape(-1, window, wrench.shape[1])
    finite = np.isfinite(blocks).all(axis=(1, 2))
    safe = np.where(np.isfinite(blocks), blocks, 0.0)
    still = finite & (np.ptp(safe, axis=1) <= np.asarray(spread)).all(axis=1) & (safe != 0).any(axis=(1, 2))
    label = np.where(still, np.arange(len(blocks)), -1)
    return np.concatenate([np.repeat(label, window), np.full(len(wrench) - n, -1)])


def fit_random_walk(recordings) -> tuple[np.ndarray, np.ndarray]:
    """(q [unit²/s], r [unit²]) per column from recordings [(values (n, k), stamps_ns (n,),
    still (n,) from `still_samples`)], pooled: r the median variance within the still
    windows (where a column is not held at zero), q the slope of the mean squared change
    over VARIOGRAM_LAGS (for a random walk plus white noise it is q τ + 2 r, so the slope
    between two lags is q, whatever r)."""
    variances, slopes, weights = [], [], []
    for values, stamps, still in recordings:
        values, still = np.asarray(values, dtype=float), np.asarray(still)
        for label in np.unique(still[still >= 0]):
            window = values[still == label]
            # A column held at zero in a window (a pad without load, clipped) shows no noise.
            variances.append(np.where((window != 0).all(axis=0), window.var(axis=0), np.nan))
        period = float(np.median(np.diff(np.asarray(stamps, dtype=np.int64)))) * 1e-9
        short, long = (max(1, round(lag / period)) for lag in VARIOGRAM_LAGS)
        msd = [np.nanmean((values[lag:] - values[:-lag]) ** 2, axis=0) for lag in (short, long)]
        slopes.append((msd[1] - msd[0]) / ((long - short) * period))
        weights.append(len(values))
    measured = np.isfinite(variances).any(axis=0) if variances else np.zeros(1, bool)
    if not measured.all():
        raise FilterError('no still grasp in the recordings for every column: nothing to take the '
                          'measurement noise from')
    return np.average(slopes, axis=0, weights=weights), np.nanmedian(variances, axis=0)


# The noises of the 4-finger compliant gripper's nine real recordings, fitted by
# `fit_random_walk` on all of them (`python -m bench.filter` prints the fit and scores it
# leave-one-recording-out): the wrench's [Fx, Fz, Tz] and, per finger, the contact forces'
# [normal, tangential, squeeze] (analytical model). q [unit²/s], r [unit²].
KALMAN_NOISE = {
    'taislab_4f_compliant': {
        'wrench': ((28.17, 5.399, 0.06337), (7.649e-3, 3.193e-3, 1.809e-5)),
        'contact': ((1.175, 10.64, 6.372), (1.416e-3, 4.424e-3, 4.030e-3)),
    },
}


def output_filters(gripper: str, n_fingers: int, kind: str, window: int = 1):
    """(wrench filter, contact-forces filter) of one kind for a gripper: the same window, or
    each quantity's own noises (the contact forces' per finger, columns normal, tangential,
    squeeze of every finger in turn as `ContactForces` gives them)."""
    if kind != 'kalman':
        return make_filter(kind, window), make_filter(kind, window)
    if gripper not in KALMAN_NOISE:
        raise FilterError(f'no Kalman noises fitted for gripper {gripper!r} (only for '
                          f'{sorted(KALMAN_NOISE)}); fit them on its recordings: docs/filter.md')
    noise = KALMAN_NOISE[gripper]
    per_finger = tuple(np.repeat(np.asarray(v, dtype=float), n_fingers) for v in noise['contact'])
    return make_filter(kind, noise=noise['wrench']), make_filter(kind, noise=per_finger)
