"""Learned-model features: the same numbers offline and online, and the right physics."""
import numpy as np
import pytest

from force_estimator.analytical import AnalyticalModel
from force_estimator.features import FeatureSpec, FeatureStream, batch, grasp_segments
from gripper_model.description import load_description
from phri_tools.bagio import read_gripper_bag
from test.support.paths import REAL_BAGS

FOUR = load_description('taislab_4f_compliant')
SPEC = FeatureSpec(4, ('actuator', 'proximal', 'distal'), 0.01, FOUR.contact_threshold,
                   actuators=False, analytical=True, history=(0.5, 2.0))


def _stream_all(spec, joints, analytical, current=None, pwm=None):
    stream = FeatureStream(spec)
    rows = []
    for k in range(len(joints)):
        f = stream.step(joints[k], None if current is None else current[k],
                        None if pwm is None else pwm[k], analytical[k])
        rows.append(np.full(len(spec.names()), np.nan) if f is None else f)
    return np.array(rows)


def test_batch_and_stream_are_bit_identical_on_a_real_recording():
    joints = read_gripper_bag(REAL_BAGS / 'complY1', 4).joints
    analytical = AnalyticalModel(FOUR).wrench_and_finger_forces(joints)
    offline, valid = batch(SPEC, joints, analytical=analytical)
    online = _stream_all(SPEC, joints, analytical)
    assert valid.sum() > 3000
    np.testing.assert_array_equal(np.isfinite(online).all(axis=1), valid)
    np.testing.assert_array_equal(offline[valid], online[valid])


def _ramp(n=60, grasp_at=5, release_at=45):
    """Every finger closes on the limb at `grasp_at`, θa ramps at 0.5 rad/s, release at `release_at`."""
    joints = np.zeros((n, 4, 3))
    t = np.arange(n) * 0.01
    joints[grasp_at:release_at, :, 2] = 0.5
    joints[:, :, 0] = 0.2 + 0.5 * t[:, None]
    return joints


def test_grasp_reference_velocity_and_acceleration_of_a_ramp():
    spec = FeatureSpec(4, ('actuator', 'distal'), 0.01, 0.035, False, False, settle=10)
    joints = _ramp()
    assert grasp_segments(joints, spec) == [(5, 15, 45)]
    features, valid = batch(spec, joints)
    assert valid[15:45].all() and not valid[:15].any() and not valid[45:].any()
    names = spec.names()
    angle = features[:, names.index('finger1_actuator_angle')]
    velocity = features[:, names.index('finger1_actuator_velocity')]
    acceleration = features[:, names.index('finger1_actuator_acceleration')]
    # Relative to the mean of the 10 settling samples 5..14 (their centre is sample 9.5).
    np.testing.assert_allclose(angle[15:45], 0.5 * (np.arange(15, 45) - 9.5) * 0.01, atol=1e-12)
    # The MA-3 of the differences starts from zero, reaches the slope after 3 samples.
    np.testing.assert_allclose(velocity[15:18], [0.0, 0.5 / 3, 1.0 / 3], atol=1e-9)
    np.testing.assert_allclose(velocity[18:45], 0.5, atol=1e-9)
    np.testing.assert_allclose(acceleration[21:45], 0.0, atol=1e-7)
    online = _stream_all(spec, joints, np.zeros((len(joints), 3)))
    np.testing.assert_array_equal(online[valid], features[valid])


def test_a_new_grasp_takes_a_new_reference():
    spec = FeatureSpec(4, ('actuator', 'distal'), 0.01, 0.035, False, False, settle=10)
    joints = np.concatenate([_ramp(), _ramp() + [0.3, 0.0, 0.0]])
    segments = grasp_segments(joints, spec)
    assert [s[:2] for s in segments] == [(5, 15), (65, 75)]
    features, _ = batch(spec, joints)
    first = spec.names().index('finger1_actuator_angle')
    assert features[15, first] == pytest.approx(features[75, first])


def test_feature_names_follow_the_spec():
    spec = FeatureSpec(2, ('actuator', 'distal'), 0.02, 0.035, actuators=True, analytical=False)
    names = spec.names()
    assert len(names) == 2 * 2 * 3 + 2 * 2
    assert names[:2] == ['finger1_actuator_angle', 'finger1_distal_angle']
    assert names[-1] == 'finger2_pwm'
    assert FeatureSpec.from_dict(spec.to_dict()) == spec


def test_history_features_average_a_step_of_the_analytical_wrench():
    """A step of the analytical Fx from 0 to 10 N, 5 samples into the grasp: its moving
    average with τ = 0.5 s at 100 Hz reaches 10 (1 − e^(−n·0.01/0.5)) after n samples, the
    change is the step minus that; the average starts from the grasp's first value."""
    spec = FeatureSpec(4, ('actuator', 'distal'), 0.01, 0.035, False, True, history=(0.5,))
    joints = _ramp()
    analytical = np.zeros((len(joints), 3 + 8))
    analytical[20:, 0] = 10.0
    features, valid = batch(spec, joints, analytical=analytical)
    names = spec.names()
    average = features[:, names.index('analytical_force_x_average_0.5s')]
    change = features[:, names.index('analytical_force_x_change_0.5s')]
    n = np.arange(1, 45 - 20 + 1)
    np.testing.assert_allclose(average[20:45], 10 * (1 - np.exp(-n * 0.01 / 0.5)), rtol=1e-12)
    np.testing.assert_allclose(change[20:45], 10 - average[20:45], rtol=1e-12)
    assert (average[15:20] == 0).all()
    online = _stream_all(spec, joints, analytical)
    np.testing.assert_array_equal(online[valid], features[valid])


def test_a_grasp_at_exactly_the_contact_threshold_is_a_grasp_and_one_never_released_runs_to_the_end():
    spec = FeatureSpec(4, ('actuator', 'distal'), 0.01, 0.035, False, False, settle=10)
    joints = _ramp(release_at=60)                     # held to the last sample
    joints[5:, :, 2] = spec.contact_threshold         # touching, exactly at the threshold
    assert grasp_segments(joints, spec) == [(5, 15, 60)]
    features, valid = batch(spec, joints)
    assert valid[15:].all() and not valid[:15].any()
    joints[5:, 2, 2] = np.nextafter(spec.contact_threshold, 0.0)   # one finger just short of it
    assert grasp_segments(joints, spec) == []


def test_the_analytical_feature_names_number_the_fingers_from_one():
    names = SPEC.names()
    for axis in ('x', 'z'):
        assert [n for n in names if n.startswith('analytical_finger') and n.endswith(f'force_{axis}')] == [
            f'analytical_finger{f}_force_{axis}' for f in range(1, 5)]
    assert names[names.index('analytical_force_x'):][:3] == ['analytical_force_x', 'analytical_force_z',
                                                            'analytical_torque_z']
