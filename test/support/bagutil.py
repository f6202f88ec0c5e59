"""Small bags written for tests with the rosbags library (MCAP, CDR, metadata v9)."""
import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys.stores.ros2_kilted import builtin_interfaces__msg__Time as Time
from rosbags.typesys.stores.ros2_kilted import sensor_msgs__msg__JointState as JointState
from rosbags.typesys.stores.ros2_kilted import std_msgs__msg__Header as Header

from msg_conventions import names
from phri_tools.bagio import CONTRACT_QOS, TYPESTORE


def joint_state_cdr(stamp_ns: int, joint_names, positions) -> bytes:
    msg = JointState(
        header=Header(stamp=Time(sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9), frame_id=''),
        name=list(joint_names), position=np.asarray(positions, dtype=np.float64),
        velocity=np.zeros(0), effort=np.zeros(0))
    return bytes(TYPESTORE.serialize_cdr(msg, 'sensor_msgs/msg/JointState'))


def write_joint_state_bag(path, samples, topic=names.bag_topic(names.JOINT_STATES)):
    """samples: [(stamp_ns, joint_names, positions)], logged at their stamps."""
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    conn = writer.add_connection(topic, 'sensor_msgs/msg/JointState', typestore=TYPESTORE,
                                 offered_qos_profiles=[CONTRACT_QOS])
    for stamp, joint_names, positions in samples:
        writer.write(conn, stamp, joint_state_cdr(stamp, joint_names, positions))
    writer.close()
    return path
