"""A frozen sensor: values bit-identical for longer than a real sensor ever holds them.

A live encoder has noise and the grasped forearm moves: in the nine real recordings the
joint vector never repeats exactly for more than 0.29 s while the gripper streams (a single
repeat, 10 ms, during the grasps; up to 0.29 s at a recording's end), so FROZEN_AFTER
(0.5 s) is beyond any of them. A stuck sensor, a firmware that resends its last line or a
driver that republishes a stale buffer gives the same bytes over and over; downstream that
would be a constant wrench, and a constant wrench outside the deadband moves the arm for as
long as it lasts. Pure Python: the caller passes the sample's time in seconds.
"""
from __future__ import annotations

import numpy as np

FROZEN_AFTER = 0.5   # [s]


class FrozenSignal:
    """Tracks one stream of sample vectors; `update` says whether it is frozen now."""

    def __init__(self, after: float = FROZEN_AFTER):
        self.after = after
        self.reset()

    def reset(self):
        self._bytes: bytes | None = None
        self._since: float | None = None
        self.held_for = 0.0          # [s] the present value has been held, as of the last update
        self.frozen = False

    def update(self, values, time_s: float) -> bool:
        """The stream's next sample at `time_s` [s]: True while the same bytes have been
        seen for longer than `after`."""
        raw = np.ascontiguousarray(values, dtype=float).tobytes()
        if raw != self._bytes or self._since is None or time_s < self._since:
            self._bytes, self._since = raw, time_s
        self.held_for = time_s - self._since
        self.frozen = self.held_for > self.after
        return self.frozen
