"""Recordings for training and evaluation: gripper bags read into `training.Recording`s."""
from pathlib import Path

from force_estimator.training import Recording, TrainingError
from gripper_model.description import GripperDescription
from msg_conventions import names

from .bagio import read_gripper_bag


def load_recordings(paths, description: GripperDescription) -> list[Recording]:
    """One Recording per bag: joints, actuators, ground truth and the authors' baseline
    paired to the joint samples by stamp."""
    truth_topic = names.bag_topic(names.GROUND_TRUTH_WRENCH)
    out = []
    for path in paths:
        bag = read_gripper_bag(path, description.n_fingers, description.name)
        truth = bag.wrench_at_samples(truth_topic)
        if truth is None:
            raise TrainingError(f'{path}: no {truth_topic} to learn from')
        out.append(Recording(Path(path).name, bag.joints, bag.actuator_current, bag.actuator_pwm,
                             truth, bag.wrench_at_samples(names.bag_topic(names.BASELINE_WRENCH)),
                             bag.stamps_ns))
    return out
