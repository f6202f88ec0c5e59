"""The estimator's output filters compared on the real recordings, leave-one-recording-out.

For each of the nine recordings: the Kalman filter's noises are fitted on the other eight
(`force_estimator.filters.fit_random_walk`), and the moving average's window is the one
with the least mean squared error under that same fitted model (a random walk plus white
noise); both, with two fixed windows and no filter, then run over the held-out recording
(the analytical estimate, offline, `estimate_bag`). Figures per filter and axis:

- noise: the output's standard deviation within the still windows of the held-out
  recording (0.5 s in which the raw estimate spreads no more than ~/tare allows), median;
- lag: the delay that best aligns the output with the ground truth (cross-correlation
  peak, interpolated between samples) on the axis each recording exercises, and the
  filter's own delay (a step's 50 % crossing at 100 Hz) beside it;
- RMSE against the ground truth.

Then the contact forces' noise at rest with each filter, and the cost per sample.
"""
import glob
import time
from pathlib import Path

import numpy as np

from force_estimator.analytical import AnalyticalModel
from force_estimator.contact_forces import ContactForces
from force_estimator.estimator import WrenchEstimator, make_model
from force_estimator.filters import (
    KALMAN_NOISE,
    fit_random_walk,
    make_filter,
    output_filters,
    still_samples,
)
from gripper_model.description import load_description
from msg_conventions.joints import JointLayout
from phri_tools.offline import estimate_bag

from .common import best_per_call, write_results

GRIPPER = 'taislab_4f_compliant'
AXES = ('Fx', 'Fz', 'Tz')
UNITS = ('N', 'N', 'N·m')
FIXED_WINDOWS = (5, 10)
PERIOD = 0.01                 # s: the recordings' sample period
MAX_LAG = 50                  # samples searched each way for the cross-correlation peak


def exercised_axis(name: str) -> int:
    return 2 if 'T' in name[-2:] else (1 if 'Z' in name else 0)


def best_window(q, r, longest: int = 100) -> int:
    """The moving average's window with the least summed relative MSE under the model: per
    axis r/N (noise) + q T (N-1)(2N-1)/(6N) (a random walk's mean over N samples against its
    latest value)."""
    n = np.arange(1, longest + 1)[:, None]
    mse = r / n + q * PERIOD * (n - 1) * (2 * n - 1) / (6 * n)
    return int(n[np.argmin((mse / r).sum(axis=1)), 0])


def step_delay(make) -> np.ndarray:
    """Per axis, the time [ms] a filter's output takes to cross half a unit step at 100 Hz."""
    f = make()
    stamps = np.arange(400) * int(PERIOD * 1e9)
    values = np.zeros((400, 3))
    values[200:] = 1.0
    out = f.batch(values, stamps)[200:]
    return np.array([np.argmax(out[:, a] >= 0.5) * PERIOD * 1e3 for a in range(3)])


def xcorr_lag(output, truth) -> float:
    """The delay [ms] of `output` behind `truth` at the cross-correlation peak (parabolic)."""
    ok = np.isfinite(output) & np.isfinite(truth)
    o, t = output[ok] - output[ok].mean(), truth[ok] - truth[ok].mean()
    lags = np.arange(-MAX_LAG, MAX_LAG + 1)
    c = np.array([np.dot(o[max(0, k):len(o) + min(0, k)], t[max(0, -k):len(t) - max(0, k)]) for k in lags])
    i = int(np.argmax(c))
    shift = 0.0
    if 0 < i < len(c) - 1:
        shift = 0.5 * (c[i - 1] - c[i + 1]) / (c[i - 1] - 2 * c[i] + c[i + 1])
    return (lags[i] + shift) * PERIOD * 1e3


def rest_noise(values, still) -> np.ndarray:
    labels = np.unique(still[still >= 0])
    return np.median([values[still == label].std(axis=0) for label in labels], axis=0)


def main():
    description = load_description(GRIPPER)
    contacts_model = AnalyticalModel(description)
    recordings = {}
    for path in sorted(glob.glob('bags/real/*/')):
        result = estimate_bag(path, description)
        bag = result.bag
        still = still_samples(result.wrench)
        normal, tangential, squeeze = ContactForces(contacts_model).batch(bag.joints)
        recordings[Path(path).name] = dict(
            bag=bag, raw=result.wrench, still=still, truth=bag.wrench_at_samples('/gripper/ground_truth/wrench'),
            contacts=np.hstack([normal, tangential, squeeze]))

    rows, summary, lag_none = [], {}, {}
    for held, rec in recordings.items():
        others = [(r['raw'], r['bag'].stamps_ns, r['still']) for name, r in recordings.items() if name != held]
        q, r = fit_random_walk(others)
        window = best_window(q, r)
        filters = {'none': lambda: make_filter('none'),
                   f'moving_average {window} (fitted)': lambda w=window: make_filter('moving_average', w),
                   **{f'moving_average {w}': (lambda w=w: make_filter('moving_average', w)) for w in FIXED_WINDOWS},
                   'kalman (fitted)': lambda q=q, r=r: make_filter('kalman', noise=(q, r))}
        axis = exercised_axis(held)
        for label, make in filters.items():
            out = make().batch(rec['raw'], rec['bag'].stamps_ns, np.isfinite(rec['raw']).all(axis=1))
            ok = np.isfinite(out).all(axis=1) & np.isfinite(rec['truth']).all(axis=1)
            rmse = np.sqrt(np.mean((out[ok] - rec['truth'][ok]) ** 2, axis=0))
            noise = rest_noise(out, rec['still'])
            lag = xcorr_lag(out[:, axis], rec['truth'][:, axis])
            key = label.split(' (')[0] if 'fitted' not in label else label.split(' ')[0] + ' (fitted)'
            lag_none.setdefault(held, lag)
            summary.setdefault(key, []).append((noise, rmse, lag, lag - lag_none[held], step_delay(make)))
            rows.append(f'| {held} | {label} | ' + ' / '.join(f'{v:.4f}' for v in noise) + ' | '
                        + ' / '.join(f'{v:.3f}' for v in rmse) + f' | {AXES[axis]} {lag:+.1f} |')
        rows.append(f'| {held} | fitted on the others: q {np.array2string(q, precision=3)}, '
                    f'r {np.array2string(r, precision=3)}, window {window} | | | |')

    table = ['| filter | noise at rest Fx / Fz / Tz | RMSE Fx / Fz / Tz | lag behind the truth, exercised axis '
             '| lag added to none\'s | own step delay Fx / Fz / Tz |', '|---|---|---|---|---|---|']
    base_noise = np.mean([s[0] for s in summary['none']], axis=0)
    for key, values in summary.items():
        noise = np.mean([v[0] for v in values], axis=0)
        rmse = np.mean([v[1] for v in values], axis=0)
        lag = np.mean([v[2] for v in values])
        added = np.mean([v[3] for v in values])
        delay = np.mean([v[4] for v in values], axis=0)
        table.append(f'| {key} | ' + ' / '.join(f'{v:.4f}' for v in noise)
                     + f' ({np.mean(noise / base_noise):.0%} of none) | ' + ' / '.join(f'{v:.3f}' for v in rmse)
                     + f' | {lag:+.1f} ms | {added:+.1f} ms | ' + ' / '.join(f'{v:.0f}' for v in delay) + ' ms |')

    # The contact forces (all nine recordings, the shipped noises) and the cost per sample.
    contact_rows = ['| filter | noise at rest normal / tangential / squeeze, mean over fingers [N] |', '|---|---|']
    for kind in ('none', 'moving_average', 'kalman'):
        noises = []
        for rec in recordings.values():
            _, contact_filter = output_filters(GRIPPER, 4, kind, FIXED_WINDOWS[0])
            contacts = ContactForces(contacts_model, output_filter=contact_filter)
            out = contacts.batch(rec['bag'].joints, rec['bag'].stamps_ns)
            noises.append(rest_noise(np.hstack(out), rec['still']).reshape(3, 4))
        noise = np.mean(noises, axis=(0, 2))
        label = kind if kind != 'moving_average' else f'moving_average {FIXED_WINDOWS[0]}'
        contact_rows.append(f'| {label} | ' + ' / '.join(f'{v:.4f}' for v in noise) + ' |')

    cost = ['| path | none | moving_average 5 | kalman |', '|---|---|---|---|']
    bag = recordings['interT1']['bag']
    layout = JointLayout(4)
    names, flat = list(layout.names), bag.joints[2000].reshape(-1).tolist()
    filter_only, node_path = [], []
    for kind in ('none', 'moving_average', 'kalman'):
        wrench_filter, _ = output_filters(GRIPPER, 4, kind, FIXED_WINDOWS[0])
        clock = iter(range(10**12, 10**13, 10**7))
        value = np.array([1.0, 2.0, 0.1])
        filter_only.append(best_per_call(lambda f=wrench_filter, c=clock: f.step(value, next(c)), 20000))
        estimator = WrenchEstimator(make_model(description, 'analytical'), output_filter=wrench_filter)
        node_path.append(best_per_call(
            lambda e=estimator, c=clock: e.estimate_one(layout.positions(names, flat), stamp_ns=next(c)), 20000))
    cost.append('| the filter alone, one wrench | ' + ' | '.join(f'{t * 1e6:.1f} µs' for t in filter_only) + ' |')
    cost.append('| one sample, node path (names -> layout -> validate -> estimate -> filter -> tare) | '
                + ' | '.join(f'{t * 1e6:.1f} µs' for t in node_path) + ' |')
    raw, stamps = recordings['interT2']['raw'], recordings['interT2']['bag'].stamps_ns
    start = time.perf_counter()
    make_filter('kalman', noise=KALMAN_NOISE[GRIPPER]['wrench']).batch(raw, stamps)
    whole = time.perf_counter() - start

    shipped = KALMAN_NOISE[GRIPPER]['wrench']
    write_results('filter', 'Output filters on the real recordings, leave-one-recording-out', [
        'Analytical estimate, offline (`estimate_bag`, the node\'s numbers). Noise at rest: median '
        'standard deviation in the held-out recording\'s still 0.5 s windows; lag: the delay of the '
        'output behind the ground truth at the cross-correlation peak on the axis the recording '
        'exercises (the estimate\'s own lag against the arm\'s sensor included: compare the rows); '
        'own step delay: a unit step\'s 50 % crossing through the filter alone at 100 Hz. '
        'Means over the nine held-out recordings:', '',
        *table, '',
        'Per recording (noise at rest, RMSE: Fx / Fz / Tz; lag on the exercised axis [ms]):', '',
        '| held out | filter | noise at rest | RMSE | lag |', '|---|---|---|---|---|', *rows, '',
        'Contact forces (`contact_forces`, analytical, all nine recordings, the shipped noises), '
        'noise at rest over the same windows, zeros of fingers out of contact included:', '',
        *contact_rows, '',
        f'Shipped Kalman noises (fitted on all nine): q {shipped[0]}, r {shipped[1]}.', '',
        'Cost per sample (one wrench of three components; the contact forces\' filter runs as '
        'well in the node, 12 columns, about the same again):', '', *cost, '',
        f'The Kalman filter over a whole recording offline (interT2, {len(raw)} wrenches): {whole * 1e3:.0f} ms.'])


if __name__ == '__main__':
    main()
