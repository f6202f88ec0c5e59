"""A model file is untrusted input: read it within limits and check every array before use.

`read_model_arrays` opens the `.npz` (a zip of `.npy` arrays) with its sizes checked first:
the file, every member's declared size and their sum, so a zip bomb is refused before it is
inflated (and zipfile never inflates past a member's declared size). Object arrays (pickles)
are never loaded. `check_header` and the `check_*` functions verify the JSON header's keys
and types and each regressor's arrays: dtype, shape, finiteness, scales that are positive,
every column / feature / child / root index within bounds, and the forest's structure (its
declared depth bounded, each tree a proper tree that reaches its leaves within that depth).
A model that passes cannot index out of bounds or produce a non-finite wrench from finite
features (the estimator still checks its output). Each failure is a `ModelCheckError` with
one line saying what is wrong, quoting no more than a short excerpt.
"""
import math
import zipfile

import numpy as np

from msg_conventions.untrusted import UntrustedInputError, clip, excerpt, load_json_text

MAX_FILE_BYTES = 64 << 20          # the shipped models are well under 1 MB; a large forest ~20 MB
MAX_ARRAY_BYTES = 256 << 20        # inflated, all arrays together
MAX_MEMBERS = 64
MAX_HEADER_CHARS = 1 << 20
MAX_NODES = 8_000_000
MAX_TREES = 10_000
MAX_DEPTH = 64                     # scikit-learn forests of this size stay under 40
MAX_SUPPORT_VECTORS = 50_000
MAX_FEATURES = 10_000
MAX_HISTORY = 8
N_OUTPUTS = 3

HEADER_KEYS = {'format': str, 'method': str, 'gripper': str, 'gripper_fingerprint': str,
               'feature_spec': dict, 'features': list, 'outputs': list, 'regressor': str}
SPEC_KEYS = {'n_fingers': int, 'roles': list, 'sample_period': float, 'contact_threshold': float,
             'actuators': bool, 'analytical': bool, 'settle': int, 'history': list}


class ModelCheckError(ValueError):
    """A model file, or one of its arrays, that must not be used (message without the path)."""


def read_model_arrays(path) -> dict[str, np.ndarray]:
    """{name: array} of an .npz, with its sizes bounded before anything is inflated."""
    try:
        size = path.stat().st_size
    except FileNotFoundError:
        raise ModelCheckError('no such model file') from None
    except OSError as exc:
        raise ModelCheckError(f'cannot read: {exc.strerror or exc}') from None
    if path.is_dir():
        raise ModelCheckError('is a directory, not a model file')
    if size > MAX_FILE_BYTES:
        raise ModelCheckError(f'{size} bytes; a model file has at most {MAX_FILE_BYTES}')
    try:
        with zipfile.ZipFile(path) as archive:
            members = archive.infolist()
            if len(members) > MAX_MEMBERS:
                raise ModelCheckError(f'{len(members)} arrays; a model has at most {MAX_MEMBERS}')
            inflated = sum(m.file_size for m in members)
            if inflated > MAX_ARRAY_BYTES:
                raise ModelCheckError(f'its arrays inflate to {inflated} bytes; at most {MAX_ARRAY_BYTES}')
        with np.load(path, allow_pickle=False) as data:
            return {key: data[key] for key in data.files}
    except ModelCheckError:
        raise
    except (zipfile.BadZipFile, zipfile.LargeZipFile) as exc:
        raise ModelCheckError(f'not a phri_gripper model file (not a zip of arrays: {clip(exc)})') from None
    except (OSError, ValueError, EOFError, KeyError, NotImplementedError, RuntimeError) as exc:
        raise ModelCheckError(f'not a phri_gripper model file ({clip(exc)})') from None


def read_header(arrays: dict) -> dict:
    """The JSON header entry, parsed within limits and checked for its keys and types."""
    raw = arrays.pop('header', None)
    if raw is None or raw.dtype.kind != 'U' or raw.shape != ():
        raise ModelCheckError('not a phri_gripper model file (no readable header)')
    try:
        header = load_json_text(str(raw), 'header', 'header', MAX_HEADER_CHARS)
    except UntrustedInputError as exc:
        raise ModelCheckError(f'not a phri_gripper model file ({exc})') from None
    if not isinstance(header, dict):
        raise ModelCheckError(f'header must be a JSON object, got {excerpt(header)}')
    return header


def check_header(header: dict, formats: tuple[str, ...], methods, regressors):
    if header.get('format') not in formats:
        raise ModelCheckError(f'format {excerpt(header.get("format"))}, this version reads {formats[0]!r}')
    for key, kind in HEADER_KEYS.items():
        if key not in header:
            raise ModelCheckError(f'header key {key!r} missing')
        if not isinstance(header[key], kind):
            raise ModelCheckError(f'header key {key!r} must be a {kind.__name__}, got {excerpt(header[key])}')
    if header['method'] not in methods:
        raise ModelCheckError(f'header key \'method\': unknown method {excerpt(header["method"])}, '
                              f'expected one of {list(methods)}')
    if header['regressor'] not in regressors:
        raise ModelCheckError(f'header key \'regressor\': unknown regressor {excerpt(header["regressor"])}')
    if header['outputs'] != ['force_x', 'force_z', 'torque_z']:
        raise ModelCheckError(f'header key \'outputs\' must be force_x, force_z, torque_z, got '
                              f'{excerpt(header["outputs"])}')
    if not isinstance(header.get('linear_stage', False), bool):
        raise ModelCheckError(f'header key \'linear_stage\' must be true or false, got '
                              f'{excerpt(header["linear_stage"])}')
    features = header['features']
    if not 1 <= len(features) <= MAX_FEATURES or not all(isinstance(f, str) for f in features):
        raise ModelCheckError(f'header key \'features\' must list 1 to {MAX_FEATURES} names')
    check_spec(header['feature_spec'])


def check_spec(spec: dict):
    """The feature layout's values: keys known, types right, periods and thresholds physical."""
    where = "header key 'feature_spec'"
    unknown = sorted(set(spec) - set(SPEC_KEYS))
    if unknown:
        raise ModelCheckError(f'{where}: unknown keys {excerpt(unknown)}')
    for key, kind in SPEC_KEYS.items():
        if key not in spec:
            if key in ('settle', 'history'):
                continue
            raise ModelCheckError(f'{where}.{key}: missing')
        value = spec[key]
        ok = (isinstance(value, kind) and not (kind is int and isinstance(value, bool))
              or kind is float and isinstance(value, int) and not isinstance(value, bool))
        if not ok:
            raise ModelCheckError(f'{where}.{key}: must be a {kind.__name__}, got {excerpt(value)}')

    def bounded(key, low, high, value=None):
        value = spec[key] if value is None else value
        if not (math.isfinite(value) and low < value <= high):
            raise ModelCheckError(f'{where}.{key}: must be in ({low}, {high}], got {excerpt(value)}')
    bounded('n_fingers', 0, 12)
    bounded('sample_period', 0.0, 1.0)
    bounded('contact_threshold', -math.pi, math.pi)
    if 'settle' in spec:
        bounded('settle', 0, 100_000)
    history = spec.get('history', [])
    if len(history) > MAX_HISTORY:
        raise ModelCheckError(f'{where}.history: at most {MAX_HISTORY} time constants')
    for tau in history:
        if isinstance(tau, bool) or not isinstance(tau, (int, float)):
            raise ModelCheckError(f'{where}.history: must be numbers, got {excerpt(tau)}')
        bounded('history', 0.0, 3600.0, tau)
    roles = spec['roles']
    if not roles or len(set(roles)) != len(roles) or not all(
            r in ('actuator', 'proximal', 'distal') for r in roles):
        raise ModelCheckError(f'{where}.roles: must be distinct joint roles, got {excerpt(roles)}')


def _array(arrays, name: str, ndim: int, kinds: str = 'f'):
    if name not in arrays:
        raise ModelCheckError(f'incomplete model file, {name!r} missing')
    value = arrays[name]
    if value.dtype.kind not in kinds or value.ndim != ndim:
        raise ModelCheckError(f'array {name!r}: expected {ndim}-d {"integers" if kinds == "iu" else "numbers"}, '
                              f'got {value.ndim}-d {value.dtype}')
    return value


def _finite(name: str, value: np.ndarray):
    if not np.isfinite(value).all():
        raise ModelCheckError(f'array {name!r}: {int((~np.isfinite(value)).sum())} non-finite values')


def _within(name: str, value: np.ndarray, high: int):
    if value.size and (value.min() < 0 or value.max() >= high):
        raise ModelCheckError(f'array {name!r}: index {int(value.min() if value.min() < 0 else value.max())} '
                              f'outside [0, {high})')


def _positive(name: str, value: np.ndarray):
    if not (value > 0).all():
        raise ModelCheckError(f'array {name!r}: scales must be positive, got {excerpt(value.min().item())}')


def check_linear(arrays, prefix: str, n_features: int):
    columns = _array(arrays, f'{prefix}columns', 1, 'iu')
    n_in = len(columns)
    if not 1 <= n_in <= n_features:
        raise ModelCheckError(f'array {prefix + "columns"!r}: {n_in} columns for {n_features} features')
    _within(f'{prefix}columns', columns, n_features)
    for key, shape in (('x_mean', (n_in,)), ('x_scale', (n_in,)), ('coef', (N_OUTPUTS, n_in)),
                       ('intercept', (N_OUTPUTS,))):
        value = _array(arrays, f'{prefix}{key}', len(shape), 'iuf')
        if value.shape != shape:
            raise ModelCheckError(f'array {prefix + key!r}: shape {value.shape}, expected {shape}')
        _finite(f'{prefix}{key}', value)
    _positive(f'{prefix}x_scale', arrays[f'{prefix}x_scale'])


def check_svr(arrays, prefix: str, n_features: int):
    sv = _array(arrays, f'{prefix}support_vectors', 2, 'iuf')
    n_sv = sv.shape[0]
    # No support vector at all is a constant, y_mean + y_scale * intercept: what scikit-learn
    # fits to an axis whose target does not vary (the torque of a gripper that cannot feel it).
    if sv.shape[1] != n_features or not 0 <= n_sv <= MAX_SUPPORT_VECTORS:
        raise ModelCheckError(f'array {prefix + "support_vectors"!r}: shape {sv.shape}, expected (0 to '
                              f'{MAX_SUPPORT_VECTORS}, {n_features})')
    for key, shape in (('x_mean', (n_features,)), ('x_scale', (n_features,)), ('dual_coef', (n_sv,)),
                       ('support_vectors', sv.shape), ('intercept', ()), ('gamma', ()),
                       ('y_mean', ()), ('y_scale', ())):
        value = _array(arrays, f'{prefix}{key}', len(shape), 'iuf')
        if value.shape != shape:
            raise ModelCheckError(f'array {prefix + key!r}: shape {value.shape}, expected {shape}')
        _finite(f'{prefix}{key}', value)
    for key in ('x_scale', 'gamma', 'y_scale'):
        _positive(f'{prefix}{key}', arrays[f'{prefix}{key}'])


def check_forest(arrays, prefix: str, n_features: int):
    feature = _array(arrays, f'{prefix}feature', 1, 'iu')
    n_nodes = len(feature)
    if not 1 <= n_nodes <= MAX_NODES:
        raise ModelCheckError(f'array {prefix + "feature"!r}: {n_nodes} nodes, at most {MAX_NODES}')
    nodes = {}
    for key, kinds in (('feature', 'iu'), ('threshold', 'iuf'), ('left', 'iu'), ('right', 'iu'),
                       ('value', 'iuf')):
        nodes[key] = _array(arrays, f'{prefix}{key}', 1, kinds)
        if len(nodes[key]) != n_nodes:
            raise ModelCheckError(f'array {prefix + key!r}: {len(nodes[key])} nodes, {prefix}feature has {n_nodes}')
    roots = _array(arrays, f'{prefix}roots', 1, 'iu')
    tree_output = _array(arrays, f'{prefix}tree_output', 1, 'iu')
    depth = _array(arrays, f'{prefix}depth', 0, 'iu')
    if not 1 <= len(roots) <= MAX_TREES or len(tree_output) != len(roots):
        raise ModelCheckError(f'arrays {prefix}roots / tree_output: {len(roots)} / {len(tree_output)} '
                              f'trees, expected as many, 1 to {MAX_TREES}')
    _within(f'{prefix}feature', nodes['feature'], n_features)
    for key in ('left', 'right'):
        _within(f'{prefix}{key}', nodes[key], n_nodes)
    _within(f'{prefix}roots', roots, n_nodes)
    _within(f'{prefix}tree_output', tree_output, N_OUTPUTS)
    if (np.bincount(tree_output, minlength=N_OUTPUTS) == 0).any():
        raise ModelCheckError(f'array {prefix + "tree_output"!r}: an output without any tree')
    if not 0 <= int(depth) <= MAX_DEPTH:
        raise ModelCheckError(f'array {prefix + "depth"!r}: {excerpt(depth.item())}, at most {MAX_DEPTH}')
    _finite(f'{prefix}value', nodes['value'])
    own = np.arange(n_nodes)
    left, right = nodes['left'].astype(np.int64), nodes['right'].astype(np.int64)
    leaf = (left == own) & (right == own)
    if not np.isfinite(nodes['threshold'][~leaf]).all():
        raise ModelCheckError(f'array {prefix + "threshold"!r}: non-finite split thresholds')
    # Children follow their parent (scikit-learn's layout): no node is its own ancestor.
    if ((left <= own) & ~leaf).any() or ((right <= own) & ~leaf).any():
        raise ModelCheckError(f'arrays {prefix}left / right: a child index not after its parent')
    frontier = np.asarray(roots, dtype=np.int64)
    for _ in range(int(depth)):
        frontier = np.unique(np.concatenate([left[frontier], right[frontier]]))
    if not leaf[frontier].all():
        raise ModelCheckError(f'array {prefix + "depth"!r}: {int(depth)}, but a tree is deeper')
