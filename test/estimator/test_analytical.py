"""The analytical model's physics, checked independently of the authors' numbers."""
import numpy as np
import pytest

from force_estimator.analytical import AnalyticalModel
from gripper_model.description import DescriptionError, load_description
from gripper_model.kinematics import finger_points, spring_lengths_closed_form
from phri_tools.bagio import read_gripper_bag
from test.support.paths import REAL_BAGS

MODEL = AnalyticalModel(load_description('taislab_4f_compliant'))


@pytest.fixture(scope='module')
def grasps():
    """Real samples from a recording, with every finger on the limb."""
    joints = read_gripper_bag(REAL_BAGS / 'interT1', 4).joints
    return joints[joints[:, :, 2].min(axis=1) > 0.1]


def test_no_contact_is_a_zero_wrench_never_nan():
    assert MODEL.wrench(np.zeros((4, 3))).tolist() == [0.0, 0.0, 0.0]
    open_hand = np.tile([0.3, 1.2, 0.02], (4, 1))     # θ2 below the 0.035 rad threshold
    assert MODEL.wrench(open_hand).tolist() == [0.0, 0.0, 0.0]


def test_a_finger_out_of_contact_contributes_nothing(grasps):
    sample = grasps[100].copy()
    sample[2, 2] = 0.0                                 # finger 3 leaves the limb
    moved = sample.copy()
    moved[2, :2] += [0.4, -0.3]                         # whatever its other joints do
    np.testing.assert_array_equal(MODEL.wrench(sample), MODEL.wrench(moved))


def test_identical_fingers_cancel_laterally_and_in_torque(grasps):
    """Fingers 1/4 and 2/3 push from opposite sides, pairs at ±D/2: a grasp where every
    finger is in the same state is balanced in X and about Z."""
    for sample in grasps[::200]:
        same = np.tile(sample[0], (4, 1))
        fx, _, tz = MODEL.wrench(same)
        assert abs(fx) < 1e-12 and abs(tz) < 1e-12


def test_contact_forces_satisfy_virtual_work(grasps):
    """For any virtual motion of the phalanges (δθ1, δθ2), the work of the spring forces at P2
    and of the limb's reactions at the contact points sums to zero (eq. 6), checked by
    finite differences of the kinematics, independently of the Jacobians in the model."""
    geo = MODEL.geometry
    joints = grasps[::50]
    st = MODEL.finger_statics(joints)
    theta_a, theta_1, theta_2 = joints[..., 0], joints[..., 1], joints[..., 2]
    pts = finger_points(geo, theta_a, theta_1, theta_2)
    spring_on_p2 = (st.elastic_link_force * (pts.p2 - pts.p3) / st.elastic_link_length
                    - st.return_spring_force * pts.p2 / st.return_spring_length)

    def contacts(t1, t2):
        p = finger_points(geo, theta_a, t1, t2)
        return p.p2, geo.c1 * p.proximal_dir, p.p1 + geo.c2 * p.distal_dir

    eps = 1e-7
    for d1, d2 in ((eps, 0.0), (0.0, eps)):
        plus, minus = contacts(theta_1 + d1, theta_2 + d2), contacts(theta_1 - d1, theta_2 - d2)
        dp2, dc1, dc2 = ((a - b) / 2 for a, b in zip(plus, minus))
        work = ((np.conj(spring_on_p2) * dp2).real
                - st.proximal_force * (np.conj(st.proximal_normal) * dc1).real
                - st.distal_force * (np.conj(st.distal_normal) * dc2).real)
        scale = np.abs(spring_on_p2) * abs(eps) * geo.a      # the size of each term
        assert np.abs(work).max() < 1e-6 * scale.max()


def test_actuator_torque_is_eqs_4_and_5(grasps):
    geo = MODEL.geometry
    joints = grasps[::50]
    st = MODEL.finger_statics(joints)
    _, _, _, theta_c, _, _ = spring_lengths_closed_form(geo, joints[..., 0], joints[..., 1], joints[..., 2])
    alpha = theta_c - (joints[..., 0] + np.pi / 2)
    np.testing.assert_allclose(st.actuator_torque, geo.d * st.elastic_link_force * np.cos(alpha),
                               atol=1e-12)


def test_one_sample_at_a_time_gives_the_batch_numbers_exactly(grasps):
    batch = MODEL.wrench(grasps)
    one_by_one = np.array([MODEL.wrench(sample) for sample in grasps])
    np.testing.assert_array_equal(batch, one_by_one)


def test_the_hybrids_features_are_the_wrench_then_each_fingers_forces_batch_or_one(grasps):
    """[Fx, Fz, Tz, fx_1..n, fz_1..n]: the columns the hybrid model was trained on."""
    fx, fz = MODEL.finger_forces(grasps[:50])
    features = MODEL.wrench_and_finger_forces(grasps[:50])
    np.testing.assert_array_equal(features, np.concatenate([MODEL.wrench(grasps[:50]), fx, fz], axis=1))
    np.testing.assert_array_equal(MODEL.wrench_and_finger_forces(grasps[7]), features[7])   # one sample


def test_any_finite_configuration_gives_a_finite_wrench():
    rng = np.random.default_rng(7)
    joints = rng.uniform(-np.pi, np.pi, size=(20000, 4, 3))
    assert np.isfinite(MODEL.wrench(joints)).all()


def test_rigid_gripper_has_no_analytical_model():
    with pytest.raises(DescriptionError, match='needs one'):
        AnalyticalModel(load_description('uma_2f_rigid'))
