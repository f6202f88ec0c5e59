"""Learned and hybrid estimators, and their model files (data, never code).

A model file is an `.npz` of plain arrays plus a JSON header (`header` entry) naming the
format, the gripper (name and a fingerprint of its parameters), the method, the feature
layout, the units and the library versions. Loading never unpickles anything
(`allow_pickle=False`); a file made for another gripper, another feature layout or another
format is a clear `ModelFileError`.

`learned`: one regressor per wrench axis on the features (forest, SVR or linear). `hybrid`:
the analytical estimate plus a learned correction, with the analytical estimate among the
features: a linear stage on the analytical block (its wrench, per-finger forces and history),
alone or followed by a forest or SVR on every feature for what the linear stage leaves.
"""
import hashlib
import json
from pathlib import Path

import numpy as np

from gripper_model.description import GripperDescription
from msg_conventions.names import WRENCH_UNITS
from msg_conventions.untrusted import excerpt

from .analytical import AnalyticalModel
from .features import FeatureSpec, FeatureStream, batch
from .modelcheck import (
    ModelCheckError,
    check_forest,
    check_header,
    check_linear,
    check_svr,
    read_header,
    read_model_arrays,
)
from .regressors import REGRESSORS, ForestArrays, LinearArrays, SVRArrays

FORMAT = 'phri_gripper.model/1'
LEARNED_METHODS = ('learned', 'hybrid')
UNITS = {**WRENCH_UNITS, 'angle': 'rad', 'velocity': 'rad/s',
         'acceleration': 'rad/s^2', 'current': 'A', 'pwm': 'duty ratio [-1, 1]'}


class ModelFileError(ValueError):
    """A model file that is missing, not ours, or made for something else."""


def description_fingerprint(description: GripperDescription) -> str:
    """A digest of everything in a description that changes what the features mean."""
    content = repr((description.name, description.finger_type, description.n_fingers,
                    description.geometry, description.return_spring, description.elastic_link,
                    description.contact_threshold, description.layout, description.measured_joints))
    return hashlib.sha256(content.encode()).hexdigest()[:16]


class LearnedModel:
    """A trained estimator: features -> per-axis regressors (+ the analytical estimate)."""

    def __init__(self, method: str, spec: FeatureSpec, regressors, description: GripperDescription,
                 header: dict | None = None, linear: LinearArrays | None = None):
        if method not in LEARNED_METHODS:
            raise ValueError(f'method must be one of {LEARNED_METHODS}, got {method!r}')
        self.method = method
        self.spec = spec
        if regressors is None and linear is None:
            raise ValueError('a model needs a linear stage, a regressor or both')
        self.regressors = regressors            # ForestArrays (3 outputs), [SVRArrays] * 3 or None
        self.linear = linear                    # LinearArrays (3 outputs) or None; the two add up
        self.description = description
        self.analytical = AnalyticalModel(description) if spec.analytical else None
        self.header = header or {}
        self.needs_actuators = spec.actuators
        self.joint_roles = spec.roles

    @property
    def regressor_kind(self) -> str:
        if self.regressors is None:
            return LinearArrays.KIND
        return ForestArrays.KIND if isinstance(self.regressors, ForestArrays) else SVRArrays.KIND

    def regress(self, features: np.ndarray) -> np.ndarray:
        out = self.linear.predict(features) if self.linear else 0.0
        if isinstance(self.regressors, ForestArrays):
            out = out + self.regressors.predict(features)
        elif self.regressors is not None:
            out = out + np.stack([r.predict(features) for r in self.regressors], axis=-1)
        return out

    def regress_one(self, features: np.ndarray) -> np.ndarray:
        out = self.linear.predict_one(features) if self.linear else 0.0
        if isinstance(self.regressors, ForestArrays):
            out = out + self.regressors.predict_one(features)
        elif self.regressors is not None:
            out = out + np.array([r.predict_one(features) for r in self.regressors])
        return out

    def analytical_features(self, joints):
        return self.analytical.wrench_and_finger_forces(joints) if self.analytical else None

    def predict_batch(self, joints, current=None, pwm=None) -> np.ndarray:
        """(n, 3) wrench; zero outside a grasp (no features there), like an open hand."""
        analytical = self.analytical_features(joints)
        features, valid = batch(self.spec, joints, current, pwm, analytical)
        out = np.zeros((len(joints), 3))
        if valid.any():
            out[valid] = self.regress(features[valid])
            if analytical is not None:
                out[valid] += analytical[valid, :3]
        return out

    def stream(self) -> 'LearnedStream':
        return LearnedStream(self)


class LearnedStream:
    """The model one sample at a time: the same numbers as `predict_batch`."""

    def __init__(self, model: LearnedModel):
        self.model = model
        self.features = FeatureStream(model.spec)

    def step(self, joints, current=None, pwm=None) -> np.ndarray:
        analytical = self.model.analytical_features(joints)
        features = self.features.step(joints, current, pwm, analytical)
        if features is None:
            return np.zeros(3)
        out = self.model.regress_one(features)
        return out + analytical[:3] if analytical is not None else out


def save_model(path, model: LearnedModel, extra_header: dict | None = None):
    import sklearn
    header = {
        'format': FORMAT,
        'method': model.method,
        'gripper': model.description.name,
        'gripper_fingerprint': description_fingerprint(model.description),
        'feature_spec': model.spec.to_dict(),
        'features': model.spec.names(),
        'outputs': ['force_x', 'force_z', 'torque_z'],
        'units': UNITS,
        'regressor': model.regressor_kind,
        'linear_stage': model.linear is not None,
        'libraries': {'numpy': np.__version__, 'scikit-learn': sklearn.__version__},
        **(extra_header or {}),
    }
    arrays = {}
    if isinstance(model.regressors, ForestArrays):
        arrays.update(model.regressors.to_arrays('forest_'))
    elif model.regressors is not None:
        for axis, regressor in zip(header['outputs'], model.regressors):
            arrays.update(regressor.to_arrays(f'svr_{axis}_'))
    if model.linear is not None:
        arrays.update(model.linear.to_arrays('linear_'))
    path = Path(path)
    with open(path, 'wb') as f:       # exactly this path: np.savez would append '.npz'
        np.savez_compressed(f, header=np.array(json.dumps(header)), **arrays)
    model.header = header
    return path


def load_model(path, description: GripperDescription) -> LearnedModel:
    """A model file, checked whole before use (`modelcheck`): ModelFileError, one line, else."""
    path = Path(path)
    try:
        arrays = read_model_arrays(path)
        header = read_header(arrays)
        check_header(header, (FORMAT,), LEARNED_METHODS, REGRESSORS)
    except ModelCheckError as exc:
        raise ModelFileError(f'{path}: {exc}') from None
    if header['gripper'] != description.name:
        raise ModelFileError(f'{path}: made for gripper {excerpt(header["gripper"])}, not {description.name!r}')
    if header['gripper_fingerprint'] != description_fingerprint(description):
        raise ModelFileError(f'{path}: made for a different {description.name!r} description '
                             '(its parameters changed since training); train again')
    spec = FeatureSpec.from_dict(header['feature_spec'])
    if header['features'] != spec.names() or spec.n_fingers != description.n_fingers:
        raise ModelFileError(f'{path}: its feature layout is not the one this version computes')
    kind, n_features = header['regressor'], len(header['features'])
    linear_stage = header.get('linear_stage', False)
    if kind == LinearArrays.KIND and not linear_stage:
        raise ModelFileError(f'{path}: a {kind!r} model file without its linear stage')
    try:
        if kind == ForestArrays.KIND:
            check_forest(arrays, 'forest_', n_features)
            regressors = ForestArrays.from_arrays(arrays, 'forest_')
        elif kind == LinearArrays.KIND:
            regressors = None
        else:
            for axis in header['outputs']:
                check_svr(arrays, f'svr_{axis}_', n_features)
            regressors = [SVRArrays.from_arrays(arrays, f'svr_{axis}_') for axis in header['outputs']]
        linear = None
        if linear_stage:
            check_linear(arrays, 'linear_', n_features)
            linear = LinearArrays.from_arrays(arrays, 'linear_')
    except ModelCheckError as exc:
        raise ModelFileError(f'{path}: {exc}') from None
    return LearnedModel(header['method'], spec, regressors, description, header, linear)
