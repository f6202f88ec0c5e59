"""Stamps as integer nanoseconds, and back to ROS's (sec, nanosec): the one conversion."""

NS_PER_SECOND = 1_000_000_000


def to_ns(sec: int, nanosec: int) -> int:
    return sec * NS_PER_SECOND + nanosec


def stamp_to_ns(stamp) -> int:
    """A stamp (anything with `sec` and `nanosec`: builtin_interfaces/Time) in nanoseconds."""
    return to_ns(stamp.sec, stamp.nanosec)


def split_ns(ns: int) -> tuple[int, int]:
    """(sec, nanosec) of a stamp in nanoseconds, nanosec in [0, 1e9)."""
    sec, nanosec = divmod(int(ns), NS_PER_SECOND)
    return sec, nanosec
