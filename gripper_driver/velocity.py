"""Joint velocities from quantised encoders: a causal moving average of discrete differences.

Ballesteros et al. (2020) differentiate θa and θ2 by discrete differences over the sample
time and smooth them with a moving average of size 3. With d_k = (x_k − x_{k−1}) /
(t_k − t_{k−1}), the velocity at sample k is the mean of the last `window` differences
(fewer at the start of a segment). One encoder count (0.088° on a 12-bit servo) over 10 ms
is 0.15 rad/s of one-step-difference noise; the window of 3 divides that quantisation step
by 3 while delaying the estimate by one sample.

A segment ends when the time step is not positive or longer than `max_gap` (a lost link,
a device restart): differencing across it would invent a velocity.
"""
import numpy as np

from msg_conventions.params import load_spec

# The driver's velocity_window and velocity_max_gap (gripper_driver/parameters.yaml).
WINDOW, MAX_GAP = (load_spec('gripper_driver').default(name) for name in ('velocity_window', 'velocity_max_gap'))


class VelocityFilter:
    """Online form: one sample at a time."""

    def __init__(self, window: int = WINDOW, max_gap: float = MAX_GAP):
        if window < 1:
            raise ValueError(f'window must be >= 1, got {window}')
        self.window = window
        self.max_gap = max_gap
        self.reset()

    def reset(self):
        self._t = None
        self._x = None
        self._differences: list[np.ndarray] = []

    def update(self, t: float, x) -> np.ndarray | None:
        """Velocity at this sample, or None at the first sample of a segment."""
        x = np.asarray(x, dtype=float)
        if self._t is not None and 0.0 < t - self._t <= self.max_gap:
            self._differences.append((x - self._x) / (t - self._t))
            if len(self._differences) > self.window:
                self._differences.pop(0)
        else:
            self._differences.clear()
        self._t, self._x = t, x
        if not self._differences:
            return None
        return sum(self._differences) / len(self._differences)


def filtered_velocity(t, x, window: int = WINDOW, max_gap: float = MAX_GAP) -> np.ndarray:
    """Offline form on a whole recording: t (n,), x (n, ...) -> (n, ...), NaN where the
    online filter returns None. Bit-for-bit the numbers of VelocityFilter, sample by sample
    (the differences are summed oldest first, as the online filter does)."""
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    n = len(t)
    out = np.full(x.shape, np.nan)
    if n < 2:
        return out
    dt = np.diff(t)
    step_ok = (dt > 0) & (dt <= max_gap)
    shape = (-1,) + (1,) * (x.ndim - 1)
    with np.errstate(divide='ignore', invalid='ignore'):
        ending_at = np.concatenate([np.full((1,) + x.shape[1:], np.nan),
                                    np.diff(x, axis=0) / dt.reshape(shape)])
    # number of usable differences at sample k: consecutive good steps ending at k, capped
    index = np.arange(n)
    starts_segment = np.concatenate([[True], ~step_ok])
    run = index - np.maximum.accumulate(np.where(starts_segment, index, 0))
    count = np.minimum(run, window)
    for m in range(1, window + 1):
        k = np.flatnonzero(count == m)
        total = ending_at[k - m + 1]
        for i in range(1, m):
            total = total + ending_at[k - m + 1 + i]
        out[k] = total / m
    return out
