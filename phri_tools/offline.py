"""Offline estimation of a whole bag, exactly as the force_estimator node would publish it."""
from collections import Counter
from dataclasses import dataclass

import numpy as np

from force_estimator.estimator import WrenchEstimator, make_model
from force_estimator.filters import output_filters
from gripper_model.description import GripperDescription
from msg_conventions import names

from .bagio import WRENCH_TYPE, BagError, GripperBag, copy_with_topic, read_gripper_bag, wrench_cdr


@dataclass
class BagEstimate:
    bag: GripperBag
    wrench: np.ndarray      # (n, 3), NaN where the sample was dropped
    valid: np.ndarray       # (n,) bool: a wrench was produced for this sample
    dropped: Counter


def estimate_bag(path, description: GripperDescription, method: str = 'analytical',
                 model_path: str = '', output_filter: str = 'none', filter_window: int = 1) -> BagEstimate:
    """The node's interaction_wrench over a bag, its `filter` (and `filter_window`) included."""
    wrench_filter, _ = output_filters(description.name, description.n_fingers, output_filter, filter_window)
    bag = read_gripper_bag(path, description.n_fingers, description.name)
    estimator = WrenchEstimator(make_model(description, method, model_path), output_filter=wrench_filter)
    if estimator.needs_actuators and (bag.actuator_current is None or bag.actuator_pwm is None):
        raise BagError(f'{path}: the model needs servo current and PWM, and the bag has no '
                       f'{names.bag_topic(names.ACTUATOR_CURRENT)} / {names.bag_topic(names.ACTUATOR_PWM)}')
    wrench, valid = estimator.estimate_batch(bag.joints, bag.actuator_current, bag.actuator_pwm,
                                             counted=bag.unmapped, stamps_ns=bag.stamps_ns)
    return BagEstimate(bag, wrench, valid, Counter(bag.rejected) + estimator.dropped)


def write_estimate(result: BagEstimate, in_path, out_path, frame_id: str = names.DEFAULT_FRAME) -> int:
    """OUT_BAG = IN_BAG + /gripper/interaction_wrench, one message per valid sample.

    Each wrench is logged at its joint_states message's log time, so a replay delivers it
    where the node would have published it.
    """
    bag = result.bag
    messages = [
        (int(bag.log_times_ns[i]), wrench_cdr(int(bag.stamps_ns[i]), frame_id, *result.wrench[i]))
        for i in np.flatnonzero(result.valid)
    ]
    return copy_with_topic(in_path, out_path, names.bag_topic(names.INTERACTION_WRENCH),
                           WRENCH_TYPE, messages)

