"""One-sample inference of the learned models: our numpy arrays against scikit-learn's
`predict` on the same fitted model, in the same run; and the hybrid as the node runs it.

Models are fitted here on the real recordings: the forest with the paper's 40 trees, min
leaf 5; the SVR exactly as `phri train --regressor svr` fits force x (grid-searched on its
evenly spaced samples). The SVR's one-sample cost is a matrix-vector product over its
support vectors and their kernel's exp: bound by the model's size, not by call overhead.
Aims: at least 30x faster than scikit-learn, at most 100 µs per sample for the
hybrid in the node's path.
"""
import glob

import numpy as np
from sklearn.ensemble import RandomForestRegressor
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVR

from force_estimator.estimator import WrenchEstimator
from force_estimator.regressors import ForestArrays, SVRArrays
from force_estimator.training import FOREST, SVR_SAMPLES, design, feature_spec, fit
from gripper_model.description import load_description
from phri_tools.recordings import load_recordings

from .common import best_per_call, write_results


def main():
    description = load_description('taislab_4f_compliant')
    recordings = load_recordings(sorted(glob.glob('bags/real/*/')), description)
    spec = feature_spec(recordings, description, 'learned')
    rows = [design(r, spec, None) for r in recordings]
    X = np.vstack([x[v] for x, _, v in rows])
    y = np.concatenate([r.truth[v, 0] for r, (_, _, v) in zip(recordings, rows)])
    sample = X[len(X) // 2]

    forest = RandomForestRegressor(**FOREST, n_jobs=1, random_state=0).fit(X, y)
    forest_arrays = ForestArrays.from_sklearn([forest])
    sk_forest = best_per_call(lambda: forest.predict(sample[None]), 50)
    np_forest = best_per_call(lambda: forest_arrays.predict_one(sample), 2000)

    # The SVR `phri train --method learned --regressor svr` ships for force x: its grid-searched
    # C / γ / ε, refitted here on the same samples so scikit-learn's own object can be timed.
    shipped = fit(recordings, description, 'learned', 'svr')
    params = shipped.training['svr'][0]
    pick = np.linspace(0, len(X) - 1, min(SVR_SAMPLES, len(X))).astype(int)
    scaler = StandardScaler().fit(X[pick])
    y_mean, y_scale = y[pick].mean(), y[pick].std()
    svr = SVR(kernel='rbf', **params).fit(scaler.transform(X[pick]), (y[pick] - y_mean) / y_scale)
    svr_arrays = SVRArrays.from_sklearn(scaler, svr, y_mean, y_scale)
    assert np.allclose(svr_arrays.predict(X[::97]), shipped.regressors[0].predict(X[::97]), rtol=0, atol=1e-9)
    sk_svr = best_per_call(lambda: y_mean + y_scale * svr.predict(scaler.transform(sample[None])), 200)
    np_svr = best_per_call(lambda: svr_arrays.predict_one(sample), 2000)
    check = X[::97]
    forest_gap = np.max(np.abs([forest_arrays.predict_one(x)[0] for x in check] - forest.predict(check)))
    svr_gap = np.max(np.abs([svr_arrays.predict_one(x) for x in check]
                            - (y_mean + y_scale * svr.predict(scaler.transform(check)))))

    grasp = recordings[0].joints[1500]
    per_hybrid = {}
    for regressor in ('linear', 'forest', 'svr'):
        hybrid = WrenchEstimator(fit(recordings, description, 'hybrid', regressor))
        for _ in range(20):              # past the grasp's settling samples
            hybrid.estimate_one(grasp)
        per_hybrid[regressor] = best_per_call(lambda: hybrid.estimate_one(grasp), 5000)  # noqa: B023

    write_results('learned', 'Learned models: one-sample inference', [
        f'{len(X)} grasp samples of {len(recordings)} real recordings, {X.shape[1]} features.', '',
        '| model | scikit-learn predict | numpy arrays | speed-up | aim |', '|---|---|---|---|---|',
        f'| random forest, 40 trees, min leaf 5 (depth {forest_arrays.depth}) | {sk_forest * 1e6:,.0f} µs '
        f'| {np_forest * 1e6:.1f} µs | {sk_forest / np_forest:.0f}x | ≥ 30x |',
        f'| SVR, RBF, {len(svr_arrays.dual_coef)} support vectors ({params}) | {sk_svr * 1e6:,.0f} µs '
        f'| {np_svr * 1e6:.1f} µs | {sk_svr / np_svr:.0f}x | ≥ 30x |', '',
        f'Largest difference to scikit-learn over {len(check)} samples, one at a time: forest '
        f'{forest_gap:.1e} N, SVR {svr_gap:.1e} N.',
        '', '| path | per sample | aim |', '|---|---|---|',
        *[f'| hybrid ({regressor}) in the node path: features, analytical, linear stage'
          f'{"" if regressor == "linear" else f", 3-axis {regressor}"}, tare | {t * 1e6:.1f} µs | ≤ 100 µs |'
          for regressor, t in per_hybrid.items()],
    ])


if __name__ == '__main__':
    main()
