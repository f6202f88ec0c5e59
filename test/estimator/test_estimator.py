"""WrenchEstimator, the node's core: which samples it refuses, and the tare."""
import numpy as np
import pytest

from force_estimator.estimator import AnalyticalEstimate, EstimatorError, SampleRejected, WrenchEstimator, make_model
from force_estimator.learned import save_model
from force_estimator.training import Recording, fit
from gripper_driver.sim.simulator import Realism
from gripper_model.description import load_description
from msg_conventions.names import JOINT_ROLES
from phri_tools.bagio import read_gripper_bag
from phri_tools.synth import simulate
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
    assert estimator.estimated == len(samples)          # the count /diagnostics reports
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


class Scripted:
    """A model stream that gives the wrenches it is given, one a sample, to put a chosen
    window in front of the tare."""

    def __init__(self, wrenches):
        self.wrenches = iter(np.asarray(wrenches, float))

    def step(self, joints, current=None, pwm=None):
        return next(self.wrenches)


def tare_after(wrenches, grasps):
    estimator = WrenchEstimator(AnalyticalEstimate(FOUR), tare_window=len(wrenches))
    estimator.stream = Scripted(wrenches)
    for _ in wrenches:
        estimator.estimate_one(grasps[0])
    return estimator


def test_a_refused_tare_states_each_components_spread_and_offset(grasps):
    moving = tare_after([[0.0, 0.0, 0.0], [0.5, 2.0, 0.04]] * 5, grasps)      # Fz spreads 2 N
    with pytest.raises(EstimatorError) as refused:
        moving.tare()
    assert 'spread Fx 0.50 N, Fz 2.00 N, Tz 0.040 N·m over the window' in str(refused.value)
    pushed = tare_after([[1.0, 20.0, 0.3]] * 10, grasps)                       # Fz 20 N beyond 10 N
    with pytest.raises(EstimatorError) as refused:
        pushed.tare()
    assert 'the offset (Fx 1.0 N, Fz 20.0 N, Tz 0.30 N·m) exceeds 10 N / 0.5 N·m' in str(refused.value)
    assert np.all(moving.offset == 0.0) and np.all(pushed.offset == 0.0)


def test_a_finger_touches_the_limb_from_its_distal_joint_at_the_contact_threshold_on():
    estimator = WrenchEstimator(AnalyticalEstimate(FOUR), contact_threshold=FOUR.contact_threshold)
    distal = JOINT_ROLES.index('distal')
    joints = np.zeros((4, 3))
    joints[2, distal] = FOUR.contact_threshold
    assert estimator.grasping(joints)
    joints[2, distal] = np.nextafter(FOUR.contact_threshold, 0.0)
    assert not estimator.grasping(joints)
    assert WrenchEstimator(AnalyticalEstimate(FOUR)).grasping(joints)   # no threshold: cannot tell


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


# -- a model that reads the servos: current and PWM are validated and reach it ---------------
TWO = load_description('uma_2f_rigid')


def _recording(seed, profile, seconds=4.0):
    run = simulate(TWO, profile, seed, Realism.full(), seconds, 50.0)
    return Recording(f'{profile}{seed}', run.joints, run.current, run.pwm, run.wrench, None, run.stamps_ns)


@pytest.fixture(scope='module')
def servo_model():
    model = fit([_recording(21, 'cross'), _recording(22, 'circle')], TWO, 'learned', 'linear')
    assert model.needs_actuators
    return model


@pytest.fixture(scope='module')
def servo_run():
    return simulate(TWO, 'cross', 5, Realism.full(), 2.0, 50.0)


def test_current_and_pwm_reach_the_model_one_sample_at_a_time_as_in_a_batch(servo_model, servo_run):
    run = servo_run
    batch, valid = WrenchEstimator(servo_model).estimate_batch(run.joints, run.current, run.pwm)
    assert valid.all()
    np.testing.assert_array_equal(batch, servo_model.predict_batch(run.joints, run.current, run.pwm))
    one = WrenchEstimator(servo_model)
    online = np.array([one.estimate_one(j, c, p) for j, c, p in zip(run.joints, run.current, run.pwm)])
    np.testing.assert_allclose(online, batch, rtol=0, atol=1e-9)
    # the servo signals matter: the same joints with other currents give another wrench
    other = WrenchEstimator(servo_model).estimate_batch(run.joints, run.current * 0.5, run.pwm)[0]
    assert np.abs(other - batch).max() > 1e-3


def test_a_servo_value_that_is_not_finite_or_beyond_its_limits_is_refused(servo_model, servo_run):
    run = servo_run
    limits = TWO.limits
    joints, current, pwm = run.joints[10], run.current[10].copy(), run.pwm[10].copy()
    for signal, bounds in (('current', limits.current), ('pwm', limits.pwm)):
        for finger in range(TWO.n_fingers):
            for bound, beyond in ((bounds[0], -np.inf), (bounds[1], np.inf)):
                values = {'current': current.copy(), 'pwm': pwm.copy()}
                values[signal][finger] = bound                        # on the bound: a measurement
                estimator = WrenchEstimator(servo_model)
                estimator.estimate_one(joints, values['current'], values['pwm'])
                assert estimator.valid_rows(joints[None], values['current'][None], values['pwm'][None]).all()
                values[signal][finger] = np.nextafter(bound, beyond)
                with pytest.raises(SampleRejected) as refused:
                    estimator.estimate_one(joints, values['current'], values['pwm'])
                assert str(refused.value) == ('out_of_range: servo current or PWM outside [-3, 3] A / [-1, 1]')
                assert not estimator.valid_rows(joints[None], values['current'][None], values['pwm'][None]).any()
                values[signal][finger] = np.nan
                with pytest.raises(SampleRejected) as refused:
                    estimator.estimate_one(joints, values['current'], values['pwm'])
                assert refused.value.cause == 'non_finite'
    # in a batch: each bad row dropped and counted by its cause
    currents, pwms = run.current[:4].copy(), run.pwm[:4].copy()
    currents[1, 0], pwms[2, 1] = np.inf, 2.0
    estimator = WrenchEstimator(servo_model)
    wrench, valid = estimator.estimate_batch(run.joints[:4], currents, pwms)
    assert valid.tolist() == [True, False, False, True]
    assert estimator.dropped == {'non_finite': 1, 'out_of_range': 1} and estimator.estimated == 2
    assert np.isnan(wrench[1:3]).all()


def test_a_batch_counts_only_the_drops_the_caller_did_not_count(grasps):
    estimator = WrenchEstimator(AnalyticalEstimate(FOUR))
    batch = np.repeat(grasps[:1], 6, axis=0)
    batch[1, 0, 0] = np.nan        # dropped here, counted here
    batch[2, 0, 0] = np.nan        # dropped by the caller too (its joints could not be mapped)
    batch[4, 1, 1] = 1e3           # out of range, counted here
    counted = np.array([False, False, True, False, False, False])
    _, valid = estimator.estimate_batch(batch, counted=counted)
    assert valid.tolist() == [True, False, False, True, False, True]
    assert estimator.dropped == {'non_finite': 1, 'out_of_range': 1}
    assert estimator.valid_rows(batch).tolist() == valid.tolist()


def test_make_model_checks_the_method_the_file_and_the_gripper(tmp_path, servo_model):
    assert isinstance(make_model(FOUR, 'analytical'), AnalyticalEstimate)
    with pytest.raises(EstimatorError, match="unknown method 'magic'"):
        make_model(FOUR, 'magic')
    with pytest.raises(EstimatorError, match="method 'learned' needs model_path"):
        make_model(TWO, 'learned')
    path = save_model(tmp_path / 'servo.npz', servo_model)
    loaded = make_model(TWO, 'learned', str(path))
    assert loaded.needs_actuators and loaded.description.name == TWO.name
    with pytest.raises(EstimatorError, match="a learned model, but method 'hybrid' was asked for"):
        make_model(TWO, 'hybrid', str(path))
    with pytest.raises(EstimatorError, match='uma_2f_rigid') as other:
        make_model(FOUR, 'learned', str(path))       # a model of another gripper
    assert 'taislab_4f_compliant' in str(other.value)
    with pytest.raises(EstimatorError):
        make_model(TWO, 'learned', str(tmp_path / 'missing.npz'))
