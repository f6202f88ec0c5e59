"""gripper_view node: the chain's topics in, `markers` and a Foxglove server out (docs/view.md).

Thin wrapper around the ROS-free scene (scene.py), robot model (robot.py) and Foxglove
bridge (bridge.py). It only subscribes, and only to what someone watches: the inputs of the
markers while `markers` (or the transforms) have a subscriber, any other topic while a
Foxglove client subscribes to its channel; nobody watching, it subscribes to nothing.
Subscriptions are best effort (a publisher of the chain never waits for the view or resends
to it) and raw: a message is kept as its CDR bytes and handed to the Foxglove server as they
are. Only the latest message of each input the markers draw is decoded, once per frame.
"""
import importlib
import sys
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Point, PoseStamped, Quaternion, Vector3Stamped, WrenchStamped
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from rclpy.time import Duration
from sensor_msgs.msg import JointState
from std_msgs.msg import ColorRGBA, String
from visualization_msgs.msg import Marker, MarkerArray

from gripper_model.description import DescriptionError, load_description
from msg_conventions import names
from msg_conventions.contact import ContactForcesError, contact_arrays
from msg_conventions.joints import JointError, JointLayout
from msg_conventions.params import load_spec
from msg_conventions.ros import Health, ParameterError, RateMeter, contract_qos, declare_parameters, run_node

from . import scene
from .robot import RobotModel, expand_xacro, joint_angles
from .schemas import SchemaError

SPEC = load_spec('gripper_view')     # gripper_view/parameters.yaml

# What the markers draw: relative topic -> type.
INPUTS = {
    names.JOINT_STATES: JointState, names.INTERACTION_WRENCH: WrenchStamped,
    names.GROUND_TRUTH_WRENCH: WrenchStamped, names.CONTACT_FORCES: JointState,
    names.INTENT: Vector3Stamped, names.LIMB_POSE: PoseStamped, names.GROUND_TRUTH_LIMB_POSE: PoseStamped,
    names.DIAGNOSTICS: DiagnosticArray,
}
MARKERS = 'markers'
ROBOT_DESCRIPTION = 'robot_description'
TRANSFORMS = 'view/transforms'     # foxglove.FrameTransforms of every URDF link, Foxglove only
MARKER_TYPES = {scene.ARROW: Marker.ARROW, scene.LINE_STRIP: Marker.LINE_STRIP, scene.LINE_LIST: Marker.LINE_LIST,
                scene.CYLINDER: Marker.CYLINDER, scene.SPHERE: Marker.SPHERE, scene.TEXT: Marker.TEXT_VIEW_FACING}


def view_qos() -> QoSProfile:
    """Best effort, KEEP_LAST 10: matches the contract's reliable publishers without asking
    them for acknowledgements or resends."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=names.QOS_DEPTH,
                      reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE)


def latched_qos() -> QoSProfile:
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


class Feed:
    """The latest message of one topic, as bytes, and when it arrived."""

    def __init__(self, msg_type):
        self.msg_type = msg_type
        self.data = None
        self.arrival = -float('inf')
        self.count = 0
        self._decoded = (None, None)

    def latest(self, now: float, max_age: float):
        """The latest message decoded (once), or None if none arrived within max_age."""
        if self.data is None or now - self.arrival > max_age:
            return None
        if self._decoded[0] != self.count:
            self._decoded = (self.count, deserialize_message(self.data, self.msg_type))
        return self._decoded[1]


def message_class(type_name: str):
    """'pkg/msg/Type' -> the message class; SchemaError if it cannot be imported."""
    package, kind, name = (type_name.split('/') + ['', ''])[:3]
    try:
        return getattr(importlib.import_module(f'{package}.{kind}'), name)
    except (ImportError, AttributeError, ValueError) as exc:
        raise SchemaError(f'{type_name}: {exc}') from exc


def to_marker(shape: scene.Shape, frame: str, stamp, lifetime) -> Marker:
    m = Marker(ns=shape.ns, id=shape.id, type=MARKER_TYPES[shape.kind], action=Marker.ADD,
               text=shape.text, frame_locked=True, lifetime=lifetime)
    m.header.frame_id, m.header.stamp = frame, stamp
    m.scale.x, m.scale.y, m.scale.z = (float(v) for v in shape.scale)
    m.color = ColorRGBA(r=shape.colour[0], g=shape.colour[1], b=shape.colour[2], a=shape.colour[3])
    if shape.kind in (scene.ARROW, scene.LINE_STRIP, scene.LINE_LIST):
        m.points = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in shape.points]
        m.pose.orientation.w = 1.0
    else:
        x, y, z = (float(v) for v in shape.points[0])
        m.pose.position = Point(x=x, y=y, z=z)
        qx, qy, qz, qw = shape.orientation
        m.pose.orientation = Quaternion(x=qx, y=qy, z=qz, w=qw)
    return m


def wrench_values(msg: WrenchStamped) -> np.ndarray:
    w = msg.wrench
    return np.array([w.force.x, w.force.z, w.torque.z])


def planar_pose(msg: PoseStamped) -> np.ndarray:
    p, q = msg.pose.position, msg.pose.orientation
    return np.array([p.x, p.z, 2.0 * np.arctan2(q.z, q.w)])


class GripperViewNode(Node):

    def __init__(self):
        super().__init__('gripper_view')
        p = declare_parameters(self, SPEC)
        self.description = load_description(p['gripper'])
        self.robot = RobotModel(expand_xacro(self.description.name, p['prefix']))
        self.prefix = p['prefix']
        self.frame = p['prefix'] + names.DEFAULT_FRAME
        self.stale_after = p['stale_after']
        self.scales = scene.Scales(force=p['force_scale'], torque=p['torque_scale'], mu=p['mu'])
        self.layout = JointLayout(self.description.n_fingers, self.description.measured_joints)
        self.lifetime = Duration(seconds=max(0.5, 5.0 / p['rate'])).to_msg()
        self.markers_topic = self.resolve_topic_name(MARKERS)
        self.markers = self.create_publisher(MarkerArray, MARKERS, contract_qos())
        self.description_topic = self.resolve_topic_name(ROBOT_DESCRIPTION)
        self.description_msg = String(data=self.robot.urdf)
        self.own_topics = {self.markers_topic}
        if p['publish_description']:
            self.own_topics.add(self.description_topic)
            self.create_publisher(String, ROBOT_DESCRIPTION, latched_qos()).publish(self.description_msg)
        self.namespace_prefix = self.get_namespace().rstrip('/') + '/'
        self.feeds: dict[str, Feed] = {}
        self.subscriptions_by_topic: dict[str, object] = {}
        self.inputs_topics = {self.resolve_topic_name(t) for t in INPUTS
                              if p['limb_pose'] or t != names.LIMB_POSE}
        self.watching = False                    # anyone watching the markers or the transforms
        self.dropped: dict[str, int] = {}
        self.states: dict[str, tuple] = {}       # the controllers' states: (value, arrival)
        self.unserved: dict[str, str] = {}       # topic -> why it is not served
        self.published = 0
        self._rate = RateMeter()

        self.bridge = None
        if p['foxglove_port']:
            self.bridge = self._start_bridge(p['foxglove_port'], p['foxglove_host'])
        for topic, msg_type in INPUTS.items():
            self.serve(self.resolve_topic_name(topic), msg_type)
        if not p['publish_description']:       # robot_state_publisher's, forwarded: always held
            self.serve(self.description_topic, String)
            self.inputs_topics.add(self.description_topic)
        if self.bridge is not None:
            for topic in self.own_topics:
                self.serve_own(topic)
            self.create_timer(p['discovery_period'], self.discover)
        self.create_timer(1.0 / p['rate'], self.tick)
        self.health = Health(self, 'view', p['diagnostics_period'], self.report)
        where = 'off (foxglove_port 0)' if self.bridge is None else self.url
        self.get_logger().info(
            f'gripper view ready: {self.description.name}, markers on {self.markers_topic} in {self.frame} at '
            f'{p["rate"]:g} Hz; Foxglove: {where}')

    def _start_bridge(self, port: int, host: str):
        from .bridge import Bridge
        try:
            bridge = Bridge(port, host, f'phri_gripper {self.get_fully_qualified_name()}',
                            self.resolve_topic_name(TRANSFORMS))
        except RuntimeError as exc:
            raise ParameterError(f"parameter 'foxglove_port': cannot serve on {host}:{port}: {exc}") from exc
        self.url = f'ws://{"localhost" if host in ("127.0.0.1", "0.0.0.0") else host}:{bridge.port}'
        return bridge

    # -- topics -------------------------------------------------------------------------

    def serve(self, topic: str, msg_type, type_name: str | None = None):
        """Offer `topic` to Foxglove clients and keep a feed of it; subscribed while watched (`sync`)."""
        type_name = type_name or f'{msg_type.__module__.split(".")[0]}/msg/{msg_type.__name__}'
        if self.bridge is not None:
            try:
                self.bridge.add_ros_topic(topic, type_name)
            except SchemaError as exc:
                self.unserved[topic] = str(exc)
        self.feeds[topic] = Feed(msg_type)

    def sync(self):
        """Subscribe to what someone watches now and to nothing else."""
        bridge = self.bridge
        self.watching = self.markers.get_subscription_count() > 0 or (
            bridge is not None and (bridge.watched(self.markers_topic) or bridge.transforms.has_sinks()))
        wanted = set(self.inputs_topics) if self.watching else set()
        if self.description_topic in self.feeds:
            wanted.add(self.description_topic)
        if bridge is not None:
            wanted |= {t for t in self.feeds if bridge.watched(t)}
        for topic in wanted - self.subscriptions_by_topic.keys():
            feed = self.feeds[topic]
            qos = latched_qos() if topic == self.description_topic else view_qos()
            self.subscriptions_by_topic[topic] = self.create_subscription(
                feed.msg_type, topic, lambda data, t=topic, f=feed: self.on_message(t, f, data), qos, raw=True)
        for topic in self.subscriptions_by_topic.keys() - wanted:
            self.destroy_subscription(self.subscriptions_by_topic.pop(topic))

    def serve_own(self, topic: str):
        type_name = 'std_msgs/msg/String' if topic == self.description_topic else 'visualization_msgs/msg/MarkerArray'
        try:
            self.bridge.add_ros_topic(topic, type_name)
        except SchemaError as exc:
            self.unserved[topic] = str(exc)

    def on_message(self, topic: str, feed: Feed, data: bytes):
        feed.data, feed.arrival, feed.count = data, time.monotonic(), feed.count + 1
        if topic == names.DIAGNOSTICS:
            self.read_diagnostics(data)
        if self.bridge is not None:
            self.bridge.forward(topic, data, time.time_ns())

    def discover(self):
        """Serve every topic of the namespace (and /diagnostics) not served yet."""
        for topic, types in self.get_topic_names_and_types():
            if topic in self.feeds or topic in self.own_topics or topic in self.unserved:
                continue
            if not topic.startswith(self.namespace_prefix):
                continue
            try:
                self.serve(topic, message_class(types[0]), types[0])
            except SchemaError as exc:
                self.unserved[topic] = str(exc)
                self.health.log_first('unserved_topic', f'not serving {topic} to Foxglove: {exc}')

    # -- one frame ----------------------------------------------------------------------

    def inputs(self) -> scene.Inputs:
        now = time.monotonic()

        def latest(topic):
            return self.feeds[self.resolve_topic_name(topic)].latest(now, self.stale_after)
        found = scene.Inputs()
        joints = latest(names.JOINT_STATES)
        if joints is not None:
            found.joints = self.checked('joint_states', lambda: self.layout.positions(joints.name, joints.position),
                                        JointError, finite=False)
        for topic, field in ((names.INTERACTION_WRENCH, 'wrench'), (names.GROUND_TRUTH_WRENCH, 'wrench_truth')):
            msg = latest(topic)
            if msg is not None:
                setattr(found, field, self.checked(topic, lambda: wrench_values(msg)))
        for topic, field in ((names.LIMB_POSE, 'limb'), (names.GROUND_TRUTH_LIMB_POSE, 'limb_truth')):
            msg = latest(topic)
            if msg is not None:
                setattr(found, field, self.checked(topic, lambda: planar_pose(msg)))
        intent = latest(names.INTENT)
        if intent is not None:
            found.intent = self.checked('intent', lambda: np.array([intent.vector.x, intent.vector.z]))
        contact = latest(names.CONTACT_FORCES)
        if contact is not None:
            found.contact = self.checked('contact_forces', lambda: np.array(contact_arrays(
                contact.name, contact.effort, self.description.n_fingers)), ContactForcesError)
        found.controller = self.fresh_state('controller', now)
        found.grip = self.fresh_state('grip', now) or {}
        return found

    def fresh_state(self, which: str, now: float):
        value, arrival = self.states.get(which, (None, -float('inf')))
        # a node reports every diagnostics_period (1 s by default): three periods missed is gone
        return value if now - arrival <= max(3.0, self.stale_after) else None

    def read_diagnostics(self, data: bytes):
        """The controllers' states from their /diagnostics statuses (each node reports its own,
        about once a second, so every message is read, not only the latest)."""
        try:
            msg = deserialize_message(data, DiagnosticArray)
        except Exception as exc:      # rclpy raises a bare exception type for bad CDR
            return self.drop('bad_diagnostics', str(exc))
        now = time.monotonic()
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            if status.name.startswith(f'{self.namespace_prefix}compliance_controller:') and 'state' in values:
                self.states['controller'] = (values['state'], now)
            elif status.name.startswith(f'{self.namespace_prefix}grip_controller:'):
                self.states['grip'] = ({'enabled': values.get('enabled') == 'True',
                                        'at_bound': values.get('at_comfort_bound') == 'True'}, now)

    def checked(self, cause: str, read, errors=(), finite: bool = True):
        """read() if it succeeds with finite numbers, else None, counted by cause."""
        try:
            value = read()
        except (ValueError, *errors) as exc:
            return self.drop(f'bad_{cause.replace("/", "_")}', str(exc))
        if finite and not np.isfinite(value).all():
            return self.drop(f'non_finite_{cause.replace("/", "_")}', 'a value is NaN or infinite')
        return value

    def drop(self, cause: str, detail: str):
        self.dropped[cause] = self.dropped.get(cause, 0) + 1
        self.health.log_first(cause, f'not drawing this input ({cause}): {detail}')
        return None

    def tick(self):
        self.sync()
        if self.bridge is not None and self.description_topic in self.bridge.listener.take_new_subscriptions():
            # latched in ROS; a client that subscribes later gets it again here
            feed = self.feeds.get(self.description_topic)
            data = feed.data if feed is not None else serialize_message(self.description_msg)
            if data is not None:
                self.bridge.forward(self.description_topic, data, time.time_ns())
        if not self.watching:
            return
        inputs = self.inputs()
        stamp = self.get_clock().now().to_msg()
        array = MarkerArray(markers=[Marker(action=Marker.DELETEALL, ns='')])
        array.markers[0].header.frame_id = self.frame
        array.markers += [to_marker(s, self.frame, stamp, self.lifetime)
                          for s in scene.scene(self.description, inputs, self.scales)]
        self.markers.publish(array)
        self.published += 1
        if self.bridge is None:
            return
        if self.bridge.watched(self.markers_topic):
            self.bridge.forward(self.markers_topic, serialize_message(array), time.time_ns())
        if inputs.joints is not None:
            angles = joint_angles(self.description, inputs.joints, self.prefix)
            self.bridge.send_transforms(self.robot.transforms(angles), self.get_clock().now().nanoseconds)

    def report(self):
        rate = self._rate.rate(self.published, time.monotonic())
        joint_feed = self.feeds[self.resolve_topic_name(names.JOINT_STATES)]
        level, message = names.OK, 'drawing'
        if not self.watching:
            message = 'idle: nobody watches the markers (subscribed only to what Foxglove clients watch)'
        elif time.monotonic() - joint_feed.arrival > self.stale_after:
            level, message = names.WARN, 'waiting for joint_states'
        values = {'markers_published': self.published, 'marker_rate_hz': f'{rate:.1f}',
                  'foxglove': 'off' if self.bridge is None else self.url,
                  'topics_subscribed': len(self.subscriptions_by_topic)}
        if self.bridge is not None:
            counts = dict(self.bridge.listener.counts)
            values.update({'foxglove_clients_watching': self.bridge.clients(),
                           'foxglove_subscribes': counts['subscribes'],
                           'foxglove_unsubscribes': counts['unsubscribes'],
                           'foxglove_messages_forwarded': self.bridge.forwarded,
                           'topics_served': len(self.bridge.channels), 'topics_not_served': len(self.unserved)})
        values.update({f'received_{t.removeprefix(self.namespace_prefix).replace("/", "_")}': f.count
                       for t, f in sorted(self.feeds.items())})
        values.update({f'dropped_{cause}': n for cause, n in sorted(self.dropped.items())})
        return level, message, self.description.name, values

    def destroy_node(self):
        if self.bridge is not None:
            self.bridge.close()
            self.bridge = None
        return super().destroy_node()


def main(args=None) -> int:
    return run_node(GripperViewNode, args, (DescriptionError,), 'gripper_view')


if __name__ == '__main__':
    sys.exit(main())
