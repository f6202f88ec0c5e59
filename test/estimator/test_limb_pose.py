"""The forearm's pose in the grasp from the contact geometry (force_estimator.limb_pose)."""
import numpy as np
from geometry_msgs.msg import PoseStamped, WrenchStamped
from sensor_msgs.msg import JointState

from force_estimator.analytical import AnalyticalModel
from force_estimator.limb_pose import MEDIAN_SEMI_AXES, LimbPose, pad_surface_points, section_pose
from gripper_driver.sim import GraspSimulator, Realism
from gripper_driver.sim.devices import AS5048A, SERVO_ENCODER
from gripper_model.description import load_description
from msg_conventions import names
from msg_conventions.ros import contract_qos, ns_to_stamp, stamp_to_ns
from test.support.rosutil import NodeProcess, TestNode

FOUR = load_description('taislab_4f_compliant')
MODEL = AnalyticalModel(FOUR)
# One count of each encoder: the servo's at θa, the AS5048A's at θ1 and θ2 (docs/simulator.md).
COUNT = np.array([SERVO_ENCODER.resolution, AS5048A.resolution, AS5048A.resolution])
# The simulator solves each sample to 1 µN on the limb and 0.1 µN·m at a joint (5 µN at a
# pad): under 1e-8 m of tissue depth; 1 µm covers that and the fit's own convergence.
MODEL_TOLERANCE = 1e-6


def simulate(profile, realism, seconds, seed=1):
    sim = GraspSimulator(FOUR, profile, seed, realism, duration=seconds)
    samples = [sim.step(k / 100) for k in range(int(seconds * 100))]
    return sim, (np.array([s.joints for s in samples]), np.array([s.true_joints for s in samples]),
                 np.array([s.limb_displacement for s in samples]))


def exact_for(sim):
    """The estimator told the simulated forearm's own section (its size is not observable)."""
    return LimbPose(MODEL, semi_axes=(sim.limb.semi_x, sim.limb.semi_z))


def test_a_centred_symmetric_grasp_gives_the_centre():
    """Every finger at the same angles: the section's centre is on the grasp's axis (x = 0)
    and not turned (φ = 0); and the ideal simulator's grasp at rest is found where the
    simulator holds the forearm, its absolute pose."""
    joints = np.tile([0.35, 1.05, 0.9], (4, 1))
    points, touching = pad_surface_points(MODEL, joints)
    pose = section_pose(points, touching, MODEL.y)
    assert touching.all()
    np.testing.assert_allclose(pose[[0, 2]], 0.0, atol=1e-12)
    sim, (_, true_joints, truth) = simulate('hold', Realism.ideal(), 0.2)
    first = exact_for(sim).absolute(true_joints[0])
    np.testing.assert_allclose(first, sim.rest_pose + truth[0], atol=MODEL_TOLERANCE)


def quantisation_bound(estimator, joints):
    """Per sample, the first-order worst case of half a count on every encoder through the
    fitted pose [x, z, φ]: Σ_j |∂pose/∂q_j| · count_j / 2."""
    bound = np.zeros((len(joints), 3))
    for finger in range(joints.shape[1]):
        for role in range(3):
            step = np.zeros_like(joints)
            step[:, finger, role] = 1e-6
            slope = (estimator.absolute(joints + step) - estimator.absolute(joints - step)) / 2e-6
            bound += np.abs(slope) * COUNT[role] / 2
    return bound


def test_a_known_displacement_is_recovered_within_the_encoders_resolution():
    """The cross profile on the ideal simulator with quantised encoders: the forearm moves
    millimetres sideways and along Z; the estimate from the exact joints matches the truth
    to the solver's tolerance, and from the quantised ones within what half a count of
    every encoder moves the fit (in the sample and in the grasp it is measured from)."""
    sim, (joints, true_joints, truth) = simulate('cross', Realism.parse('quantisation'), 6.0, seed=4)
    assert np.abs(truth[:, 0]).max() > 2e-3
    # The estimate is measured from the grasp it sees (the mean of its first samples, so
    # far), the simulator's truth from the settled grasp before the first sample: they
    # differ by the person's tremor meanwhile. The truth from the estimator's grasp:
    window = exact_for(sim).window
    seen = np.minimum(np.arange(1, len(truth) + 1), window)
    truth = truth - np.cumsum(np.where(np.arange(len(truth))[:, None] < window, truth, 0), axis=0) / seen[:, None]
    exact = exact_for(sim).batch(true_joints)
    np.testing.assert_allclose(exact, truth, atol=MODEL_TOLERANCE)
    estimator = exact_for(sim)
    estimate = estimator.batch(joints)
    bound = quantisation_bound(estimator, joints)
    allowed = bound + bound[:estimator.window].max(axis=0) + MODEL_TOLERANCE
    assert (np.abs(estimate - truth) <= allowed).all()
    assert bound[:, :2].max() < 1e-4     # the encoders resolve the section to a tenth of a mm


def test_one_sample_at_a_time_is_the_batch_and_tare_takes_the_grasp_again():
    _, (joints, _, _) = simulate('push_x', Realism.full(), 3.0)
    batch = LimbPose(MODEL).batch(joints)
    stream = LimbPose(MODEL)
    online = np.array([stream.step(j) for j in joints])
    np.testing.assert_allclose(online, batch, rtol=1e-12, atol=1e-15)
    assert np.isfinite(online).all()
    stream.rereference()
    np.testing.assert_array_equal(stream.step(joints[-1]), 0.0)   # the present grasp is the rest again
    halves = LimbPose(MODEL)
    np.testing.assert_allclose(np.vstack([halves.batch(joints[:7]), halves.batch(joints[7:])]), batch,
                               rtol=1e-12, atol=1e-15)


def test_no_pose_unless_every_finger_holds_the_forearm():
    joints = np.tile([0.35, 1.05, 0.9], (4, 1))
    joints[2, 2] = 0.0          # finger 3 off the limb
    assert np.isnan(LimbPose(MODEL).step(joints)).all()
    assert np.isnan(LimbPose(MODEL).batch(joints[None])).all()
    assert MEDIAN_SEMI_AXES[0] > MEDIAN_SEMI_AXES[1] > 0


def test_estimator_publishes_limb_pose_per_sample_with_its_stamp():
    _, (joints, _, _) = simulate('push_x', Realism.full(), 2.0)
    joints = joints[50:200]
    with NodeProcess('force_estimator.node') as node, TestNode() as tn:
        assert node.wait_for_output('estimating the interaction wrench'), node.text()
        poses = {}
        pub = tn.node.create_publisher(JointState, names.JOINT_STATES, contract_qos())
        sub = tn.node.create_subscription(PoseStamped, names.LIMB_POSE, lambda m: poses.__setitem__(
            stamp_to_ns(m.header.stamp), m), contract_qos())
        assert tn.wait_matched(pub, sub), node.text()
        stamps = [1_000_000_000 + 10_000_000 * k for k in range(len(joints))]
        for stamp, sample in zip(stamps, joints):      # one at a time: each answered before the next
            msg = JointState(name=list(names.joint_names(4)), position=sample.reshape(-1).tolist())
            msg.header.stamp = ns_to_stamp(stamp)
            pub.publish(msg)
            assert tn.wait_until(lambda s=stamp: s in poses, 5), node.text()
    assert node.proc.returncode == 0
    expected = LimbPose(MODEL).batch(joints)
    got = np.array([[poses[s].pose.position.x, poses[s].pose.position.z,
                     2 * np.arctan2(poses[s].pose.orientation.z, poses[s].pose.orientation.w)] for s in stamps])
    np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-12)
    assert {poses[s].header.frame_id for s in stamps} == {names.DEFAULT_FRAME}
    assert all(poses[s].pose.position.y == 0.0 for s in stamps)


def test_a_late_subscriber_gets_the_poses_of_the_grasp_reference_taken_before_it_came():
    """Past the grasp's reference the node fits a pose only for a subscriber; one that
    subscribes later gets the same numbers as if every sample had been fitted."""
    _, (joints, _, _) = simulate('push_x', Realism.full(), 3.0)
    joints = joints[50:300]
    with NodeProcess('force_estimator.node') as node, TestNode() as tn:
        assert node.wait_for_output('estimating the interaction wrench'), node.text()
        wrenches, poses = set(), {}
        pub = tn.node.create_publisher(JointState, names.JOINT_STATES, contract_qos())
        tn.node.create_subscription(WrenchStamped, names.INTERACTION_WRENCH,
                                    lambda m: wrenches.add(stamp_to_ns(m.header.stamp)), contract_qos())
        assert tn.wait_matched(pub), node.text()
        stamps = [1_000_000_000 + 10_000_000 * k for k in range(len(joints))]

        def send(k):
            msg = JointState(name=list(names.joint_names(4)), position=joints[k].reshape(-1).tolist())
            msg.header.stamp = ns_to_stamp(stamps[k])
            pub.publish(msg)
            assert tn.wait_until(lambda: stamps[k] in wrenches, 5), node.text()   # handled
        for k in range(100):          # the reference (10 samples) and more, nobody listening
            send(k)
        sub = tn.node.create_subscription(PoseStamped, names.LIMB_POSE, lambda m: poses.__setitem__(
            stamp_to_ns(m.header.stamp), m), contract_qos())
        assert tn.wait_matched(sub), node.text()
        for k in range(100, len(joints)):
            send(k)
        assert tn.wait_until(lambda: stamps[-1] in poses, 5), node.text()
    expected = dict(zip(stamps, LimbPose(MODEL).batch(joints)))
    assert len(poses) >= 100          # the discovery takes a few samples at most
    for stamp, msg in poses.items():
        got = [msg.pose.position.x, msg.pose.position.z, 2 * np.arctan2(msg.pose.orientation.z, msg.pose.orientation.w)]
        np.testing.assert_allclose(got, expected[stamp], rtol=1e-9, atol=1e-12)
