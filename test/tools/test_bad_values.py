"""Impossible and missing values, offline: dropped and counted by cause like the node does,
never turned into wrenches, models or metrics (the installed `phri`, in its own process)."""
import sys
from pathlib import Path

import numpy as np
import pytest

from force_estimator.estimator import SampleRejected, WrenchEstimator, make_model
from gripper_model.description import load_description
from phri_tools.bagio import read_gripper_bag
from test.support import hostile
from test.support.paths import REAL_BAGS

BAG = REAL_BAGS / 'interT1'
SAMPLES = 3932                    # joint_states samples of interT1
EVERY_TENTH = (SAMPLES + 9) // 10
PHRI = Path(sys.executable).parent / 'phri'
FOUR = load_description('taislab_4f_compliant')


def phri(*args) -> hostile.Run:
    return hostile.run([PHRI, *args])


@pytest.fixture(scope='module')
def bags(tmp_path_factory):
    d = tmp_path_factory.mktemp('bags')
    return {
        'huge': hostile.bag_with_joint_value(BAG, d / 'huge', 1e308, every=10, joint=4),
        'nan': hostile.bag_with_joint_value(BAG, d / 'nan', float('nan'), every=10, joint=4),
        'all_nan': hostile.bag_with_joint_value(BAG, d / 'all_nan', float('nan'), every=1, joint=4),
    }


@pytest.mark.parametrize('value, cause', [(1e308, 'out_of_range'), (2147.48, 'out_of_range'),
                                          (-1e3, 'out_of_range'), (np.nan, 'non_finite'),
                                          (np.inf, 'non_finite')])
def test_the_core_drops_an_impossible_sample_online_and_offline_alike(value, cause):
    joints = read_gripper_bag(BAG, 4).joints[:200].copy()
    joints[::10, 1, 2] = value
    batch = WrenchEstimator(make_model(FOUR, 'analytical'))
    wrench, valid = batch.estimate_batch(joints)
    assert valid.sum() == 180 and dict(batch.dropped) == {cause: 20}
    assert np.isfinite(wrench[valid]).all() and np.isnan(wrench[~valid]).all()
    online = WrenchEstimator(make_model(FOUR, 'analytical'))
    for k, sample in enumerate(joints):
        if k % 10 == 0:
            with pytest.raises(SampleRejected) as err:
                online.estimate_one(sample)
            assert err.value.cause == cause
            if cause == 'out_of_range':
                assert 'finger2_distal_joint' in str(err.value) and '[-0.5, 2]' in str(err.value)
        else:
            assert np.allclose(online.estimate_one(sample), wrench[k], rtol=0, atol=1e-9)


def test_estimate_drops_and_counts_impossible_angles(tmp_path, bags):
    result = phri('estimate', bags['huge'], tmp_path / 'out')
    assert result.returncode == 0, result.output
    assert f'{SAMPLES - EVERY_TENTH} wrenches for {SAMPLES} joint_states samples' in result.stdout
    assert f'(dropped: {EVERY_TENTH} out_of_range)' in result.stdout
    estimate = read_gripper_bag(tmp_path / 'out', 4).wrenches['/gripper/interaction_wrench'][1]
    assert np.isfinite(estimate).all() and np.abs(estimate).max() < 100.0     # N: a forearm's push


def test_train_leaves_a_nan_sample_out_and_reports_it(tmp_path, bags):
    clean = phri('train', '--output', tmp_path / 'clean.npz', BAG)
    result = phri('train', '--output', tmp_path / 'nan.npz', bags['nan'])
    assert result.returncode == 0, result.output
    assert f'(dropped: {EVERY_TENTH} non_finite' in result.stdout
    trained = int(result.stdout.split('trained on ')[1].split()[0])
    clean_trained = int(clean.stdout.split('trained on ')[1].split()[0])
    # only the NaN samples themselves are lost, not the grasps around them
    assert clean_trained - EVERY_TENTH <= trained < clean_trained


def test_a_bag_of_another_gripper_is_refused(tmp_path):
    for command in (['train', '--gripper', 'uma_2f_rigid', '--method', 'learned', '--output',
                     tmp_path / 'm.npz', BAG], ['estimate', '--gripper', 'uma_2f_rigid', BAG, tmp_path / 'o'],
                    ['evaluate', '--gripper', 'uma_2f_rigid', BAG]):
        result = phri(*command)
        assert result.returncode == 2 and 'Traceback' not in result.output, result.output
        assert "joints the gripper uma_2f_rigid does not have: ['finger3_actuator_joint'" in result.stderr
    assert not (tmp_path / 'm.npz').exists() and not (tmp_path / 'o').exists()


def test_evaluate_refuses_metrics_over_too_few_samples_and_says_why(bags):
    result = phri('evaluate', bags['all_nan'])
    assert result.returncode == 2 and 'Traceback' not in result.output, result.output
    assert f'only 0 of {SAMPLES} samples have both a finite estimate and ground truth' in result.stderr
    assert f'at least 100 are needed for metrics (dropped: {SAMPLES} non_finite' in result.stderr
    assert 'nan' not in result.stdout.lower()


def test_evaluate_reports_its_drops_by_cause(bags):
    result = phri('evaluate', bags['huge'])
    assert result.returncode == 0, result.output
    assert f'{SAMPLES - EVERY_TENTH} estimated, dropped: {EVERY_TENTH} out_of_range' in result.stdout
