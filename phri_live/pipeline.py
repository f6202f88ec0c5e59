"""gripper_pipeline: gripper_driver, force_estimator and compliance_controller in one process.

    ros2 run phri_gripper gripper_pipeline --ros-args -r __ns:=/gripper -p port:=/dev/ttyACM0

The three nodes are the nodes of the three executables, built by their own classes, so the
names, parameters (`-p` applies to every node that declares the name; a params file's
per-node sections work as before), services, topics and /diagnostics are theirs. Every
topic is still published on DDS for whoever else listens (joint_states, the actuator
topics, interaction_wrench, twist_cmd).

What is different is how a sample travels inside the process: a subscription of one node to
a topic another node of the pipeline publishes is replaced by a direct call. The driver's
reader thread parses a sample, and in the same thread the estimator's callback runs on the
message, then the controller's callback on the wrench, before each message goes out on DDS;
no serialisation, no middleware hop, no executor wake-up between them. The callbacks are the
nodes' own subscription callbacks, so each message is handled exactly as it would be from
DDS: one twist per wrench, one wrench per valid sample. Behind, the same rule as across
processes holds: when the reader finds several samples in one read, all are published and
only the newest goes on to the estimator (the others are counted as its skipped samples),
as a node behind takes the newest from its queue (`msg_conventions.ros.NewestSample`).

Consequences: a joint_states published by another process is not seen by this estimator
(one gripper, one driver: running a second driver on the same topics is a configuration
error in either deployment), and the nodes' timers and services, which the executor runs in
the main thread, take one lock with the handoff, so a callback never runs concurrently with
another of the pipeline's (as in the one-threaded executor of a node process).
"""
import functools
import sys
import threading

from msg_conventions.ros import NewestSample, run_nodes


def _locked(callback, lock):
    # wraps: rclpy reads the callback's signature (a timer callback may take TimerInfo)
    @functools.wraps(callback)
    def call(*args):
        with lock:
            return callback(*args)
    return call


def connect_in_process(nodes) -> dict[str, int]:
    """Replace subscriptions to topics that one of `nodes` publishes by direct calls from
    that publisher, and serialise each receiving node's callbacks with the handoff by one lock.
    (Not the driver's: it already takes samples from its reader thread, under a lock of its
    own that its lifecycle transitions take too; holding ours around them could deadlock.)

    A lifecycle node creates its publishers again at each configure: every publisher a node
    creates later hands off too, and an inactive lifecycle publisher hands nothing off, as it
    publishes nothing. Returns {topic: number of subscriptions handed off}.
    """
    lock = threading.RLock()
    producers: dict[str, int] = {}
    for node in nodes:
        for publisher in node.publishers:
            producers[publisher.topic_name] = producers.get(publisher.topic_name, 0) + 1
    consumers: dict[str, list] = {}
    for node in nodes:
        handed = [s for s in node.subscriptions if producers.get(s.topic_name) == 1]
        for subscription in handed:   # the others are published outside the pipeline: stay on DDS
            newest = subscription.callback if isinstance(subscription.callback, NewestSample) else None
            consumers.setdefault(subscription.topic_name, []).append(
                (_locked(subscription.callback, lock), newest))
            if newest is not None:
                newest.subscription = None     # no queue to take from: handed each sample
            node.destroy_subscription(subscription)
        if handed:    # a node that is handed samples: its other callbacks take the same lock
            for entity in (*node.timers, *node.services, *node.subscriptions):
                entity.callback = _locked(entity.callback, lock)
    for node in nodes:
        for publisher in node.publishers:
            _hand_off(publisher, consumers, node)
        for name in ('create_publisher', 'create_lifecycle_publisher'):
            if hasattr(node, name):
                setattr(node, name, _creating_handing_off(getattr(node, name), consumers, node))
    return {topic: len(callbacks) for topic, callbacks in consumers.items()}


def _creating_handing_off(create, consumers, node):
    @functools.wraps(create)
    def create_handing_off(*args, **kwargs):
        return _hand_off(create(*args, **kwargs), consumers, node)
    return create_handing_off


def _hand_off(publisher, consumers, node):
    """`publisher` calls its consumers' callbacks, then publishes; not for a sample that
    `node` has a newer one of waiting (`newer_samples_waiting`: the driver's reader found
    several in one read), which is published only, and counted as skipped by a consumer
    that takes the newest sample."""
    callbacks = tuple(consumers.get(publisher.topic_name, ()))
    if not callbacks:
        return publisher
    publish = publisher.publish

    def publish_and_hand_off(msg):
        try:
            if getattr(publisher, 'is_activated', True):
                behind = getattr(node, 'newer_samples_waiting', 0) > 0
                for callback, newest in callbacks:     # first: the twist's latency is the chain's
                    if behind and newest is not None:
                        newest.skipped += 1
                    else:
                        callback(msg)
        finally:
            publish(msg)
    publisher.publish = publish_and_hand_off
    return publisher


def main(args=None) -> int:
    from compliance_controller.node import STARTUP_ERRORS as CONTROLLER_ERRORS
    from compliance_controller.node import ComplianceControllerNode
    from force_estimator.node import STARTUP_ERRORS as ESTIMATOR_ERRORS
    from force_estimator.node import ForceEstimatorNode
    from gripper_driver.node import STARTUP_ERRORS as DRIVER_ERRORS
    from gripper_driver.node import GripperDriverNode

    # consumers first, the driver last: destroyed in reverse, the driver stops (and relaxes
    # the servos) before the nodes its samples are handed to go away
    return run_nodes((ComplianceControllerNode, ForceEstimatorNode, GripperDriverNode), args,
                     DRIVER_ERRORS + ESTIMATOR_ERRORS + CONTROLLER_ERRORS, 'gripper_pipeline',
                     connect=connect_in_process)


if __name__ == '__main__':
    sys.exit(main())
