"""Exact-stamp pairing of `joint_states` with `actuator_current` / `actuator_pwm`.

The driver stamps every message derived from one sample with that sample's stamp, so
messages belong together exactly when their stamps are equal (integer nanoseconds).
"""
from collections import OrderedDict

import numpy as np


class StampPairer:
    """Online pairing of several streams by exact stamp.

    `add(stream, stamp_ns, item)` returns the complete tuple (in stream order) when the
    last member of a stamp arrives, else None. At most `max_pending` incomplete stamps
    are kept; older ones are evicted and counted in `evicted`. When a stamp completes, the
    incomplete ones older than it are given up: the newest sample is the one that counts
    (a consumer behind takes the newest of each stream, not always of the same sample).
    Those that held the first stream's part are counted in `superseded`.
    """

    def __init__(self, streams, max_pending: int = 50):
        self.streams = tuple(streams)
        self._slot = {name: i for i, name in enumerate(self.streams)}
        self.max_pending = max_pending
        self._pending: OrderedDict[int, list] = OrderedDict()
        self.evicted = 0
        self.superseded = 0

    def add(self, stream: str, stamp_ns: int, item):
        if len(self.streams) == 1:
            return (item,)
        slots = self._pending.get(stamp_ns)
        if slots is None:
            slots = [None] * len(self.streams)
            self._pending[stamp_ns] = slots
            while len(self._pending) > self.max_pending:
                self._pending.popitem(last=False)
                self.evicted += 1
        slots[self._slot[stream]] = item
        if all(s is not None for s in slots):
            del self._pending[stamp_ns]
            for older in [s for s in self._pending if s < stamp_ns]:
                self.superseded += self._pending.pop(older)[0] is not None
            return tuple(slots)
        return None


def pair_indices(reference_ns: np.ndarray, other_ns: np.ndarray) -> np.ndarray:
    """For each reference stamp, the index of the equal stamp in `other_ns`, or -1."""
    reference_ns = np.asarray(reference_ns, dtype=np.int64)
    other_ns = np.asarray(other_ns, dtype=np.int64)
    order = np.argsort(other_ns, kind='stable')
    sorted_other = other_ns[order]
    pos = np.searchsorted(sorted_other, reference_ns)
    pos_clipped = np.minimum(pos, max(len(sorted_other) - 1, 0))
    if len(sorted_other) == 0:
        return np.full(len(reference_ns), -1, dtype=np.intp)
    found = sorted_other[pos_clipped] == reference_ns
    return np.where(found, order[pos_clipped], -1).astype(np.intp)


def values_at(reference_ns: np.ndarray, other_ns: np.ndarray, values: np.ndarray) -> np.ndarray:
    """The rows of `values` (stamped `other_ns`) at each reference stamp; NaN where none."""
    values = np.asarray(values, dtype=float)
    index = pair_indices(reference_ns, other_ns)
    out = np.full((len(index),) + values.shape[1:], np.nan)
    out[index >= 0] = values[index[index >= 0]]
    return out
