"""Regressors as arrays give scikit-learn's numbers (to 1e-9), one sample or a batch."""
import numpy as np
from sklearn.ensemble import RandomForestRegressor
from sklearn.linear_model import Ridge
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVR

from force_estimator.regressors import ForestArrays, LinearArrays, SVRArrays
from force_estimator.training import fit_linear

RNG = np.random.default_rng(3)
X = RNG.normal(size=(3000, 8))
Y = np.stack([np.sin(X[:, 0]) + X[:, 1] * X[:, 2], X[:, 3] ** 2, np.abs(X[:, 4])], axis=1)
TEST = RNG.normal(size=(200, 8)) * 1.5


def test_forest_arrays_predict_what_sklearn_predicts():
    forests = [RandomForestRegressor(40, min_samples_leaf=5, random_state=k, n_jobs=2).fit(X[:1500], Y[:1500, k])
               for k in range(3)]
    arrays = ForestArrays.from_sklearn(forests)
    reference = np.stack([f.predict(TEST) for f in forests], axis=1)
    np.testing.assert_allclose(arrays.predict(TEST), reference, rtol=0, atol=1e-9)
    one = np.array([arrays.predict_one(x) for x in TEST])
    np.testing.assert_allclose(one, reference, rtol=0, atol=1e-9)
    again = ForestArrays.from_arrays(arrays.to_arrays('f_'), 'f_')
    np.testing.assert_array_equal(again.predict(TEST), arrays.predict(TEST))


def test_svr_arrays_predict_what_sklearn_predicts():
    scaler = StandardScaler().fit(X[:600])
    y = Y[:600, 0]
    y_mean, y_scale = y.mean(), y.std()
    svr = SVR(kernel='rbf', C=10.0, gamma=0.1, epsilon=0.05).fit(scaler.transform(X[:600]),
                                                                  (y - y_mean) / y_scale)
    arrays = SVRArrays.from_sklearn(scaler, svr, y_mean, y_scale)
    reference = y_mean + y_scale * svr.predict(scaler.transform(TEST))
    np.testing.assert_allclose(arrays.predict(TEST), reference, rtol=0, atol=1e-9)
    np.testing.assert_allclose([arrays.predict_one(x) for x in TEST], reference, rtol=0, atol=1e-9)
    again = SVRArrays.from_arrays(arrays.to_arrays('s_'), 's_')
    np.testing.assert_array_equal(again.predict(TEST), arrays.predict(TEST))


def test_linear_arrays_predict_what_sklearn_predicts_on_their_columns():
    columns = [1, 4, 6]
    scaler = StandardScaler().fit(X[:, columns])
    ridges = [Ridge(alpha=10.0).fit(scaler.transform(X[:, columns]), Y[:, k]) for k in range(3)]
    arrays = LinearArrays(np.array(columns), scaler.mean_, scaler.scale_,
                          np.stack([r.coef_ for r in ridges]), np.array([r.intercept_ for r in ridges]))
    reference = np.stack([r.predict(scaler.transform(TEST[:, columns])) for r in ridges], axis=1)
    np.testing.assert_allclose(arrays.predict(TEST), reference, rtol=0, atol=1e-9)
    np.testing.assert_allclose([arrays.predict_one(x) for x in TEST], reference, rtol=0, atol=1e-9)
    again = LinearArrays.from_arrays(arrays.to_arrays('l_'), 'l_')
    np.testing.assert_array_equal(again.predict(TEST), arrays.predict(TEST))


def test_fit_linear_gives_each_output_only_its_own_inputs():
    groups = np.repeat(np.arange(3), 1000)
    linear, alphas = fit_linear(X, Y, groups, [[0, 1, 2], [3], [4, 5]])
    assert linear.columns.tolist() == [0, 1, 2, 3, 4, 5] and len(alphas) == 3
    used = linear.coef != 0
    assert used.tolist() == [[True] * 3 + [False] * 3, [False] * 3 + [True, False, False],
                             [False] * 4 + [True, True]]
    # y0 = sin(x0) + x1·x2: its best linear fit is about 0.61·x0 (E[x·sin x] = e^(-1/2) for a
    # standard normal), nothing on x1, x2: within a few standard errors (~0.02 for 3000 samples).
    np.testing.assert_allclose(linear.coef[0, :3] / linear.x_scale[:3], [np.exp(-0.5), 0, 0], atol=0.08)
