"""Analytical estimate: per sample in the node's one-sample path, and in the batch path.

The one-sample path is what the node runs per joint_states message: map the message's
names onto the layout, validate, estimate, subtract the tare. The batch path is
`WrenchEstimator.estimate_batch` over a whole recording, as `phri estimate` runs it.
Aims: at most 50 µs per sample one at a time, at least 200,000 samples/s in batch.
"""
import numpy as np

from force_estimator.estimator import WrenchEstimator, make_model
from gripper_model.description import load_description
from msg_conventions.joints import JointLayout
from phri_tools.bagio import read_gripper_bag

from .common import best_per_call, write_results

BAG = 'bags/real/interT1'


def main():
    description = load_description('taislab_4f_compliant')
    bag = read_gripper_bag(BAG, 4)
    estimator = WrenchEstimator(make_model(description, 'analytical'))
    layout = JointLayout(4)
    names, flat = list(layout.names), bag.joints[2000].reshape(-1).tolist()

    def node_path():
        estimator.estimate_one(layout.positions(names, flat))
    model_only = best_per_call(lambda: estimator.model.model.wrench(bag.joints[2000]), 20000)
    one = best_per_call(node_path, 20000)

    batch = np.tile(bag.joints, (25, 1, 1))            # ~100,000 samples
    per_batch = best_per_call(lambda: estimator.estimate_batch(batch), 1, repeats=5)
    rate = len(batch) / per_batch
    write_results('analytical', 'Analytical estimator speed', [
        f'Samples from `{BAG}`.', '',
        '| path | figure | aim |', '|---|---|---|',
        f'| one sample, node path (names -> layout -> validate -> estimate -> tare) | {one * 1e6:.1f} µs | ≤ 50 µs |',
        f'| one sample, model only (`AnalyticalModel.wrench`) | {model_only * 1e6:.1f} µs | |',
        f'| batch, `estimate_batch` on {len(batch)} samples | {rate:,.0f} samples/s | ≥ 200,000 /s |',
    ])


if __name__ == '__main__':
    main()
