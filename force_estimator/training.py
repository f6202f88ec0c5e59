"""Training and honest evaluation of the learned and hybrid estimators (scikit-learn).

- `fit` trains one regressor per wrench axis on recordings that carry ground truth.
  `linear`: ridge regression on standardised features, the penalty chosen by
  leave-one-recording-out within the training recordings. Random forest: the paper's 40
  trees, minimum leaf 5, for `learned`. SVR: RBF kernel on standardised inputs and targets,
  C / γ / ε chosen by a cross-validated grid search grouped by recording, on at most
  `SVR_SAMPLES` evenly spaced samples (its cost grows with the square of them).
- The hybrid learns the analytical model's error. Its correction always starts with a linear
  stage on the analytical block of the features, per axis (`hybrid_linear_inputs`); with
  `regressor` forest (40 trees, leaves of at least 500, depth at most 6: it corrects an
  already good estimate from few recordings) or SVR, that regressor then learns what the
  linear stage leaves; with `linear` (the default) the linear stage is the whole correction.
- `cross_validate` is leave-one-recording-out: a recording never feeds both the training and
  its own test, as the paper's per-volunteer folds.
- `permutation_importance` is the increase of a held-out RMSE when one feature's column is
  shuffled (Table 2 of the 2020 paper).
"""
from collections import Counter
from dataclasses import dataclass

import numpy as np

from gripper_model.description import GripperDescription, SignalLimits

from .analytical import AnalyticalModel
from .estimator import input_causes
from .features import FeatureSpec, batch
from .learned import LearnedModel
from .regressors import ForestArrays, LinearArrays, SVRArrays

FOREST = dict(n_estimators=40, min_samples_leaf=5)               # Ballesteros et al. 2020
HYBRID_HISTORY = (0.5, 2.0)       # s: moving averages of the analytical wrench (features.py)
RIDGE_ALPHAS = (0.01, 0.1, 1.0, 10.0, 100.0, 1e3, 1e4, 1e5)
HYBRID_FOREST = dict(n_estimators=40, min_samples_leaf=500, max_depth=6, max_features=0.33)
SVR_GRID = {'C': [1.0, 10.0, 100.0], 'gamma': ['scale', 0.03, 0.3], 'epsilon': [0.1]}
SVR_SAMPLES = 2000
REGRESSOR_KINDS = ('linear', 'forest', 'svr')
MIN_TRAINING_SAMPLES = 50
DEFAULT_REGRESSOR = {'learned': 'forest', 'hybrid': 'linear'}
# The lateral axes (force x, torque z) are both sums of the two finger pairs' lateral forces:
# their correction reads those two channels and their history, not the grasp's squeeze (force
# z), which changes from grasp to grasp. Force z's correction reads the whole analytical block.
LATERAL_INPUTS = ('analytical_force_x', 'analytical_torque_z')


class TrainingError(ValueError):
    """Recordings that cannot train or test a model."""


@dataclass
class Recording:
    name: str
    joints: np.ndarray
    current: np.ndarray | None
    pwm: np.ndarray | None
    truth: np.ndarray               # (n, 3)
    baseline: np.ndarray | None     # (n, 3), the authors' live estimate where the bag has it
    stamps_ns: np.ndarray


def feature_spec(recordings: list[Recording], description: GripperDescription, method: str) -> FeatureSpec:
    periods = np.concatenate([np.diff(r.stamps_ns) for r in recordings]) * 1e-9
    return FeatureSpec(
        n_fingers=description.n_fingers, roles=description.measured_joints,
        sample_period=float(np.median(periods)), contact_threshold=description.contact_threshold,
        actuators=all(r.current is not None and r.pwm is not None for r in recordings),
        analytical=(method == 'hybrid'), history=HYBRID_HISTORY if method == 'hybrid' else ())


def usable_samples(recording: Recording, spec: FeatureSpec, limits: SignalLimits | None) -> np.ndarray:
    """Per sample: '' if the estimator would read it, else why the node would drop it."""
    return input_causes(recording.joints, recording.current, recording.pwm, spec.columns, limits,
                        spec.actuators)


def design(recording: Recording, spec: FeatureSpec, analytical: AnalyticalModel | None,
           limits: SignalLimits | None = None):
    """(features, analytical wrench or zeros, valid rows with finite truth) of one recording.

    Samples the node would drop (non-finite, outside the gripper's limits) are left out of
    the features' computation, as they never reach the node's feature stream: one NaN
    sample must not break a grasp's history for its neighbours.
    """
    n = len(recording.joints)
    keep = usable_samples(recording, spec, limits) == ''

    def kept(values):
        return None if values is None else np.asarray(values, float)[keep]

    X, an, valid = np.full((n, len(spec.names())), np.nan), np.zeros((n, 3)), np.zeros(n, dtype=bool)
    an_features = analytical.wrench_and_finger_forces(recording.joints[keep]) if analytical else None
    X[keep], valid[keep] = batch(spec, recording.joints[keep], kept(recording.current), kept(recording.pwm),
                                 an_features)
    if analytical:
        an[keep] = an_features[:, :3]
    valid &= np.isfinite(recording.truth).all(axis=1)
    return X, an, valid


def dropped_samples(recordings: list[Recording], spec: FeatureSpec, limits: SignalLimits | None) -> dict:
    """Samples training could not use, by cause: the node's drop causes, then no ground truth."""
    dropped = Counter()
    for recording in recordings:
        causes = usable_samples(recording, spec, limits)
        dropped.update(causes[causes != ''].tolist())
        dropped['no_ground_truth'] += int(((causes == '') & ~np.isfinite(recording.truth).all(axis=1)).sum())
    return {cause: n for cause, n in sorted(dropped.items()) if n}


def predict_recording(model: LearnedModel, recording: Recording) -> np.ndarray:
    """(n, 3) estimate of a recording as the node makes it: NaN where it drops the sample."""
    keep = usable_samples(recording, model.spec, model.description.limits) == ''
    out = np.full((len(recording.joints), 3), np.nan)

    def kept(values):
        return None if values is None else np.asarray(values, float)[keep]

    out[keep] = model.predict_batch(recording.joints[keep], kept(recording.current), kept(recording.pwm))
    return out


def hybrid_linear_inputs(spec: FeatureSpec) -> list[list[int]]:
    """Per output axis, the feature columns the hybrid's linear stage reads."""
    names_ = spec.names()
    block = [j for j, name in enumerate(names_) if name.startswith('analytical_')]
    lateral = [j for j in block if names_[j].startswith(LATERAL_INPUTS)]
    return [lateral, block, lateral]


def fit(recordings: list[Recording], description: GripperDescription, method: str,
        regressor: str | None = None, seed: int = 0, spec: FeatureSpec | None = None) -> LearnedModel:
    from sklearn.ensemble import RandomForestRegressor
    regressor = regressor or DEFAULT_REGRESSOR[method]
    if regressor not in REGRESSOR_KINDS:
        raise TrainingError(f'unknown regressor {regressor!r}; expected one of {REGRESSOR_KINDS}')
    if method == 'hybrid' and description.finger_type != 'compliant':
        raise TrainingError(f'{description.name}: the hybrid needs the analytical model, which needs '
                            'an elastic link; train method learned')
    spec = spec or feature_spec(recordings, description, method)
    analytical = AnalyticalModel(description) if spec.analytical else None
    rows = [design(r, spec, analytical, description.limits) for r in recordings]
    X = np.vstack([x[v] for x, _, v in rows])
    dropped = dropped_samples(recordings, spec, description.limits)
    if len(X) < MIN_TRAINING_SAMPLES:
        drops = ', '.join(f'{n} {cause}' for cause, n in dropped.items()) or 'none'
        raise TrainingError(f'only {len(X)} grasp samples with ground truth: too few to train on '
                            f'(at least {MIN_TRAINING_SAMPLES}; dropped: {drops})')
    # The hybrid learns the analytical model's error; `learned` the wrench itself.
    Y = np.vstack([(r.truth - (an if spec.analytical else 0.0))[v] for r, (_, an, v) in zip(recordings, rows)])
    groups = np.concatenate([np.full(v.sum(), i) for i, (_, _, v) in enumerate(rows)])
    linear, regressors, detail = None, None, {'regressor': regressor}
    if method == 'hybrid' or regressor == 'linear':
        inputs = hybrid_linear_inputs(spec) if method == 'hybrid' else [list(range(X.shape[1]))] * 3
        linear, detail['linear_alpha'] = fit_linear(X, Y, groups, inputs)
        Y = Y - linear.predict(X)
    if regressor == 'forest':
        params = HYBRID_FOREST if method == 'hybrid' else FOREST
        forests = [RandomForestRegressor(**params, n_jobs=2, random_state=seed + k).fit(X, Y[:, k])
                   for k in range(3)]
        regressors = ForestArrays.from_sklearn(forests)
        detail['forest'] = params
    elif regressor == 'svr':
        regressors, detail['svr'] = _fit_svrs(X, Y, groups, seed)
    model = LearnedModel(method, spec, regressors, description, linear=linear)
    model.training = {'recordings': [r.name for r in recordings], 'samples': int(len(X)),
                      'dropped': dropped, **detail}
    return model


def fit_linear(X, Y, groups, inputs: list[list[int]]):
    """Ridge regression of each column of Y on its own feature columns (standardised), the
    penalty chosen by leave-one-recording-out: (LinearArrays, chosen penalties)."""
    from sklearn.linear_model import RidgeCV
    from sklearn.model_selection import LeaveOneGroupOut
    from sklearn.preprocessing import StandardScaler
    columns = sorted(set().union(*inputs))
    scaler = StandardScaler().fit(X[:, columns])
    Z = scaler.transform(X[:, columns])
    folds = list(LeaveOneGroupOut().split(Z, groups=groups)) if len(np.unique(groups)) >= 2 else None
    coef, intercept, alphas = np.zeros((len(inputs), len(columns))), np.zeros(len(inputs)), []
    for k, axis_inputs in enumerate(inputs):
        use = [columns.index(j) for j in axis_inputs]
        ridge = RidgeCV(alphas=RIDGE_ALPHAS, cv=folds).fit(Z[:, use], Y[:, k])
        coef[k, use], intercept[k] = ridge.coef_, ridge.intercept_
        alphas.append(float(ridge.alpha_))
    return LinearArrays(np.array(columns, dtype=np.intp), scaler.mean_, scaler.scale_, coef, intercept), alphas


def _fit_svrs(X, Y, groups, seed):
    from sklearn.model_selection import GridSearchCV, GroupKFold
    from sklearn.preprocessing import StandardScaler
    from sklearn.svm import SVR
    pick = np.linspace(0, len(X) - 1, min(SVR_SAMPLES, len(X))).astype(int)
    X, Y, groups = X[pick], Y[pick], groups[pick]
    scaler = StandardScaler().fit(X)
    Z = scaler.transform(X)
    n_groups = len(np.unique(groups))
    out, chosen = [], []
    for k in range(3):
        y_mean, y_scale = float(Y[:, k].mean()), float(Y[:, k].std() or 1.0)
        target = (Y[:, k] - y_mean) / y_scale
        if n_groups >= 2:
            search = GridSearchCV(SVR(kernel='rbf'), SVR_GRID, cv=GroupKFold(min(3, n_groups)),
                                  scoring='neg_root_mean_squared_error', n_jobs=2)
            search.fit(Z, target, groups=groups)
            svr, params = search.best_estimator_, search.best_params_
        else:
            svr, params = SVR(kernel='rbf', C=10.0).fit(Z, target), {'C': 10.0, 'gamma': 'scale'}
        out.append(SVRArrays.from_sklearn(scaler, svr, y_mean, y_scale))
        chosen.append({key: (float(v) if not isinstance(v, str) else v) for key, v in params.items()})
    return out, chosen


def cross_validate(recordings: list[Recording], description: GripperDescription, method: str,
                   regressor: str | None = None, seed: int = 0, progress=None):
    """Leave-one-recording-out: ({name: (n, 3) wrench of the held-out recording},
    {name: the model that did not see it}); `progress(done, total)` after each fold."""
    if len(recordings) < 2:
        raise TrainingError('cross-validation needs at least two recordings')
    predictions, models = {}, {}
    for held_out in recordings:
        others = [r for r in recordings if r is not held_out]
        model = fit(others, description, method, regressor, seed)
        predictions[held_out.name] = predict_recording(model, held_out)
        models[held_out.name] = model
        if progress:
            progress(len(models), len(recordings))
    return predictions, models


def permutation_importance(model: LearnedModel, recordings: list[Recording], seed: int = 0):
    """Feature name -> per-axis increase of RMSE [N, N, N·m] when that feature is shuffled."""
    analytical = model.analytical
    rows = [design(r, model.spec, analytical, model.description.limits) for r in recordings]
    X = np.vstack([x[v] for x, _, v in rows])
    truth = np.vstack([r.truth[v] for r, (_, _, v) in zip(recordings, rows)])
    base = np.vstack([an[v] for _, an, v in rows]) if analytical else 0.0
    predict = lambda F: model.regress(F) + base  # noqa: E731
    reference = np.sqrt(np.mean((predict(X) - truth) ** 2, axis=0))
    rng = np.random.default_rng(seed)
    out = {}
    for j, name in enumerate(model.spec.names()):
        shuffled = X.copy()
        shuffled[:, j] = rng.permutation(shuffled[:, j])
        out[name] = np.sqrt(np.mean((predict(shuffled) - truth) ** 2, axis=0)) - reference
    return out
