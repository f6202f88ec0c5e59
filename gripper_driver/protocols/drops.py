"""Counting what a parser throws away, by cause."""
import time

# Causes that a healthy link also shows: the partial sample at the start of every (re)open.
BENIGN = frozenset({'partial_first_line', 'partial_first_frame'})


class DropCounter:
    """Counts dropped input by cause and keeps the latest reason, for diagnostics."""

    def __init__(self):
        self.counts: dict[str, int] = {}
        self.last_error = ''
        self.last_error_time = -float('inf')    # time.monotonic() of last_error

    def drop(self, cause: str, detail: str, n: int = 1):
        self.counts[cause] = self.counts.get(cause, 0) + n
        self.last_error = f'{cause}: {detail}'
        self.last_error_time = time.monotonic()

    @property
    def total(self) -> int:
        return sum(self.counts.values())

    @property
    def faults(self) -> int:
        """Drops that point at a problem (all but the BENIGN causes)."""
        return sum(n for cause, n in dict(self.counts).items() if cause not in BENIGN)
