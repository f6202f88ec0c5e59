"""The sensor topics' QoS: the contract's by default (RELIABLE, VOLATILE, KEEP_LAST 10), and
changed by rclpy's standard parameter overrides, so a best-effort device driver connects
to the estimator and the driver can serve best-effort subscribers only."""
from geometry_msgs.msg import WrenchStamped
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from msg_conventions import names
from msg_conventions.ros import contract_qos, ns_to_stamp
from test.support.rosutil import NodeProcess, TestNode

TOPIC = f'/gripper/{names.JOINT_STATES}'
BEST_EFFORT = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
GRASP = [0.45, 1.15, 0.80, 0.47, 1.28, 0.69, 0.53, 1.09, 1.26, 0.48, 1.04, 1.25]


def sample(stamp_ns):
    msg = JointState(name=list(names.joint_names(4)), position=GRASP)
    msg.header.stamp = ns_to_stamp(stamp_ns)
    return msg


def reliability_of(tn: TestNode, node_name: str, endpoints) -> ReliabilityPolicy:
    """The reliability of `node_name`'s endpoint on the topic, once the ROS graph shows it
    (it can lag the DDS match that the events and messages report)."""
    found = []
    assert tn.wait_until(lambda: found.extend(e for e in endpoints(TOPIC) if e.node_name == node_name)
                         or found, 15), f'{node_name} has no endpoint on {TOPIC} in the graph'
    (info,) = found
    return info.qos_profile.reliability


def test_the_estimator_takes_a_best_effort_driver_only_when_told_to():
    # default: a best-effort publisher is refused (the incompatible-QoS event says so)
    with TestNode() as tn, NodeProcess('force_estimator.node') as estimator:
        incompatible = []
        tn.node.create_publisher(JointState, names.JOINT_STATES, BEST_EFFORT, event_callbacks=(
            PublisherEventCallbacks(incompatible_qos=incompatible.append)))
        assert tn.wait_until(lambda: incompatible, 15), estimator.text()
        assert reliability_of(tn, 'force_estimator', tn.node.get_subscriptions_info_by_topic) \
            == ReliabilityPolicy.RELIABLE
        assert estimator.stop() == 0
    # overridden: the same publisher is matched, and its samples become wrenches
    override = {f'qos_overrides.{TOPIC}.subscription.reliability': 'best_effort'}
    with TestNode() as tn, NodeProcess('force_estimator.node', override) as estimator:
        wrenches = []
        publisher = tn.node.create_publisher(JointState, names.JOINT_STATES, BEST_EFFORT)
        subscription = tn.node.create_subscription(WrenchStamped, names.INTERACTION_WRENCH,
                                                   wrenches.append, contract_qos())
        assert tn.wait_matched(publisher, subscription), estimator.text()
        assert reliability_of(tn, 'force_estimator', tn.node.get_subscriptions_info_by_topic) \
            == ReliabilityPolicy.BEST_EFFORT
        for k in range(1, 11):
            publisher.publish(sample(k))
        # best effort on one machine's loopback: every sample normally arrives; one is enough
        assert tn.wait_until(lambda: wrenches, 10), estimator.text()
        assert estimator.stop() == 0, estimator.text()
    assert 'Traceback' not in estimator.text()


def test_the_driver_publishes_best_effort_when_told_to():
    override = {f'qos_overrides.{TOPIC}.publisher.reliability': 'best_effort'}
    with TestNode() as tn, NodeProcess('gripper_driver.node', override) as driver:
        incompatible, received = [], []
        tn.node.create_subscription(JointState, names.JOINT_STATES, lambda m: None, contract_qos(),
                                    event_callbacks=SubscriptionEventCallbacks(
                                        incompatible_qos=incompatible.append))
        tn.node.create_subscription(JointState, names.JOINT_STATES, received.append, BEST_EFFORT)
        assert tn.wait_until(lambda: incompatible and received, 15), driver.text()
        assert reliability_of(tn, 'gripper_driver', tn.node.get_publishers_info_by_topic) \
            == ReliabilityPolicy.BEST_EFFORT
        assert driver.stop() == 0, driver.text()
    with TestNode() as tn, NodeProcess('gripper_driver.node') as driver:
        received = []
        tn.node.create_subscription(JointState, names.JOINT_STATES, received.append, contract_qos())
        assert tn.wait_until(lambda: received, 15), driver.text()
        assert reliability_of(tn, 'gripper_driver', tn.node.get_publishers_info_by_topic) \
            == ReliabilityPolicy.RELIABLE
        assert driver.stop() == 0, driver.text()
