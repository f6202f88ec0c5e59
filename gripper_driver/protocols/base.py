"""What every wire protocol provides, said as `typing.Protocol`s, and what it decodes to.

No I/O happens in a protocol: it turns bytes into values and values into bytes; the serial
link (gripper_driver.link) does the reading and writing.
"""
from dataclasses import dataclass
from typing import Protocol

import numpy as np


class ProtocolError(ValueError):
    """A protocol asked for something it cannot do (wrong finger count, unknown command mode)."""


@dataclass(frozen=True)
class Decoded:
    """One sample as decoded from the wire, before it gets a host stamp.

    end_offset  index, within the data passed to that feed() call, just past the sample's
                last byte; n_bytes the sample's length on the wire (the serial link derives
                the time the sample left the device from both).
    status      device status byte, or None when the protocol has none.
    """

    joints: np.ndarray
    current: np.ndarray | None
    pwm: np.ndarray | None
    device_time: float | None
    end_offset: int
    n_bytes: int
    status: int | None = None


class Parser(Protocol):
    """Incremental decoder of one byte stream."""

    def feed(self, data: bytes) -> list[Decoded]:
        """Every complete sample in the bytes so far; partial input is kept for the next call."""

    def reset(self) -> None:
        """Forget partial input and sequence state (after a reconnect)."""

    @property
    def dropped(self) -> dict[str, int]:
        """Input dropped so far, by cause."""


class WireProtocol(Protocol):
    """A device protocol: the parser for its stream and the bytes of its commands."""

    name: str
    default_baud: int
    nominal_period: float              # s between samples
    sample_bytes: int                  # bytes of the longest sample on the wire (sets the least baud)
    keepalive_period: float | None     # s between keepalives; None if the device needs none

    def parser(self) -> Parser: ...
    def close_pwm(self, duty) -> bytes: ...        # one duty ratio, or one per finger
    def close_current(self, amps: float) -> bytes: ...
    def open(self, duty: float) -> bytes: ...
    def relax(self) -> bytes: ...
    def keepalive(self) -> bytes | None: ...
    def describe_status(self, status: int | None) -> str: ...
