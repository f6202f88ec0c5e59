"""Counting what a parser throws away, by cause, and checking decoded values are physical."""
import time

import numpy as np

# Causes that a healthy link also shows: the partial sample at the start of every (re)open.
BENIGN = frozenset({'partial_first_line', 'partial_first_frame'})


class DropCounter:
    """Counts dropped input by cause and keeps the latest reason, for diagnostics.

    `on_first(cause, detail)`, when set (by the serial link, to log), is called the first
    time each cause occurs: a cause is logged once, then only counted.
    """

    def __init__(self):
        self.counts: dict[str, int] = {}
        self.last_error = ''
        self.last_error_time = -float('inf')    # time.monotonic() of last_error
        self.on_first = None

    def drop(self, cause: str, detail: str, n: int = 1):
        first = cause not in self.counts
        self.counts[cause] = self.counts.get(cause, 0) + n
        self.last_error = f'{cause}: {detail}'
        self.last_error_time = time.monotonic()
        if first and self.on_first is not None:
            self.on_first(cause, detail)

    @property
    def total(self) -> int:
        return sum(self.counts.values())

    @property
    def faults(self) -> int:
        """Drops that point at a problem (all but the BENIGN causes)."""
        return sum(n for cause, n in dict(self.counts).items() if cause not in BENIGN)


def implausible(limits, joints, current=None, pwm=None) -> str:
    """'' if every decoded value lies within the description's physical limits (a NaN, a
    joint the gripper does not measure, is left to the node), else what does not."""
    if limits is None:
        return ''
    low, high = limits.joint_bounds()
    joints = np.asarray(joints, dtype=float)
    bad = np.isfinite(joints) & ((joints < low) | (joints > high))
    if bad.any():
        finger, column = np.argwhere(bad)[0]
        return (f'finger {finger + 1} joint {column} = {joints[finger, column]:.4g} rad outside '
                f'[{low[column]:g}, {high[column]:g}]')
    for name, values, (lo, hi), unit in (('current', current, limits.current, 'A'),
                                         ('PWM', pwm, limits.pwm, '')):
        if values is not None and not ((values >= lo) & (values <= hi)).all():
            return f'{name} {np.asarray(values).tolist()} outside [{lo:g}, {hi:g}] {unit}'.rstrip()
    return ''
