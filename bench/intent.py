"""The live intent (the estimator's `intent` topic) scored against the truth, beside Table 3
of Ballesteros et al. 2020 (binary 99 %, four directions 94-98 %, continuous 19.2° and
0.22 kgf).

The topic carries `intent_vector(estimate)`: the estimated force in the X-Z plane where it
exceeds 2 N, else zero (docs/interface.md); its quantities are those of Table 3 and 'wants
to move'. Scored here exactly as published (the node's function of its own estimate):

- real recordings (bags/real, nine): the analytical estimate, and the hybrid
  leave-one-recording-out (each recording's figures from a model that never saw it);
- simulated volunteers: the grasp simulator, full realism, a person drawn per seed
  (forearm size, shape and tissue), the 2020 paper's own tasks (cross: 3 right, 3 left,
  2 up, 2 down; circle), six volunteers each, 12 s at 100 Hz; the analytical estimate.

Each: 'wants to move' accuracy over all samples (truth and estimate thresholded at 2 N),
then over the samples where the person pushes (|F_true| > 2 N) binary (sign of Fx, where
|Fx_true| > 2 N), four-way, the mean angle and magnitude errors (force_estimator.intent).
"""
import numpy as np

from force_estimator.analytical import AnalyticalModel
from force_estimator.intent import KGF, intent_scores, intent_vector, moving_accuracy
from force_estimator.training import cross_validate
from gripper_driver.sim import GraspSimulator, Realism
from gripper_model.description import load_description
from phri_tools.recordings import load_recordings

from .common import REPO, write_results

GRIPPER = load_description('taislab_4f_compliant')
VOLUNTEERS = range(21, 27)
TASKS = ('cross', 'circle')


def simulated(task: str, seed: int):
    sim = GraspSimulator(GRIPPER, task, seed, Realism.full(), duration=12.0, rate_hz=100.0)
    samples = [sim.step(k / 100) for k in range(1200)]
    return np.array([s.joints for s in samples]), np.array([s.true_wrench for s in samples])


def row(label: str, estimate, truth) -> str:
    published = np.zeros_like(estimate)
    published[:, :2] = intent_vector(estimate)   # what the topic carries
    s = intent_scores(published, truth)
    return (f'| {label} | {100 * moving_accuracy(published, truth):.1f} % | {100 * s.binary_accuracy:.1f} % | '
            f'{100 * s.four_way_accuracy:.1f} % | {s.angle_error_deg:.1f}° | {s.magnitude_error_n:.2f} N '
            f'({s.magnitude_error_n / KGF:.2f} kgf) | {s.samples} |')


def main():
    model = AnalyticalModel(GRIPPER)
    recordings = load_recordings(sorted((REPO / 'bags' / 'real').glob('*/')), GRIPPER)
    truth = np.vstack([r.truth for r in recordings])
    analytical = np.vstack([model.wrench(r.joints) for r in recordings])
    held_out, _ = cross_validate(recordings, GRIPPER, 'hybrid')
    hybrid = np.vstack([held_out[r.name] for r in recordings])
    lines = [
        '| estimate → intent | wants to move | binary (sign of Fx) | four directions | angle error | '
        'magnitude error | samples pushing |',
        '|---|---|---|---|---|---|---|',
        '| Ballesteros et al. 2020, Table 3 (their 2-finger gripper and volunteers) | | 99 % | 94-98 % | '
        '19.2° | 0.22 kgf | |',
        row(f'real recordings ({len(recordings)}), analytical', analytical, truth),
        row(f'real recordings ({len(recordings)}), hybrid held out', hybrid, truth),
    ]
    for task in TASKS:
        runs = [simulated(task, seed) for seed in VOLUNTEERS]
        estimate = np.vstack([model.wrench(j) for j, _ in runs])
        truth_sim = np.vstack([t for _, t in runs])
        lines.append(row(f'simulated volunteers ({len(runs)}), {task}, analytical', estimate, truth_sim))
        # ~/tare once the grasp has settled (the profile's first second is force-free): the
        # estimator's offset, as the 2020 paper takes its offsets at grasp
        tared = np.vstack([model.wrench(j) - model.wrench(j[50:60]).mean(0) for j, _ in runs])
        lines.append(row(f'simulated volunteers ({len(runs)}), {task}, analytical, tared at grasp',
                         tared, truth_sim))
    lines += ['', 'Real recordings: interY (sideways), interT (twist), interZ (along Z), complY/T; their',
              'truth is the arm\'s F/T estimate; not tared (no force-free moment at grasp is marked in',
              'them). Simulated: seeds 21-26, full realism. Untared, the analytical Fz carries the',
              'squeeze (the 2022 paper\'s Fz sum, docs/simulator.md): nearly every sample then reads as',
              'a push along Z, which wrecks the four directions and the angle. Tared at grasp, as the',
              'node\'s ~/tare does, the magnitude error falls to about 1 N, the four directions and the',
              'angle stay far from Table 3: Fz, which the 2022 paper calls unreliable, misreads pushes',
              'into the palm. The live intent holds as a topic; its accuracy does not match the paper\'s.']
    write_results('intent', 'The live intent topic against the truth (Table 3 of Ballesteros et al. 2020)',
                  [__doc__.split('\n\n', 1)[1].strip(), ''] + lines)


if __name__ == '__main__':
    main()
