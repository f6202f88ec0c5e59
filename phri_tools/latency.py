"""End-to-end latency of the chain: which line written to the serial port a twist comes from.

The driver stamps a sample with the time its read returned minus the wire time (10 bits a
byte at the baud rate) of the sample and of the bytes after it in that read, so a sample's
stamp is never earlier than its line's write time minus the line's own wire time. Every
message derived from the sample carries that stamp. Going through the stamps from the last
to the first, each gets the latest line that fits and is earlier than the line given to the
stamp after it: a burst of lines read at once (stamps spread back over their wire times)
still maps one to one.
"""
import numpy as np


def wire_ns(line_lengths, baud: int) -> np.ndarray:
    """Wire time of each line [ns]: 10 bits a byte (8N1) at `baud`."""
    return np.asarray(line_lengths, dtype=np.int64) * int(round(10e9 / baud))


def match_lines(sent_ns, wire, stamps_ns) -> np.ndarray:
    """Line index of each stamp (ascending), -1 where no line fits (stamped before any)."""
    earliest = np.asarray(sent_ns, dtype=np.int64) - np.asarray(wire, dtype=np.int64)
    stamps = np.asarray(stamps_ns, dtype=np.int64)
    index = np.full(len(stamps), -1)
    cap = len(earliest)
    candidates = np.searchsorted(earliest, stamps, side='right') - 1
    for k in range(len(stamps) - 1, -1, -1):
        i = min(int(candidates[k]), cap - 1)
        if i < 0:
            break
        index[k] = cap = i
    return index


def latency_ms(sent_ns, wire, arrivals) -> tuple[np.ndarray, np.ndarray]:
    """(line index, arrival - write [ms]) of each matched (arrival ns, stamp ns) pair."""
    arrivals = np.asarray(sorted(arrivals, key=lambda a: a[1]), dtype=np.int64).reshape(-1, 2)
    index = match_lines(sent_ns, wire, arrivals[:, 1])
    ok = index >= 0
    return index[ok], (arrivals[ok, 0] - np.asarray(sent_ns)[index[ok]]) / 1e6
