"""`phri evaluate --cv`: analytical, learned and hybrid side by side, leave-one-recording-out.

Every learned figure is on a recording its model never saw. Prints, per axis, RMSE and MAE
pooled over all held-out samples and per recording, with the authors' baseline where the
bags have it; the user-intent table (2020 paper, Table 3) of every estimate; and with
`--importance` the permutation feature importance on the held-out recordings (Table 2).
"""
import numpy as np

from force_estimator.analytical import AnalyticalModel
from force_estimator.training import cross_validate, permutation_importance
from gripper_model.description import load_description
from msg_conventions.names import WRENCH_AXES, WRENCH_UNITS

from .metrics import INTENT_HEADING, axis_metrics, intent_line
from .progress import Progress
from .recordings import load_recordings
from .reference import reference_from_args


def _pooled(estimates: dict, recordings) -> tuple[np.ndarray, np.ndarray]:
    est = np.vstack([estimates[r.name] for r in recordings])
    truth = np.vstack([r.truth for r in recordings])
    return est, truth


def run_cross_validation(args) -> int:
    description = load_description(args.gripper)
    methods = [m.strip() for m in args.methods.split(',') if m.strip()]
    learned = [m for m in methods if m != 'analytical']
    n = len(args.bags)
    with Progress('phri evaluate --cv', n * (1 + len(learned) * (2 if args.importance else 1))) as bar:
        recordings = load_recordings(args.bags, description, reference_from_args(args), report=print,
                                     progress=bar.part(n, 'reading'))
        estimates, models = {}, {}
        for method in methods:
            if method == 'analytical':
                model = AnalyticalModel(description)
                estimates[method] = {r.name: model.wrench(r.joints) for r in recordings}
            else:
                predictions, folds = cross_validate(recordings, description, method, args.regressor,
                                                    args.seed, progress=bar.part(n, method))
                label = f'{method} ({next(iter(folds.values())).training["regressor"]})'
                estimates[label], models[label] = predictions, folds
        gains = {}
        if args.importance:
            for label, folds in models.items():
                step = bar.part(n, 'importance')
                gains[label] = []
                for k, r in enumerate(recordings):
                    gains[label].append(permutation_importance(folds[r.name], [r], args.seed))
                    step(k + 1, n)
    if all(r.baseline is not None for r in recordings):
        estimates['baseline (authors)'] = {r.name: r.baseline for r in recordings}
    _print_errors(estimates, recordings, description)
    for label, per_recording in gains.items():
        _print_importance(label, per_recording)
    return 0


def _print_errors(estimates: dict, recordings, description):
    print(f'leave-one-recording-out over {len(recordings)} recordings of {description.name}')
    print(f'\n{"pooled, held-out":<26}' + ''.join(f'{a + " RMSE":>16}{"MAE":>9}' for a in WRENCH_AXES))
    for label, per_recording in estimates.items():
        est, truth = _pooled(per_recording, recordings)
        cells = [axis_metrics(est[:, i], truth[:, i]) for i in range(3)]
        print(f'{label:<26}' + ''.join(f'{m.rmse:>12.3f} {WRENCH_UNITS[a]:<3}{m.mae:>9.3f}'
                                         for a, m in zip(WRENCH_AXES, cells)))

    width = max(len(r.name) for r in recordings) + 2
    print(f'\n{"RMSE per recording":<{width + 9}}' + ''.join(f'{label[:22]:>24}' for label in estimates))
    for r in recordings:
        for i, axis in enumerate(WRENCH_AXES):
            row = ''.join(f'{axis_metrics(estimates[label][r.name][:, i], r.truth[:, i]).rmse:>24.3f}'
                          for label in estimates)
            print(f'{r.name:<{width}}{axis:<9}{row}')

    print(f'\n{INTENT_HEADING}')
    for label, per_recording in estimates.items():
        print(intent_line(label, *_pooled(per_recording, recordings)))


def _print_importance(label: str, gains: list[dict]):
    names = list(gains[0])
    mean = {n: np.mean([g[n] for g in gains], axis=0) for n in names}
    # The four that matter most to each axis, in the order of the axis they matter to.
    top = []
    for k in range(len(WRENCH_AXES)):
        top += [n for n in sorted(names, key=lambda n: -mean[n][k])[:4] if n not in top]
    print(f'\npermutation importance, {label}: RMSE increase on held-out recordings '
          '(the top four per axis)')
    width = max(len(n) for n in top) + 2
    print(f'{"feature":<{width}}' + ''.join(f'{a:>12}' for a in WRENCH_AXES))
    for n in top:
        print(f'{n:<{width}}' + ''.join(f'{v:>12.4f}' for v in mean[n]))
