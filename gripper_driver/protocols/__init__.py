"""Wire protocols the driver speaks, one module each, and the one registry the node picks from.

Each protocol is a `base.WireProtocol`, constructed as `cls(n_fingers, heartbeat_timeout, limits)`.
"""
from .base import Decoded, Parser, ProtocolError, WireProtocol
from .framed import HEARTBEAT_TIMEOUT, PhriFrameV1
from .taislab_v8 import TaislabV8

__all__ = ['Decoded', 'Parser', 'PROTOCOLS', 'ProtocolError', 'WireProtocol', 'make_protocol']

PROTOCOLS = {cls.name: cls for cls in (TaislabV8, PhriFrameV1)}


def make_protocol(name: str, n_fingers: int, heartbeat_timeout: float = HEARTBEAT_TIMEOUT,
                  limits=None) -> WireProtocol:
    """The protocol `name` for a gripper of n_fingers (heartbeat_timeout: phri_frame_v1);
    `limits` (the description's SignalLimits): decoded values beyond them are dropped."""
    if name not in PROTOCOLS:
        raise ProtocolError(f'unknown protocol {name!r}; expected one of {list(PROTOCOLS)}')
    return PROTOCOLS[name](n_fingers, heartbeat_timeout, limits)
