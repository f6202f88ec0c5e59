"""The live intent: the estimator's `intent` topic, one per wrench, and its reading."""
import numpy as np
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from sensor_msgs.msg import JointState

from force_estimator.intent import DIRECTIONS, intent_vector, moving_accuracy, read_intent
from msg_conventions import names
from msg_conventions.ros import contract_qos, ns_to_stamp, stamp_to_ns
from phri_tools.bagio import read_gripper_bag
from test.support.paths import REAL_BAGS
from test.support.rosutil import NodeProcess, TestNode


def test_intent_is_the_force_beyond_the_threshold_and_reads_as_table_3():
    wrench = np.array([[3.0, 0.5, 0.1], [0.5, -4.0, 0.0], [-2.5, 2.0, 0.0], [1.0, 1.0, 0.3], [0.0, 2.1, 0.0]])
    vector = intent_vector(wrench)
    np.testing.assert_array_equal(vector[3], [0.0, 0.0])           # 1.4 N: no intent
    np.testing.assert_array_equal(vector[[0, 1, 2, 4]], wrench[[0, 1, 2, 4], :2])
    moving, direction, angle, magnitude = read_intent(vector)
    assert moving.tolist() == [True, True, True, False, True]
    assert [DIRECTIONS[d] if d >= 0 else None for d in direction] == ['+x', '-z', '-x', None, '+z']
    np.testing.assert_allclose(magnitude[0], np.hypot(3.0, 0.5))
    np.testing.assert_allclose(angle[2], np.arctan2(2.0, -2.5))
    assert moving_accuracy(wrench, wrench * [1, 1, 0]) == 1.0
    assert moving_accuracy(wrench * 0.5, wrench) == 0.4


def test_estimator_publishes_the_intent_of_every_wrench_with_its_stamp():
    bag = read_gripper_bag(REAL_BAGS / 'interY1', 4)
    joints = bag.joints[1800:2100]
    with NodeProcess('force_estimator.node') as node, TestNode() as tn:
        assert node.wait_for_output('estimating the interaction wrench'), node.text()
        wrenches, intents = {}, {}
        pub = tn.node.create_publisher(JointState, names.JOINT_STATES, contract_qos())
        w_sub = tn.node.create_subscription(WrenchStamped, names.INTERACTION_WRENCH, lambda m: wrenches.__setitem__(
            stamp_to_ns(m.header.stamp), [m.wrench.force.x, m.wrench.force.z, m.wrench.torque.z]), contract_qos())
        i_sub = tn.node.create_subscription(Vector3Stamped, names.INTENT, lambda m: intents.__setitem__(
            stamp_to_ns(m.header.stamp), (m.vector.x, m.vector.y, m.vector.z, m.header.frame_id)), contract_qos())
        assert tn.wait_matched(pub, w_sub, i_sub), node.text()
        stamps = [1_000_000_000 + 10_000_000 * k for k in range(len(joints))]
        for stamp, sample in zip(stamps, joints):      # one at a time: each answered before the next
            msg = JointState(name=list(names.joint_names(4)), position=sample.reshape(-1).tolist())
            msg.header.stamp = ns_to_stamp(stamp)
            pub.publish(msg)
            assert tn.wait_until(lambda s=stamp: s in intents and s in wrenches, 5), node.text()
    assert node.proc.returncode == 0
    expected = intent_vector(np.array([wrenches[s] for s in stamps]))
    got = np.array([intents[s][:3] for s in stamps])
    np.testing.assert_array_equal(got[:, [0, 2]], expected)
    assert (got[:, 1] == 0).all() and {intents[s][3] for s in stamps} == {names.DEFAULT_FRAME}
