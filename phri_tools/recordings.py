"""Recordings for training and evaluation: gripper bags read into `training.Recording`s."""
from pathlib import Path

from force_estimator.training import Recording, TrainingError
from gripper_model.description import GripperDescription
from msg_conventions import names

from .bagio import BagError, read_gripper_bag
from .reference import Reference, reference_at_samples


def load_recordings(paths, description: GripperDescription, reference: Reference = Reference(),
                    report=None, progress=None) -> list[Recording]:
    """One Recording per bag: joints, actuators, the reference wrench (`reference`: from any
    topic and frame, moved into gripper_link and resampled onto the joint samples) and the
    authors' baseline paired to the joint samples by stamp. `report(line)` hears, per bag,
    what was done to its reference; `progress(done, total)` counts the bags."""
    out = []
    for i, path in enumerate(paths):
        bag = read_gripper_bag(path, description.n_fingers, description.name)
        try:
            truth, done = reference_at_samples(path, bag.stamps_ns, reference)
        except BagError as exc:
            raise TrainingError(str(exc)) from exc
        if report:
            report(f'{path}: {done.line()}')
        out.append(Recording(Path(path).name, bag.joints, bag.actuator_current, bag.actuator_pwm,
                             truth, bag.wrench_at_samples(names.bag_topic(names.BASELINE_WRENCH)),
                             bag.stamps_ns))
        if progress:
            progress(i + 1, len(paths))
    return out
