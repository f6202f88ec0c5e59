"""A wrench publisher in a process of its own, as the estimator is to the controller:
interaction_wrench at `rate`, stamped with the wall clock when sent, at rest until SIGUSR1
and then pushing `fx` newtons. A test stalls it with SIGSTOP and SIGCONT.

    python -m test.support.wrench_source RATE FX
"""
import signal
import sys
import time

import rclpy
from geometry_msgs.msg import WrenchStamped

from msg_conventions import names
from msg_conventions.ros import contract_qos, ns_to_stamp


def main(rate: float, fx: float):
    pushing = []
    signal.signal(signal.SIGUSR1, lambda *_: pushing.append(True))
    rclpy.init()
    node = rclpy.create_node('wrench_source', namespace='/gripper')
    publisher = node.create_publisher(WrenchStamped, names.INTERACTION_WRENCH, contract_qos())
    msg = WrenchStamped()
    msg.header.frame_id = names.DEFAULT_FRAME
    try:
        while True:
            msg.wrench.force.x = fx if pushing else 0.0
            msg.header.stamp = ns_to_stamp(time.time_ns())
            publisher.publish(msg)
            time.sleep(1.0 / rate)   # after a stall it goes on at its rate: nothing to catch up
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main(*map(float, sys.argv[1:3]))
