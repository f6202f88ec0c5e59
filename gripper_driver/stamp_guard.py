"""Sample stamps that advance, and are never made up.

A sample's stamp is the node's clock at its first byte: the clock reading after the read,
less the time its trailing bytes took on the wire (`link`), or the clock when the simulator
took it. Two things can put it at or before the last stamp:

- the estimate fell behind the last one while the clock itself moved on (bytes that came in
  a burst faster than the baud rate): the sample lies between the last stamp and the clock
  reading, and takes the middle of that interval (counted, reported);
- the clock reads no later than the last stamp: it stepped back (an NTP or manual step).
  Any stamp would have to be invented (earlier versions took 1 ns after the last, so a
  second's step turned into samples 1 ns apart and a controller whose time stood still).
  The sample is not published: a fault, counted and reported as an ERROR, until the clock
  passes the last stamp again.
"""
from __future__ import annotations

CLOCK_WENT_BACK = 'clock_went_back'
STAMP_CLAMPED = 'stamp_clamped'


class StampGuard:

    def __init__(self):
        self.last: int | None = None
        self.clock_went_back = 0      # samples not published
        self.clamped = 0              # samples stamped mid-interval

    def stamp(self, estimate_ns: int, clock_ns: int) -> int | None:
        """The stamp of a sample estimated at `estimate_ns` with the clock at `clock_ns`
        (>= the estimate), or None when the clock went back (not a sample to publish)."""
        last = self.last
        if last is not None and clock_ns <= last:
            self.clock_went_back += 1
            return None
        stamp = int(estimate_ns)
        if last is not None and stamp <= last:
            self.clamped += 1
            stamp = max(last + 1, (last + int(clock_ns)) // 2)
        self.last = stamp
        return stamp
