"""WrenchEstimator, the node's core: which samples it refuses, and the tare."""
import numpy as np
import pytest

from force_estimator.estimator import AnalyticalEstimate, EstimatorError, SampleRejected, WrenchEstimator
from gripper_model.description import load_description
from phri_tools.bagio import read_gripper_bag
from test.support.paths import REAL_BAGS

FOUR = load_description('taislab_4f_compliant')


@pytest.fixture(scope='module')
def grasps():
    """Real samples of a twisting grasp, every finger on the limb: each wrench differs."""
    joints = read_gripper_bag(REAL_BAGS / 'interT1', 4).joints
    return joints[joints[:, :, 2].min(axis=1) > 0.1]


def test_tare_is_the_mean_of_exactly_the_latest_window_of_estimates(grasps):
    window = 7
    estimator = WrenchEstimator(AnalyticalEstimate(FOUR), tare_window=window)
    samples = grasps[:400:20]                 # 20 distinct grasps, far apart in time
    raw = AnalyticalEstimate(FOUR).predict_batch(samples)
    assert np.ptp(raw[-window:], axis=0).min() > 0.01, 'the window must hold distinct wrenches'
    for sample in samples:
        estimator.estimate_one(sample)
    offset = estimator.tare()
    np.testing.assert_allclose(offset, raw[-window:].mean(axis=0), rtol=0, atol=1e-12)
    # a mean of one more or one fewer sample is measurably another offset
    for other in (window - 1, window + 1):
        assert np.abs(offset - raw[-other:].mean(axis=0)).max() > 1e-6
    # from now on the offset is taken off every estimate, one at a time and in a batch
    np.testing.assert_allclose(estimator.estimate_one(samples[0]), raw[0] - offset, rtol=0, atol=1e-12)
    wrench, valid = estimator.estimate_batch(samples)
    assert valid.all()
    np.testing.assert_allclose(wrench, raw - offset, rtol=0, atol=1e-12)


def test_tare_before_any_estimate_is_a_clear_error():
    with pytest.raises(EstimatorError, match='no sample estimated yet'):
        WrenchEstimator(AnalyticalEstimate(FOUR)).tare()


def test_a_sample_with_a_non_finite_joint_the_model_reads_is_refused(grasps):
    estimator = WrenchEstimator(AnalyticalEstimate(FOUR))
    for finger in range(4):
        for joint in range(3):
            bad = grasps[0].copy()
            bad[finger, joint] = np.inf if joint else np.nan
            with pytest.raises(SampleRejected) as refused:
                estimator.estimate_one(bad)
            assert refused.value.cause == 'non_finite'
    batch = np.repeat(grasps[:1], 5, axis=0)
    batch[1, 3, 2] = np.nan
    wrench, valid = estimator.estimate_batch(batch)
    assert valid.tolist() == [True, False, True, True, True]
    assert np.isnan(wrench[1]).all() and np.isfinite(wrench[valid]).all()
    assert estimator.estimated == 4        # the refused samples are not estimates


def test_a_joint_on_its_physical_bound_is_estimated_and_one_beyond_is_refused_by_name(grasps):
    estimator = WrenchEstimator(AnalyticalEstimate(FOUR))
    low, high = FOUR.limits.joint_bounds()
    for column, role in enumerate(('actuator', 'proximal', 'distal')):
        for bound, beyond in ((low[column], -np.inf), (high[column], np.inf)):
            edge = grasps[0].copy()
            edge[2, column] = bound
            estimator.estimate_one(edge)                          # on the bound: a measurement
            _, valid = estimator.estimate_batch(edge[None])
            assert valid.all()
            edge[2, column] = np.nextafter(bound, beyond)
            with pytest.raises(SampleRejected) as refused:
                estimator.estimate_one(edge)
            assert refused.value.cause == 'out_of_range'
            assert str(refused.value) == (f'out_of_range: finger3_{role}_joint = {edge[2, column]:.4g} rad, '
                                          f'outside its physical range [{low[column]:g}, {high[column]:g}]')
            _, valid = estimator.estimate_batch(edge[None])
            assert not valid.any()
