"""The floor for bench.chain: three bare rclpy nodes passing the chain's messages with no
computation, each spun by `rclpy.spin` (one SingleThreadedExecutor per process).

    python -m bench.chain_bare reader PORT | relay | controller  --ros-args -r __ns:=/gripper

`reader` reads taislab_v8 lines from the port (pyserial, one readline per line) and publishes
each as joint_states stamped with the time the read returned; `relay` turns each joint_states
into an interaction_wrench with its stamp; `controller` each wrench into a twist_cmd with its
stamp. Same topics and contract QoS as the nodes; nothing is parsed, estimated or judged.
"""
import sys
import threading
import time

import rclpy
import serial
from geometry_msgs.msg import TwistStamped, WrenchStamped
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from sensor_msgs.msg import JointState

from msg_conventions import names
from msg_conventions.ros import contract_qos, ns_to_stamp


def reader(port: str) -> Node:
    node = rclpy.create_node('bare_reader')
    publisher = node.create_publisher(JointState, names.JOINT_STATES, contract_qos())

    def read():
        with serial.Serial(port, 500000, timeout=0.1) as link:
            while rclpy.ok():
                if link.readline():
                    msg = JointState()
                    msg.header.stamp = ns_to_stamp(time.time_ns())
                    publisher.publish(msg)
    threading.Thread(target=read, daemon=True).start()
    return node


def relay(name: str, in_type, in_topic: str, out_type, out_topic: str) -> Node:
    """Each message on in_topic becomes an empty out_type on out_topic with its stamp."""
    node = rclpy.create_node(name)
    publisher = node.create_publisher(out_type, out_topic, contract_qos())

    def on_message(msg):
        out = out_type()
        out.header.stamp = msg.header.stamp
        publisher.publish(out)
    node.create_subscription(in_type, in_topic, on_message, contract_qos())
    return node


RELAYS = {
    'relay': ('bare_relay', JointState, names.JOINT_STATES, WrenchStamped, names.INTERACTION_WRENCH),
    'controller': ('bare_controller', WrenchStamped, names.INTERACTION_WRENCH, TwistStamped, names.TWIST_CMD),
}


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    role, rest = argv[0], argv[1:]
    rclpy.init(args=['bare'] + rest)
    node = reader(rest[0]) if role == 'reader' else relay(*RELAYS[role])
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):   # Ctrl-C, as rclpy's handler reports it
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
