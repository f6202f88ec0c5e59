"""`contact_forces` (sensor_msgs/JointState) <-> numpy, without rclpy.

One entry per finger and quantity, finger by finger, names from
`names.contact_force_names`: finger{i}_normal, finger{i}_tangential, finger{i}_squeeze;
`effort` holds the values [N]; the other arrays are empty (docs/interface.md).
"""
import numpy as np

from .names import CONTACT_QUANTITIES, contact_force_names


class ContactForcesError(ValueError):
    """A contact_forces message that does not carry this gripper's entries."""


def contact_effort(normal, tangential, squeeze) -> list[float]:
    """The `effort` array of one message, in the order of `contact_force_names`."""
    return np.stack([normal, tangential, squeeze], -1).reshape(-1).tolist()


def contact_arrays(names, effort, n_fingers: int):
    """(normal, tangential, squeeze), each (n_fingers,) [N], of one message; the entries may
    come in any order. ContactForcesError if one is missing, unknown or repeated."""
    expected = contact_force_names(n_fingers)
    names = list(names)
    if sorted(names) != sorted(expected) or len(effort) != len(names):
        raise ContactForcesError(f'contact_forces must carry {list(expected)} with one effort '
                                 f'each; got {names} with {len(effort)} values')
    values = np.asarray(effort, dtype=float)[[names.index(n) for n in expected]]
    return tuple(values.reshape(n_fingers, len(CONTACT_QUANTITIES)).T)
