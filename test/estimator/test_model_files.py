"""A model file is checked whole at load: every broken, hostile or impossible one is one
line naming the file and what is wrong, before any sample is estimated; none runs, hangs,
blows up memory, indexes out of bounds or yields a NaN wrench."""
import json
import resource
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from force_estimator.learned import ModelFileError, load_model
from gripper_model.description import load_description
from phri_tools.recordings import load_recordings
from test.support import hostile
from test.support.paths import REAL_BAGS

FOUR = load_description('taislab_4f_compliant')
BAG = REAL_BAGS / 'interT1'


@pytest.fixture(scope='module')
def model(tmp_path_factory) -> Path:
    """A hybrid with both a linear stage and a forest: every array kind a model file holds."""
    path = tmp_path_factory.mktemp('model') / 'forest.npz'
    run = hostile.run([Path(sys.executable).parent / 'phri', 'train', '--method', 'hybrid', '--regressor',
                       'forest', '--output', path, BAG])
    assert run.returncode == 0, run.output
    return path


EDITS = hostile.model_edits()
EXPECTED = {
    'linear column out of range': "array 'linear_columns': index 1000000 outside [0, 56)",
    'forest feature out of range': "array 'forest_feature': index 1000000 outside [0, 56)",
    'forest child out of range': "array 'forest_left': index 1000000 outside",
    'forest root out of range': "array 'forest_roots': index 1000000 outside",
    'forest depth 1e12': "array 'forest_depth': 1000000000000, at most 64",
    'NaN coefficient': "array 'linear_coef': 1 non-finite values",
    'infinite leaf value': "array 'forest_value': 1 non-finite values",
    'zero scale': "array 'linear_x_scale': scales must be positive",
    'float indices': "array 'forest_left': expected 1-d integers, got 1-d float64",
    'wrong coefficient shape': "array 'linear_coef': shape (3, 1), expected (3, ",
    'non-positive sample period': "'feature_spec'.sample_period: must be in (0.0, 1.0], got 0.0",
    'negative sample period': "'feature_spec'.sample_period: must be in (0.0, 1.0], got -0.01",
    'unknown method': "header key 'method': unknown method 'magic'",
    'missing key': "header key 'feature_spec' missing",
    'unknown spec key': "'feature_spec': unknown keys ['evil']",
}


@pytest.mark.parametrize('name', sorted(EDITS))
def test_a_broken_model_array_or_header_is_refused_at_load(tmp_path, model, name):
    broken = hostile.model_variant(model, tmp_path / 'broken.npz', EDITS[name])
    with pytest.raises(ModelFileError) as err:
        load_model(broken, FOUR)
    message = str(err.value)
    assert message.startswith(f'{broken}: ') and '\n' not in message
    assert EXPECTED[name] in message


@pytest.mark.parametrize('header, why', [
    ('null', 'header must be a JSON object, got None'),
    ('[1, 2, 3]', 'header must be a JSON object, got [1, 2, 3]'),
    ('{"format": ', 'not valid JSON'),
    ('[' * 100_000, 'nested deeper than 32 levels'),
    (json.dumps({'format': 'x' * 100_000}), "format 'xxxxxxxxxx"),
])
def test_a_malformed_header_is_one_short_line(tmp_path, model, header, why):
    broken = hostile.raw_header_model(model, tmp_path / 'broken.npz', header)
    with pytest.raises(ModelFileError) as err:
        load_model(broken, FOUR)
    assert why in str(err.value) and len(str(err.value)) < len(str(broken)) + 200


@pytest.mark.parametrize('content, why', [
    (b'', 'not a phri_gripper model file'),
    (None, 'not a phri_gripper model file'),       # truncated: the first half of a good file
    (b'PK\x03\x04' + bytes(100), 'not a phri_gripper model file'),
])
def test_an_empty_or_truncated_file_is_refused(tmp_path, model, content, why):
    broken = tmp_path / 'broken.npz'
    broken.write_bytes(model.read_bytes()[:model.stat().st_size // 2] if content is None else content)
    with pytest.raises(ModelFileError, match=why):
        load_model(broken, FOUR)
    with pytest.raises(ModelFileError, match='is a directory'):
        load_model(tmp_path, FOUR)


def test_a_zip_bomb_is_refused_before_it_inflates(tmp_path, model):
    bomb = hostile.zip_bomb_model(model, tmp_path / 'bomb.npz', inflated_bytes=1 << 30)
    assert bomb.stat().st_size < 2 << 20
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    started = time.process_time()
    with pytest.raises(ModelFileError, match='inflate to 1073'):
        load_model(bomb, FOUR)
    assert time.process_time() - started < 2.0
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before < 50_000    # kB: nothing inflated


def test_a_model_that_passes_gives_finite_wrenches_on_its_recording(model):
    loaded = load_model(model, FOUR)
    recording = load_recordings([BAG], FOUR)[0]
    assert np.isfinite(loaded.predict_batch(recording.joints)).all()
