"""A controller that fell behind follows the newest wrench of its backlog, and judges every
wrench it skips: a NaN hidden in the backlog still stops the arm at once.

The node runs in this process on a real executor that the test spins by hand, so the
backlog is there for certain: the wrenches reach its subscription's queue while nothing
takes them, as they do while a starved core holds the node up."""
import math
import time

import numpy as np
import rclpy
from geometry_msgs.msg import TwistStamped, WrenchStamped
from rclpy.executors import SingleThreadedExecutor
from std_srvs.srv import SetBool

from compliance_controller.node import ComplianceControllerNode, twist_vector
from compliance_controller.safety import ENABLE_MIN_ACCEPTED, LATCHED, NON_FINITE, RUNNING
from msg_conventions import names
from msg_conventions.ros import contract_qos
from test.controller.test_controller_node import wrench
from test.support.rosutil import TestNode

BURST = contract_qos().depth       # what the publisher's history keeps for a reader that takes nothing
# The stamps' allowed age, so that the burst is judged on its content, not on how long this
# process took to spin on a loaded machine (its range's top).
MAX_INPUT_AGE = 0.5


def spin_until(executor, predicate, timeout=10.0):
    deadline = time.monotonic() + timeout
    while not predicate() and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.01)
    return predicate()


def test_a_nan_in_the_backlog_it_skips_zeroes_the_arm_at_once_and_latches():
    rclpy.init(args=['--ros-args', '-r', f'__ns:={names.NAMESPACE}', '-p', 'require_enabling_device:=false',
                     '-p', f'max_input_age:={MAX_INPUT_AGE}'])
    try:
        controller = ComplianceControllerNode()
        executor = SingleThreadedExecutor()
        executor.add_node(controller)
        with TestNode('backlog_source') as source:
            twists = []
            publisher = source.node.create_publisher(WrenchStamped, names.INTERACTION_WRENCH, contract_qos())
            commands = source.node.create_subscription(TwistStamped, names.TWIST_CMD, twists.append, contract_qos())
            assert source.wait_matched(publisher, commands)
            for _ in range(ENABLE_MIN_ACCEPTED):                 # at rest, one at a time
                received = controller.received
                publisher.publish(wrench(time.time_ns()))
                assert spin_until(executor, lambda: controller.received > received)
            response = controller.on_enable(SetBool.Request(data=True), SetBool.Response())
            assert response.success, response.message
            for k in range(BURST):                               # the backlog: nothing takes it
                publisher.publish(wrench(time.time_ns(), fx=math.nan if k == BURST // 2 else 2.0))
            time.sleep(0.05)
            assert controller.supervisor.state == RUNNING
            sv = controller.supervisor
            spin_until(executor, lambda: sv.state != RUNNING)
            assert controller.newest.skipped > 0                 # it was behind, and skipped
            assert sv.state == LATCHED and sv.stop_reason == NON_FINITE, (sv.state, sv.stop_reason)
            assert sv.rejected[NON_FINITE] == 1
            assert source.wait_until(lambda: any(not np.any(twist_vector(m)) for m in twists), 5.0)   # a zero
        controller.destroy_node()
    finally:
        rclpy.shutdown()

