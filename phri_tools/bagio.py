"""rosbag2 (MCAP, CDR, metadata v9) reading and writing with the `rosbags` library; no rclpy.

`read_gripper_bag` turns a bag into the arrays the core works on; `copy_with_topic` writes
a bag holding every message of another plus one new topic.
"""
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.stores.ros2_kilted import builtin_interfaces__msg__Time as Time
from rosbags.typesys.stores.ros2_kilted import geometry_msgs__msg__Vector3 as Vector3
from rosbags.typesys.stores.ros2_kilted import geometry_msgs__msg__Wrench as Wrench
from rosbags.typesys.stores.ros2_kilted import geometry_msgs__msg__WrenchStamped as WrenchStamped
from rosbags.typesys.stores.ros2_kilted import std_msgs__msg__Header as Header

from msg_conventions import names
from msg_conventions.joints import JointError, JointLayout
from msg_conventions.pairing import values_at
from msg_conventions.stamps import split_ns, to_ns
from msg_conventions.untrusted import UntrustedInputError, clip, excerpt, load_yaml

TYPESTORE = get_typestore(Stores.ROS2_KILTED)
WRENCH_TYPE = 'geometry_msgs/msg/WrenchStamped'
# The contract's publisher QoS (RELIABLE, VOLATILE, KEEP_LAST), as bags record it.
CONTRACT_QOS = Qos(
    history=QosHistory.KEEP_LAST, depth=names.QOS_DEPTH, reliability=QosReliability.RELIABLE,
    durability=QosDurability.VOLATILE, deadline=QosTime(0, 0), lifespan=QosTime(0, 0),
    liveliness=QosLiveliness.AUTOMATIC, liveliness_lease_duration=QosTime(0, 0),
    avoid_ros_namespace_conventions=False)


class BagError(ValueError):
    """A bag that cannot be used for the job asked of it."""


@dataclass
class GripperBag:
    """A bag's gripper streams as arrays, joint_states order.

    `joints` is (n, n_fingers, 3); samples that could not be mapped (a missing joint, a
    length mismatch) are NaN there and counted in `rejected` by cause.
    """

    path: Path
    stamps_ns: np.ndarray                # (n,) int64, header stamps of joint_states
    log_times_ns: np.ndarray             # (n,) int64, bag receive times
    joints: np.ndarray                   # (n, n_fingers, 3)
    actuator_current: np.ndarray | None  # (n, n_fingers), NaN where unpaired
    actuator_pwm: np.ndarray | None
    wrenches: dict = field(default_factory=dict)   # topic -> (stamps_ns, (m, 3) array)
    rejected: dict = field(default_factory=dict)
    topics: tuple = ()
    unmapped: np.ndarray | None = None   # (n,) bool: the samples counted in `rejected`

    def wrench_at_samples(self, topic: str) -> np.ndarray | None:
        """The wrench topic paired to joint_states by exact stamp: (n, 3), NaN where absent."""
        if topic not in self.wrenches:
            return None
        return values_at(self.stamps_ns, *self.wrenches[topic])


MAX_METADATA_BYTES = 1 << 20


def _open(path) -> Reader:
    path = Path(path)
    if not path.exists():
        raise BagError(f'{path}: no such bag')
    if path.is_dir():
        if not (path / 'metadata.yaml').is_file():
            raise BagError(f'{path}: not a rosbag2 bag (no metadata.yaml in the directory)')
        try:      # rosbags parses it without limits: refuse aliases, depth and size first
            load_yaml(path / 'metadata.yaml', MAX_METADATA_BYTES, 'bag metadata file')
        except UntrustedInputError as exc:
            raise BagError(str(exc)) from exc
    try:
        reader = Reader(path)
        reader.open()
    except Exception as exc:      # rosbags raises many kinds for a damaged bag: all say "unreadable"
        raise BagError(f'{path}: not a readable rosbag2 bag: {clip(exc, 200)}') from exc
    return reader


def _messages(reader: Reader, path, connections=None):
    """reader.messages(), where a damaged chunk is a BagError (rosbags raises zstd, struct or
    index errors, whatever the damage hit first)."""
    iterator = reader.messages() if connections is None else reader.messages(connections=connections)
    count = 0
    while True:
        try:
            item = next(iterator)
        except StopIteration:
            return
        except Exception as exc:
            raise BagError(f'{path}: damaged bag, unreadable after {count} messages: '
                           f'{type(exc).__name__}: {clip(exc)}') from exc
        count += 1
        yield item


def header_stamp_ns(msg) -> int:
    """A stamped message's header stamp in integer nanoseconds."""
    return to_ns(msg.header.stamp.sec, msg.header.stamp.nanosec)


def _wrench_row(msg):
    return (msg.wrench.force.x, msg.wrench.force.z, msg.wrench.torque.z)


def read_topics(path, select) -> tuple[dict[str, str], dict[str, list]]:
    """({every topic of the bag: its message type}, {topic: [(log time, message)]} of the
    topics that `select(topic, msgtype)` picks), the messages deserialized in log order."""
    reader = _open(path)
    try:
        chosen = [c for c in reader.connections if select(c.topic, c.msgtype)]
        rows: dict[str, list] = {c.topic: [] for c in chosen}
        # (An empty connection list would make rosbags read every message.)
        for conn, log_time, raw in _messages(reader, path, chosen) if chosen else ():
            try:
                msg = TYPESTORE.deserialize_cdr(raw, conn.msgtype)
            except Exception as exc:  # bytes that are not the message their topic declares
                raise BagError(f'{path}: damaged message on {conn.topic} at log time {log_time}: '
                               f'{type(exc).__name__}') from exc
            rows[conn.topic].append((log_time, msg))
        return {c.topic: c.msgtype for c in reader.connections}, rows
    finally:
        reader.close()


def read_gripper_bag(path, n_fingers: int, gripper_name: str = '') -> GripperBag:
    """Read joint_states, actuator_* and every WrenchStamped topic of a gripper bag."""
    js_topic = names.bag_topic(names.JOINT_STATES)
    wanted = {js_topic, names.bag_topic(names.ACTUATOR_CURRENT), names.bag_topic(names.ACTUATOR_PWM)}
    topics, rows = read_topics(path, lambda topic, msgtype: topic in wanted or msgtype == WRENCH_TYPE)
    if js_topic not in topics:
        raise BagError(f'{path}: no {js_topic} topic (the bag has {sorted(topics)})')
    layout = JointLayout(n_fingers)
    actuator_layout = JointLayout(n_fingers, required_roles=('actuator',))

    js = rows[js_topic]
    if not js:
        raise BagError(f'{path}: {js_topic} holds no messages')
    _check_joint_names(path, js, layout, gripper_name)
    joints = np.full((len(js), n_fingers, 3), np.nan)
    unmapped = np.zeros(len(js), dtype=bool)
    rejected: dict[str, int] = {}
    first_error = None
    for i, (_, msg) in enumerate(js):
        try:
            joints[i] = layout.positions(msg.name, msg.position)
        except JointError as exc:
            rejected['missing_joint'] = rejected.get('missing_joint', 0) + 1
            unmapped[i] = True
            first_error = first_error or exc
    if rejected.get('missing_joint') == len(js):
        raise BagError(
            f'{path}: no joint_states sample fits gripper {gripper_name or f"of {n_fingers} fingers"}: '
            f'{first_error}')
    stamps = np.array([header_stamp_ns(m) for _, m in js], dtype=np.int64)

    def actuator(topic_name):
        topic = names.bag_topic(topic_name)
        if topic not in rows or not rows[topic]:
            return None
        act_stamps = np.array([header_stamp_ns(m) for _, m in rows[topic]], dtype=np.int64)
        values = np.full((len(act_stamps), n_fingers), np.nan)
        for i, (_, msg) in enumerate(rows[topic]):
            try:
                values[i] = actuator_layout.actuator_values(msg.name, msg.effort)
            except JointError:
                pass      # NaN: the sample is dropped as non-finite where the model needs it
        return values_at(stamps, act_stamps, values)

    wrenches = {}
    for topic, items in rows.items():
        if topics[topic] == WRENCH_TYPE and items:
            wrenches[topic] = (np.array([header_stamp_ns(m) for _, m in items], dtype=np.int64),
                               np.array([_wrench_row(m) for _, m in items], dtype=float))
    return GripperBag(
        path=Path(path), stamps_ns=stamps,
        log_times_ns=np.array([t for t, _ in js], dtype=np.int64),
        joints=joints,
        actuator_current=actuator(names.ACTUATOR_CURRENT),
        actuator_pwm=actuator(names.ACTUATOR_PWM),
        wrenches=wrenches, rejected=rejected, topics=tuple(sorted(topics)), unmapped=unmapped,
    )


def _check_joint_names(path, js, layout: JointLayout, gripper_name: str):
    """A bag of another gripper (more fingers, other joints) is refused, not read in part."""
    known = set(layout.names)
    foreign = sorted({name for names_ in {tuple(m.name) for _, m in js} for name in names_} - known)
    if foreign:
        raise BagError(f'{path}: its joint_states carry joints the gripper '
                       f'{gripper_name or f"of {layout.n_fingers} fingers"} does not have: '
                       f'{excerpt(foreign)}; a bag of another gripper')


def wrench_cdr(stamp_ns: int, frame_id: str, fx: float, fz: float, tz: float) -> bytes:
    """CDR bytes of a WrenchStamped with the observable components set."""
    sec, nanosec = split_ns(stamp_ns)
    msg = WrenchStamped(
        header=Header(stamp=Time(sec=sec, nanosec=nanosec), frame_id=frame_id),
        wrench=Wrench(force=Vector3(x=float(fx), y=0.0, z=float(fz)),
                      torque=Vector3(x=0.0, y=0.0, z=float(tz))))
    return bytes(TYPESTORE.serialize_cdr(msg, WRENCH_TYPE))


def copy_connections(reader, writer) -> dict:
    """Every connection of `reader` added to `writer` as recorded: {reader conn id: writer conn}."""
    return {conn.id: writer.add_connection(
                conn.topic, conn.msgtype, msgdef=conn.msgdef.data, rihs01=conn.digest,
                serialization_format=conn.ext.serialization_format,
                offered_qos_profiles=conn.ext.offered_qos_profiles)
            for conn in reader.connections}


def copy_with_topic(in_path, out_path, topic: str, msgtype: str, messages) -> int:
    """Write out_path: every message of in_path plus `messages` [(log_time_ns, cdr_bytes)] on `topic`.

    Returns the number of messages written on the new topic.
    """
    out_path = Path(out_path)
    if out_path.exists():
        raise BagError(f'{out_path}: already exists; choose a new output path')
    reader = _open(in_path)
    try:
        if topic in {c.topic for c in reader.connections}:
            raise BagError(f'{in_path}: already has {topic}; refusing to write it twice')
        writer = Writer(out_path, version=9, storage_plugin=StoragePlugin.MCAP)
        writer.open()
        try:
            conn_map = copy_connections(reader, writer)
            new_conn = writer.add_connection(topic, msgtype, typestore=TYPESTORE,
                                             offered_qos_profiles=[CONTRACT_QOS])
            pending = sorted(messages, key=lambda m: m[0])
            k = 0
            for conn, log_time, raw in _messages(reader, in_path):
                while k < len(pending) and pending[k][0] <= log_time:
                    writer.write(new_conn, *pending[k])
                    k += 1
                writer.write(conn_map[conn.id], log_time, raw)
            for item in pending[k:]:
                writer.write(new_conn, *item)
        finally:
            writer.close()
    finally:
        reader.close()
    return len(pending)
