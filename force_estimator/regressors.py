"""Trained regressors as plain arrays, evaluated in numpy: no scikit-learn, no pickle.

`ForestArrays` holds every tree of a random forest in flat node arrays; `SVRArrays` holds
an RBF support-vector regressor with its input and target scaling; `LinearArrays` a ridge
regression on standardised columns of the features (the hybrid's first stage). Each predicts
one sample or a batch with the numbers scikit-learn's `predict` gives for the same model (to
1e-9), without its per-call overhead.
"""
from dataclasses import dataclass, field, fields

import numpy as np


@dataclass(frozen=True)
class ForestArrays:
    """The trees of one or more random forests (one per output) in flat node arrays.

    A leaf points to itself with threshold +inf, so walking every tree of every output
    together for `depth` steps lands each on its leaf; an output is the mean of its trees.
    """

    feature: np.ndarray     # (n_nodes,) int
    threshold: np.ndarray   # (n_nodes,) float64
    left: np.ndarray        # (n_nodes,) int, global node index
    right: np.ndarray
    value: np.ndarray       # (n_nodes,) leaf value
    roots: np.ndarray       # (n_trees,) global index of each tree's root
    tree_output: np.ndarray  # (n_trees,) which output each tree belongs to
    depth: int              # the deepest leaf's depth
    trees_per_output: np.ndarray = field(init=False, repr=False, compare=False)

    KIND = 'random_forest'

    def __post_init__(self):
        object.__setattr__(self, 'trees_per_output', np.bincount(self.tree_output))

    @classmethod
    def from_sklearn(cls, forests) -> 'ForestArrays':
        """One fitted RandomForestRegressor per output."""
        feature, threshold, left, right, value, roots, outputs = [], [], [], [], [], [], []
        offset, depth = 0, 0
        for output, forest in enumerate(forests):
            for estimator in forest.estimators_:
                tree = estimator.tree_
                is_leaf = tree.children_left < 0
                own = np.arange(tree.node_count) + offset
                feature.append(np.where(is_leaf, 0, tree.feature))
                threshold.append(np.where(is_leaf, np.inf, tree.threshold))
                left.append(np.where(is_leaf, own, tree.children_left + offset))
                right.append(np.where(is_leaf, own, tree.children_right + offset))
                value.append(tree.value[:, 0, 0])
                roots.append(offset)
                outputs.append(output)
                offset += tree.node_count
                depth = max(depth, tree.max_depth)
        cat = np.concatenate
        return cls(cat(feature).astype(np.intp), cat(threshold), cat(left).astype(np.intp),
                   cat(right).astype(np.intp), cat(value), np.array(roots, dtype=np.intp),
                   np.array(outputs, dtype=np.intp), depth)

    def _mean_per_output(self, leaf_values: np.ndarray) -> np.ndarray:
        sums = np.stack([leaf_values[..., self.tree_output == k].sum(axis=-1)
                         for k in range(len(self.trees_per_output))], axis=-1)
        return sums / self.trees_per_output

    def predict(self, x: np.ndarray) -> np.ndarray:
        """X (n, n_features) -> (n, n_outputs). Features are compared as float32, as
        scikit-learn's trees do."""
        x32 = np.asarray(x, dtype=np.float32).astype(np.float64).reshape(-1, np.shape(x)[-1])
        node = np.broadcast_to(self.roots, (len(x32), len(self.roots))).copy()
        rows = np.arange(len(x32))[:, None]
        for _ in range(self.depth):
            go_left = x32[rows, self.feature[node]] <= self.threshold[node]
            node = np.where(go_left, self.left[node], self.right[node])
        return self._mean_per_output(self.value[node])

    def predict_one(self, x: np.ndarray) -> np.ndarray:
        """One sample -> (n_outputs,): the node's hot path, every tree walked together."""
        x32 = np.asarray(x, dtype=np.float32).astype(np.float64)
        node = self.roots
        feature, threshold, left, right = self.feature, self.threshold, self.left, self.right
        for step in range(self.depth):
            nxt = np.where(x32[feature[node]] <= threshold[node], left[node], right[node])
            if step % 8 == 7 and np.array_equal(nxt, node):
                break                                   # every tree is on its leaf
            node = nxt
        return np.bincount(self.tree_output, weights=self.value[node]) / self.trees_per_output

    def to_arrays(self, prefix: str) -> dict:
        return {f'{prefix}{f.name}': np.asarray(getattr(self, f.name)) for f in fields(self) if f.init}

    @classmethod
    def from_arrays(cls, arrays, prefix: str) -> 'ForestArrays':
        get = lambda k: arrays[f'{prefix}{k}']  # noqa: E731
        return cls(get('feature').astype(np.intp), get('threshold').astype(np.float64),
                   get('left').astype(np.intp), get('right').astype(np.intp),
                   get('value').astype(np.float64), get('roots').astype(np.intp),
                   get('tree_output').astype(np.intp), int(get('depth')))


@dataclass(frozen=True)
class SVRArrays:
    """ε-SVR with an RBF kernel on standardised inputs and targets:
    y = y_mean + y_scale * (Σ_i α_i exp(−γ ‖(x − μ)/σ − s_i‖²) + b)."""

    x_mean: np.ndarray
    x_scale: np.ndarray
    support_vectors: np.ndarray   # (n_sv, n_features), standardised
    dual_coef: np.ndarray         # (n_sv,)
    intercept: float
    gamma: float
    y_mean: float
    y_scale: float
    sv_norms: np.ndarray = field(init=False, repr=False, compare=False)
    _raw_weights: np.ndarray = field(init=False, repr=False, compare=False)
    _raw_offsets: np.ndarray = field(init=False, repr=False, compare=False)

    KIND = 'svr_rbf'

    def __post_init__(self):
        object.__setattr__(self, 'sv_norms', (self.support_vectors ** 2).sum(axis=1))
        # One sample, raw inputs: −γ‖z − s‖² = W·x + c − γ‖z‖² with the scaling folded into
        # W = 2γ s / σ and c = −γ‖s‖² − W·μ: one matrix-vector product on the hot path.
        weights = 2.0 * self.gamma * self.support_vectors / self.x_scale
        object.__setattr__(self, '_raw_weights', weights)
        object.__setattr__(self, '_raw_offsets', -self.gamma * self.sv_norms - weights @ self.x_mean)

    @classmethod
    def from_sklearn(cls, scaler, svr, y_mean: float, y_scale: float) -> 'SVRArrays':
        return cls(scaler.mean_.copy(), scaler.scale_.copy(), svr.support_vectors_.copy(),
                   svr.dual_coef_[0].copy(), float(svr.intercept_[0]), float(svr._gamma),
                   float(y_mean), float(y_scale))

    def predict(self, x: np.ndarray) -> np.ndarray:
        z = (np.asarray(x, dtype=float) - self.x_mean) / self.x_scale
        single = z.ndim == 1
        z = z.reshape(-1, z.shape[-1])
        sq = (z * z).sum(axis=1)[:, None] + self.sv_norms[None, :] - 2.0 * z @ self.support_vectors.T
        out = np.exp(-self.gamma * np.maximum(sq, 0.0)) @ self.dual_coef + self.intercept
        out = self.y_mean + self.y_scale * out
        return out[0] if single else out

    def predict_one(self, x: np.ndarray) -> float:
        z = (x - self.x_mean) / self.x_scale
        exponent = self._raw_weights @ x + self._raw_offsets
        exponent -= self.gamma * (z @ z)
        return float(self.y_mean + self.y_scale * (np.exp(exponent, out=exponent) @ self.dual_coef
                                                   + self.intercept))


    def to_arrays(self, prefix: str) -> dict:
        return {f'{prefix}{f.name}': np.asarray(getattr(self, f.name)) for f in fields(self) if f.init}

    @classmethod
    def from_arrays(cls, arrays, prefix: str) -> 'SVRArrays':
        get = lambda k: arrays[f'{prefix}{k}']  # noqa: E731
        return cls(get('x_mean').astype(float), get('x_scale').astype(float),
                   get('support_vectors').astype(float), get('dual_coef').astype(float),
                   float(get('intercept')), float(get('gamma')), float(get('y_mean')),
                   float(get('y_scale')))


@dataclass(frozen=True)
class LinearArrays:
    """Per output k: y_k = intercept_k + coef_k · (x[columns] − x_mean) / x_scale (a ridge
    regression per output; an output ignores a column where its coefficient is 0)."""

    columns: np.ndarray     # (n_in,) int, which features it reads
    x_mean: np.ndarray      # (n_in,)
    x_scale: np.ndarray     # (n_in,)
    coef: np.ndarray        # (n_outputs, n_in)
    intercept: np.ndarray   # (n_outputs,)

    KIND = 'linear'

    def predict(self, x: np.ndarray) -> np.ndarray:
        """X (n, n_features) -> (n, n_outputs)."""
        z = (np.asarray(x, dtype=float)[..., self.columns] - self.x_mean) / self.x_scale
        return z @ self.coef.T + self.intercept

    predict_one = predict

    def to_arrays(self, prefix: str) -> dict:
        return {f'{prefix}{f.name}': np.asarray(getattr(self, f.name)) for f in fields(self)}

    @classmethod
    def from_arrays(cls, arrays, prefix: str) -> 'LinearArrays':
        get = lambda k: arrays[f'{prefix}{k}']  # noqa: E731
        return cls(get('columns').astype(np.intp), get('x_mean').astype(float),
                   get('x_scale').astype(float), get('coef').astype(float).reshape(len(get('intercept')), -1),
                   get('intercept').astype(float))


REGRESSORS = {ForestArrays.KIND: ForestArrays, SVRArrays.KIND: SVRArrays, LinearArrays.KIND: LinearArrays}
