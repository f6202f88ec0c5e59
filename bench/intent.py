"""The live intent (the estimator's `intent` topic) scored against the truth, beside Table 3
of Ballesteros et al. 2020 (binary 99.1 / 98.8 %, four directions 96.3 / 97.7 / 94.0 /
95.9 % for right, up, left, down, continuous 19.2° and 0.22 kgf).

The topic carries `intent_vector(estimate)`: the estimated force in the X-Z plane where it
exceeds 2 N, else zero (docs/interface.md); its quantities are those of Table 3 and 'wants
to move'. Scored here exactly as published (the node's function of its own estimate):

- real recordings (bags/real, nine): the analytical estimate, and the hybrid
  leave-one-recording-out (each recording's figures from a model that never saw it);
- simulated volunteers: the grasp simulator, full realism, a person drawn per seed
  (forearm size, shape and tissue), the 2020 paper's own tasks (cross: 3 right, 3 left,
  2 up, 2 down; circle), six volunteers each, 12 s at 100 Hz; the analytical estimate.

Each: 'wants to move' accuracy over all samples (the truth beyond 2 N against a published
intent), then over the samples where the person pushes (|F_true| beyond the truth
threshold) binary (sign of Fx, where |Fx_true| > 2 N), four-way, and per true direction
(+X, +Z, −X, −Z, Table 3's four), the pushes with no intent published (a miss, wrong in
the binary and four-way scores), the mean angle error (where an intent is published) and
the magnitude error (force_estimator.intent).
"""
from collections import Counter

import numpy as np

from force_estimator.analytical import AnalyticalModel
from force_estimator.estimator import TARE_MAX_SPREAD
from force_estimator.intent import INTENT_THRESHOLD, KGF, intent_scores, intent_vector
from force_estimator.training import cross_validate
from gripper_driver.sim import GraspSimulator, Realism
from gripper_model.description import load_description
from phri_tools.recordings import load_recordings

from .common import REPO, write_results

GRIPPER = load_description('taislab_4f_compliant')
VOLUNTEERS = range(21, 27)
TASKS = ('cross', 'circle')
TARE_WINDOW = 10                      # samples: the node's default tare_window
# The rule's alternatives, chosen leave-one-recording-out: a trailing moving average of the
# wrench (samples at 100 Hz: none, 50 ms, 150 ms as the paper's 3 samples at 20 Hz, 500 ms)
# and the intent threshold [N].
WINDOWS = (1, 5, 15, 50)
THRESHOLDS = (1.0, 1.5, 2.0, 3.0)
HEADER = ['| estimate → intent | wants to move | binary (sign of Fx) | four directions | '
          '+X / +Z / −X / −Z | no intent | angle error | magnitude error | samples pushing |',
          '|---|---|---|---|---|---|---|---|---|']
PAPER = ('| Ballesteros et al. 2020, Table 3 (their 2-finger gripper, 5-fold CV per volunteer) | | '
         '99.1 % (right), 98.8 % (left) | | 96.3 / 97.7 / 94.0 / 95.9 % (right / up / left / down) | | '
         '19.2° | 0.22 kgf (2.2 N) | |')


READING = """\
How ours compares with Table 3. The paper's figures are its own 2-finger gripper, models
cross-validated within each volunteer's tests, a reference of calibrated load cells. Ours:
the 4-finger gripper, the hybrid held out by recording, a reference that is the Panda's
estimate of the external force, which reads 0.4-2.8 N with the grasp still (above), as
much as the weakest pushes counted. Binary (sign of Fx): 89 % over every push beyond 2 N,
99 % over the pushes beyond the reference's rest reading (Table 3: 99 %). Four directions:
44 % over every push, 81 % beyond it (Table 3: 94-98 %), where sideways (±X, 92-93 %) and
out of the palm (+Z, 89 %) come near the paper and into the palm (−Z, 18 %) does not: the
palm carries a push into it and the joints barely feel it (the 2022 paper's unreliable
Fz; docs/simulator.md). Angle error 15.6-21.8° where an intent is published (Table 3:
19.2°); magnitude error 3.0-3.6 N (0.30-0.37 kgf; Table 3: 0.22 kgf). The simulated
volunteers have an exact reference and the analytical estimate: sideways 75-92 %, into
the palm 65-100 %, out of the palm (+Z) 0 %: the analytical Fz (the 2022 paper's sum)
reads a pull out of the grasp as a push into it.

Is the rule right by the paper and the physics?
- The direction: the 90° sector of the estimated force in the X-Z plane, the continuous
  direction θ and magnitude ρ its polar form: the paper's reading, kept.
- The scoring had a fault, fixed: a withheld intent (zero, below the threshold) has no
  direction, but its sector was angle 0's, so it counted as a push along +X, right
  whenever the person pushed that way (four directions 45.3 % then, 44.0 % now); it is
  a miss now, and the misses are counted ('no intent'). The angle error the file showed
  before (88°) was from before zeros were left out of it; the code gives 21.8°.
- The time window: the paper filters its derivative features (3 samples at 20 Hz, 150
  ms), not the force. A trailing mean of the wrench before the threshold, chosen
  leave-one-recording-out from none to 500 ms, picks 150 ms in every fold, and gains
  nothing held out over the same threshold without it (53.0 % both); on the simulated
  volunteers, whose reference has no lag, it costs 5-6 points of the four directions.
  The live intent stays one per wrench, unfiltered (no lag).
- The threshold: the paper classifies every sample; the topic withholds an intent below
  2 N. Chosen leave-one-recording-out, every fold takes the lowest offered, 1 N: held out,
  four directions 44 → 53 %, 'wants to move' 61 → 66 % (the angle error 22 → 26°: weaker
  forces count); on the simulated volunteers the four directions rise too, but in the
  cross task 'wants to move' falls (56 → 45 %): the tared estimate drifts past 1 N while
  the person holds still. A false 'wants to move' can
  move an arm the person means to hold still; a missed one only waits: the default stays
  2 N, and `intent_threshold:=1.0` is the choice for an application that wants the
  direction more than it fears a false start.
- What limits the four directions is the estimate, not the rule: the pushes into the
  palm, and the weak pushes the reference itself cannot tell from rest.""".splitlines()


def simulated(task: str, seed: int):
    sim = GraspSimulator(GRIPPER, task, seed, Realism.full(), duration=12.0, rate_hz=100.0)
    samples = [sim.step(k / 100) for k in range(1200)]
    return np.array([s.joints for s in samples]), np.array([s.true_wrench for s in samples])


def trailing_mean(wrench, window: int):
    """Each sample's mean over it and the window − 1 before it (what a live filter gives)."""
    if window <= 1:
        return wrench
    padded = np.vstack([np.repeat(wrench[:1], window - 1, axis=0), wrench])
    sums = np.cumsum(np.vstack([np.zeros((1, wrench.shape[1])), padded]), axis=0)
    return (sums[window:] - sums[:-window]) / window


def published(estimate, window: int = 1, threshold: float = INTENT_THRESHOLD):
    """What the topic would carry with that window and threshold, as (n, 3) [x, z, 0]."""
    out = np.zeros_like(estimate)
    out[:, :2] = intent_vector(trailing_mean(estimate, window), threshold)
    return out


def wants_to_move(intent, truth) -> float:
    ok = np.isfinite(intent[:, :2]).all(axis=1) & np.isfinite(truth[:, :2]).all(axis=1)
    moving = np.hypot(intent[ok, 0], intent[ok, 1]) > 0
    pushing = np.hypot(truth[ok, 0], truth[ok, 1]) > INTENT_THRESHOLD
    return float(np.mean(moving == pushing))


def row(label: str, intent, truth, truth_threshold: float = INTENT_THRESHOLD) -> str:
    s = intent_scores(intent, truth, truth_threshold)
    directions = ' / '.join(f'{100 * v:.0f}' for v in s.direction_accuracy) + ' %'
    return (f'| {label} | {100 * wants_to_move(intent, truth):.1f} % | {100 * s.binary_accuracy:.1f} % | '
            f'{100 * s.four_way_accuracy:.1f} % | {directions} | {100 * s.undirected:.0f} % | '
            f'{s.angle_error_deg:.1f}° | {s.magnitude_error_n:.2f} N ({s.magnitude_error_n / KGF:.2f} kgf) | '
            f'{s.samples} |')


def rest_reading(recording, model) -> float:
    """|F| of the reference over the first window in which the node's ~/tare would take the
    grasp (every finger in contact, the analytical estimate still within TARE_MAX_SPREAD):
    what the reference reads with the grasp at rest."""
    touching = (recording.joints[:, :, 2] >= GRIPPER.contact_threshold).all(axis=1)
    estimate = model.wrench(recording.joints)
    for end in range(TARE_WINDOW, len(estimate) + 1):
        window = slice(end - TARE_WINDOW, end)
        if touching[window].all() and np.isfinite(estimate[window]).all() \
                and (np.ptp(estimate[window], axis=0) <= TARE_MAX_SPREAD).all():
            return float(np.hypot(*np.nanmean(recording.truth[window, :2], axis=0)))
    return np.nan


def objective(estimate, truth, window, threshold) -> float:
    """What the leave-one-out choice maximises: 'wants to move' and four-way, equally."""
    intent = published(estimate, window, threshold)
    return 0.5 * (wants_to_move(intent, truth) + intent_scores(intent, truth).four_way_accuracy)


def chosen_rule(recordings, held_out: dict):
    """Per recording, (window, threshold) chosen on the other eight; the intent it publishes."""
    grid = [(w, t) for w in WINDOWS for t in THRESHOLDS]
    intents, choices = {}, {}
    for r in recordings:
        others = [o for o in recordings if o is not r]
        est = np.vstack([held_out[o.name] for o in others])
        truth = np.vstack([o.truth for o in others])
        best = max(grid, key=lambda p: objective(est, truth, *p))
        choices[r.name], intents[r.name] = best, published(held_out[r.name], *best)
    return intents, choices


def main():
    model = AnalyticalModel(GRIPPER)
    recordings = load_recordings(sorted((REPO / 'bags' / 'real').glob('*/')), GRIPPER)
    truth = np.vstack([r.truth for r in recordings])
    analytical = np.vstack([model.wrench(r.joints) for r in recordings])
    held_out, _ = cross_validate(recordings, GRIPPER, 'hybrid')
    hybrid = np.vstack([held_out[r.name] for r in recordings])
    rest = {r.name: rest_reading(r, model) for r in recordings}
    clear = INTENT_THRESHOLD + max(rest.values())
    pushes = [r.name for r in recordings if r.name[-2] in 'YZ']
    pushing = np.concatenate([np.full(len(r.truth), r.name in pushes) for r in recordings])
    chosen, choices = chosen_rule(recordings, held_out)
    rule = np.vstack([chosen[r.name] for r in recordings])
    n = len(recordings)
    lines = HEADER + [
        PAPER,
        row(f'real recordings ({n}), analytical', published(analytical), truth),
        row(f'real recordings ({n}), hybrid held out', published(hybrid), truth),
        row(f'real recordings, the pushes ({len(pushes)}: interY, interZ, complY), hybrid held out',
            published(hybrid[pushing]), truth[pushing]),
        row(f'real recordings ({n}), hybrid held out, pushes beyond {clear:.1f} N', published(hybrid), truth, clear),
        row(f'real recordings ({n}), hybrid held out, window and threshold chosen on the other eight', rule, truth),
        row(f'real recordings ({n}), hybrid held out, no window, threshold 1 N', published(hybrid, 1, 1.0), truth),
    ]
    common = Counter(choices.values()).most_common(1)[0][0]
    common_label = f'{10 * common[0]} ms / {common[1]:g} N' if common[0] > 1 else f'no window / {common[1]:g} N'
    for task in TASKS:
        runs = [simulated(task, seed) for seed in VOLUNTEERS]
        estimate = np.vstack([model.wrench(j) for j, _ in runs])
        truth_sim = np.vstack([t for _, t in runs])
        lines.append(row(f'simulated volunteers ({len(runs)}), {task}, analytical', published(estimate), truth_sim))
        # ~/tare once the grasp has settled (the profile's first second is force-free): the
        # estimator's offset, as the 2020 paper takes its offsets at grasp
        tared = np.vstack([model.wrench(j) - model.wrench(j[50:60]).mean(0) for j, _ in runs])
        lines.append(row(f'simulated volunteers ({len(runs)}), {task}, analytical, tared at grasp',
                         published(tared), truth_sim))
        lines.append(row(f'same, the rule the real recordings chose ({common_label})',
                         published(tared, *common), truth_sim))
        lines.append(row('same, no window, threshold 1 N', published(tared, 1, 1.0), truth_sim))
    picked = sorted({f'{10 * w} ms / {t:g} N' if w > 1 else f'none / {t:g} N' for w, t in choices.values()})
    lines += ['', 'The reference at rest (|F| of the Panda\'s external-force estimate over the first window',
              'the node\'s ~/tare would take, the grasp still): ' + ', '.join(
                  f'{name} {value:.1f} N' for name, value in rest.items()) + '.',
              f'"Pushes beyond {clear:.1f} N": beyond the intent threshold over the largest of these.',
              'Window (trailing mean) and threshold chosen per recording on the other eight, from '
              f'windows {", ".join(f"{10 * w} ms" if w > 1 else "none" for w in WINDOWS)} and thresholds '
              f'{", ".join(f"{t:g} N" for t in THRESHOLDS)}: chosen {"; ".join(picked)}.', ''] + READING
    write_results('intent', 'The live intent topic against the truth (Table 3 of Ballesteros et al. 2020)',
                  [__doc__.split('\n\n', 1)[1].strip(), ''] + lines)


if __name__ == '__main__':
    main()
