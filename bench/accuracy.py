"""Accuracy of the analytical estimate on the real recordings, against the authors' baseline.

Per bag, on the axis it exercises: RMSE against ground truth (ours, the authors'), their
ratio, and the correlation of ours with theirs; then two diagnostics of where the two
implementations differ:
- `Tz gain`: least-squares factor from our torque to the authors' (their live estimator's
  pair distance D divided by the published D = 0.080 m);
- `S1 as tension`: the RMSE ratio had the return spring been read as a tension spring
  pulling P2 toward O1 (equivalent to negating its stiffness in the model's formula).
"""
import dataclasses

import numpy as np

from force_estimator.analytical import AnalyticalModel
from gripper_model.description import load_description
from msg_conventions import names
from phri_tools.metrics import axis_metrics
from phri_tools.offline import estimate_bag

from .common import write_results

EXERCISED = {'interY1': 0, 'interY2': 0, 'interT1': 2, 'interT2': 2, 'interT3': 2,
             'interZ1': 1, 'interZ2': 1, 'complY1': 0, 'complT1': 2}
AXES = ('Fx [N]', 'Fz [N]', 'Tz [N·m]')


def main():
    description = load_description('taislab_4f_compliant')
    spring = description.return_spring
    tension = AnalyticalModel(dataclasses.replace(
        description, return_spring=dataclasses.replace(spring, stiffness=-spring.stiffness)))
    lines = ['| bag | axis | RMSE ours | RMSE authors | ratio | r(ours, authors) | r(ours, truth) '
             '| Tz gain authors/ours | ratio with S1 as tension |',
             '|---|---|---|---|---|---|---|---|---|']
    for bag_name, axis in EXERCISED.items():
        result = estimate_bag(f'bags/real/{bag_name}', description)
        truth = result.bag.wrench_at_samples(names.bag_topic(names.GROUND_TRUTH_WRENCH))
        baseline = result.bag.wrench_at_samples(names.bag_topic(names.BASELINE_WRENCH))
        ours = axis_metrics(result.wrench[:, axis], truth[:, axis])
        theirs = axis_metrics(baseline[:, axis], truth[:, axis])
        tz = result.wrench[:, 2]
        gain = float(np.dot(tz, baseline[:, 2]) / np.dot(tz, tz))
        alt = axis_metrics(tension.wrench(result.bag.joints)[:, axis], truth[:, axis])
        lines.append(
            f'| {bag_name} | {AXES[axis]} | {ours.rmse:.3f} | {theirs.rmse:.3f} | '
            f'{ours.rmse / theirs.rmse:.2f} | '
            f'{axis_metrics(result.wrench[:, axis], baseline[:, axis]).correlation:.4f} | '
            f'{ours.correlation:.3f} | {gain:.4f} | {alt.rmse / theirs.rmse:.2f} |')
    write_results('accuracy', 'Analytical estimate on the real recordings', lines)


if __name__ == '__main__':
    main()
