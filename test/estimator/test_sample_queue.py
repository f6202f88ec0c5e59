"""A consumer held up keeps the samples that reached it: the estimator's joint_states queue is
SAMPLE_QUEUE_DEPTH deep (the samples of max_input_age at 500 Hz), not the publishers' 10."""
import signal

from geometry_msgs.msg import WrenchStamped
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState

from msg_conventions import names
from msg_conventions.ros import contract_qos, ns_to_stamp, stamp_to_ns
from test.support.rosutil import NodeProcess, TestNode

GRASP = [0.45, 1.15, 0.80, 0.47, 1.28, 0.69, 0.53, 1.09, 1.26, 0.48, 1.04, 1.25]
HELD_UP = 40      # samples published while the estimator cannot run: 80 ms at 500 Hz


def sample(k: int) -> JointState:
    msg = JointState(name=list(names.joint_names(4)), position=[q + 1e-4 * k for q in GRASP])
    msg.header.stamp = ns_to_stamp(1_000_000_000 + 2_000_000 * k)
    return msg


def test_samples_published_while_the_estimator_is_held_up_are_all_estimated():
    assert HELD_UP < names.SAMPLE_QUEUE_DEPTH
    with TestNode() as tn, NodeProcess('force_estimator.node', {'method': 'analytical'}) as estimator:
        stamps = set()
        # The publisher's own history holds the burst too (the contract's 10 would not), so
        # that what is tested is the estimator's queue.
        history = QoSProfile(depth=names.SAMPLE_QUEUE_DEPTH, reliability=contract_qos().reliability)
        publisher = tn.node.create_publisher(JointState, names.JOINT_STATES, history)
        wrenches = tn.node.create_subscription(
            WrenchStamped, names.INTERACTION_WRENCH, lambda m: stamps.add(stamp_to_ns(m.header.stamp)),
            QoSProfile(depth=1000, reliability=contract_qos().reliability))
        assert tn.wait_matched(publisher, wrenches), estimator.text()
        publisher.publish(sample(0))
        assert tn.wait_until(lambda: stamps, 10), estimator.text()     # estimating
        estimator.proc.send_signal(signal.SIGSTOP)
        try:
            for k in range(1, HELD_UP + 1):
                publisher.publish(sample(k))
        finally:
            estimator.proc.send_signal(signal.SIGCONT)
        expected = {stamp_to_ns(sample(k).header.stamp) for k in range(HELD_UP + 1)}
        assert tn.wait_until(lambda: stamps >= expected, 10), \
            f'{len(expected - stamps)} of the {HELD_UP} held-up samples gave no wrench'
        assert estimator.stop() == 0, estimator.text()
