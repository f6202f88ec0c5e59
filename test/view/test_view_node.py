"""gripper_view live: the simulated gripper, the estimator and the controllers as their own
processes, the view beside them; its markers over DDS and its Foxglove server through a
real WebSocket client (test/support/foxglove_client.py) speaking the protocol."""
import socket
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from visualization_msgs.msg import Marker, MarkerArray

from gripper_view import scene
from gripper_view.robot import RobotModel, expand_xacro
from msg_conventions import names
from msg_conventions.ros import contract_qos, stamp_to_ns
from msg_conventions.wire import stamp_of
from test.support.foxglove_client import Client, free_port
from test.support.rosutil import NodeProcess, TestNode

GRIPPER = names.DEFAULT_GRIPPER
VIEW_READY = 'gripper view ready'


def colour(marker: Marker) -> tuple:
    return tuple(round(v, 3) for v in (marker.color.r, marker.color.g, marker.color.b, marker.color.a))


@pytest.fixture(scope='module')
def chain():
    """The driver (sim) -> estimator, the two controllers (disabled), and the view on a free port."""
    port = free_port()
    procs = [NodeProcess('gripper_driver.node', {'backend': 'sim'}),
             NodeProcess('force_estimator.node'),
             NodeProcess('compliance_controller.node'),
             NodeProcess('grip_controller.node'),
             NodeProcess('gripper_view.node', {'foxglove_port': port})]
    view = procs[-1]
    try:
        assert view.wait_for_output(VIEW_READY, 30), view.text()
        yield view, port
    finally:
        codes = [p.stop() for p in reversed(procs)]
        assert codes == [0] * len(procs), view.text()      # every node ends cleanly on Ctrl-C
    assert 'Traceback' not in view.text(), view.text()


class Watch:
    """Markers, wrenches and the view's diagnostics, as they arrive here."""

    def __init__(self, tn: TestNode, namespace: str = names.NAMESPACE):
        self.view = f'{namespace}/gripper_view:'
        self.markers, self.wrenches, self.diagnostics, self.descriptions = [], [], [], []
        node = tn.node
        self.subs = [
            node.create_subscription(MarkerArray, 'markers', lambda m: self.markers.append((time.monotonic(), m)),
                                     contract_qos()),
            node.create_subscription(WrenchStamped, names.INTERACTION_WRENCH,
                                     lambda m: self.wrenches.append(time.monotonic()), contract_qos()),
            node.create_subscription(DiagnosticArray, names.DIAGNOSTICS, self.on_diagnostics, 10),
            node.create_subscription(String, 'robot_description', lambda m: self.descriptions.append(m.data),
                                     QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                                durability=DurabilityPolicy.TRANSIENT_LOCAL))]
        assert tn.wait_matched(self.subs[0], self.subs[3])     # the view's

    def on_diagnostics(self, msg):
        for status in msg.status:
            if status.name.startswith(self.view):
                self.diagnostics.append({kv.key: kv.value for kv in status.values})

    def rate(self, times, seconds: float) -> float:
        now = time.monotonic()
        return sum(1 for t in times if t > now - seconds) / seconds

    def marker_rate(self, seconds: float) -> float:
        return self.rate([t for t, _ in self.markers], seconds)


def test_markers_come_at_least_ten_times_a_second_in_the_urdfs_frames(chain):
    view, _ = chain
    links = RobotModel(expand_xacro(GRIPPER)).links
    with TestNode() as tn:
        watch = Watch(tn)
        # the controllers report once a second: their states are drawn from their first report on
        assert tn.wait_until(lambda: watch.markers and any(
            m.ns == 'controller' and colour(m) == tuple(round(v, 3) for v in scene.COLOURS['disabled'])
            for m in watch.markers[-1][1].markers), 15), view.text()
        time.sleep(3.0)
        assert watch.marker_rate(3.0) >= 10.0
        frames = {m.header.frame_id for _, array in watch.markers for m in array.markers}
        assert frames <= links and frames == {names.DEFAULT_FRAME}
        last = watch.markers[-1][1].markers
        assert last[0].action == Marker.DELETEALL        # each frame replaces the last: nothing stale stays
        drawn = {}
        for m in last[1:]:
            drawn.setdefault(m.ns, set()).add(m.id)
        # the simulator's truth is drawn beside the estimate; each finger and its contact forces
        assert {'wrench', 'wrench_torque', 'wrench_truth', 'limb', 'limb_truth', 'status'} <= set(drawn)
        assert drawn['fingers'] == drawn['contact_normal'] == drawn['contact_tangential'] == {0, 1, 2, 3}
        # the grip controller reports disabled: the fingers are drawn as the fixed grasp (or slipping)
        fixed = {tuple(round(v, 3) for v in scene.COLOURS[s]) for s in ('fixed', 'slipping')}
        assert {colour(m) for m in last if m.ns == 'fingers'} <= fixed
        assert tn.wait_until(lambda: watch.descriptions, 10)
        assert watch.descriptions[0] == expand_xacro(GRIPPER)


def test_a_real_foxglove_client_gets_the_channels_and_their_messages(chain):
    _, port = chain
    with Client(port) as client:
        assert client.ws.subprotocol == 'foxglove.sdk.v1'
        assert client.server_info['op'] == 'serverInfo'
        wanted = [names.bag_topic(t) for t in (names.JOINT_STATES, names.INTERACTION_WRENCH, 'markers',
                                               'robot_description', 'view/transforms', names.GRIP_CMD)]
        wanted.append(names.DIAGNOSTICS)
        assert client.wait_for(lambda: set(wanted) <= set(client.channels)), sorted(client.channels)
        joint_channel = client.channels[names.bag_topic(names.JOINT_STATES)]
        assert (joint_channel['encoding'], joint_channel['schemaEncoding']) == ('cdr', 'ros2msg')
        assert joint_channel['schemaName'] == 'sensor_msgs/msg/JointState'
        assert 'MSG: std_msgs/Header' in joint_channel['schema']
        ids = client.subscribe(wanted[:5])
        assert client.wait_for(lambda: all(client.messages.get(i) for i in ids.values())), client.statuses
        joints = deserialize_message(client.received(ids[wanted[0]])[-1][2], JointState)
        assert list(joints.name) == list(names.joint_names(4)) and np.isfinite(joints.position).all()
        deserialize_message(client.received(ids[wanted[1]])[-1][2], WrenchStamped)
        markers = deserialize_message(client.received(ids[wanted[2]])[-1][2], MarkerArray)
        assert {m.header.frame_id for m in markers.markers} == {names.DEFAULT_FRAME}
        urdf = deserialize_message(client.received(ids[wanted[3]])[0][2], String).data
        assert urdf == expand_xacro(GRIPPER)       # sent on subscription: the topic is latched in ROS
        transforms = client.channels[wanted[4]]
        assert (transforms['encoding'], transforms['schemaName']) == ('protobuf', 'foxglove.FrameTransforms')
        # a frame transform carries its frame names as plain strings: every moving link is there
        payload = client.received(ids[wanted[4]])[-1][2]
        for link in ('finger1_proximal', 'finger4_distal', 'finger2_lever'):
            assert link.encode() in payload


def test_a_client_offering_both_names_of_the_protocol_gets_the_sdks(chain):
    _, port = chain
    with Client(port, subprotocols=('foxglove.websocket.v1', 'foxglove.sdk.v1')) as client:
        assert client.ws.subprotocol == 'foxglove.sdk.v1'
        assert client.wait_for(lambda: names.bag_topic('markers') in client.channels)


def test_bad_clients_disturb_neither_the_server_nor_other_clients_nor_the_chain(chain):
    """While clients subscribe to a channel that does not exist, send garbage and drop their
    connection mid-stream: the estimator answers without a stale gap, a watching client's
    stream goes on without a pause, the markers keep their rate and a new client is served."""
    view, port = chain
    topic = names.bag_topic(names.JOINT_STATES)
    with TestNode() as tn, Client(port) as watcher:
        watch = Watch(tn)
        samples, answered = [], set()
        deep = contract_qos()
        deep.depth = 1000            # this probe's executor may lag on a loaded machine: lose nothing
        probes = [tn.node.create_subscription(JointState, names.JOINT_STATES,
                                              lambda m: samples.append(stamp_to_ns(m.header.stamp)), deep),
                  tn.node.create_subscription(WrenchStamped, names.INTERACTION_WRENCH,
                                              lambda m: answered.add(stamp_to_ns(m.header.stamp)), deep)]
        assert tn.wait_matched(*probes)
        assert watcher.wait_for(lambda: topic in watcher.channels)
        (sid,) = watcher.subscribe([topic]).values()
        assert watcher.wait_for(lambda: watcher.count(sid) > 10)
        markers_before = watch.marker_rate(3.0)
        started, first = time.monotonic(), len(samples)
        for _ in range(3):
            with Client(port) as bad:
                assert bad.wait_for(lambda: topic in bad.channels)
                bad.send({'op': 'subscribe', 'subscriptions': [{'id': 1, 'channelId': 987654}]})
                assert bad.wait_for(lambda: bad.statuses), 'the server answers an unknown channel'
                assert bad.statuses[0]['level'] == 2          # an error status, to that client
                for garbage in ('not json', '{"op": "no such op"}', '{"op": "subscribe"}',
                                b'\x00\xff\x13 no such binary opcode', b'', '[' * 1000):
                    bad.send(garbage)
            # subscribes, then the connection is cut mid-stream without a close handshake
            dropper = Client(port)
            assert dropper.wait_for(lambda: topic in dropper.channels)
            (drop_sid,) = dropper.subscribe([topic]).values()
            assert dropper.wait_for(lambda: dropper.count(drop_sid) > 5)
            dropper.ws.socket.shutdown(socket.SHUT_RDWR)
            dropper.close()
        ended, last = time.monotonic(), len(samples)
        # the chain: the estimator answered the samples published meanwhile (the newest when
        # behind, docs/chain.md) with no gap the controller would take for stale input
        during = samples[first:last]
        assert len(during) > 10 and tn.wait_until(lambda: max(answered, default=0) >= during[-1], 5)
        kept = sorted(s for s in answered if during[0] <= s <= during[-1])
        assert max(np.diff([during[0], *kept, during[-1]])) <= names.MAX_INPUT_AGE * 1e9
        # the watching client: its stream went on, every sample it got one the driver sent
        got = [(arrival, stamp_of(payload)) for arrival, _, payload in watcher.received(sid)]
        arrivals = [a for a, _ in got if started <= a <= ended]
        assert not watcher.closed.is_set() and arrivals[-1] > ended - 0.5
        assert max(np.diff([started, *arrivals, ended])) < 1.0      # no pause of a second
        probed = set(samples)          # what the probe has received by now, from its first on
        assert {s for _, s in got if min(probed) <= s <= max(probed)} <= probed
        with Client(port) as late:                                  # a new client is served as the first was
            assert late.wait_for(lambda: topic in late.channels)
            (late_sid,) = late.subscribe([topic]).values()
            assert late.wait_for(lambda: late.count(late_sid) > 5)
        assert tn.wait_until(lambda: watch.diagnostics and int(watch.diagnostics[-1]['foxglove_subscribes']) >= 5, 5)
        time.sleep(max(0.0, 3.0 - (time.monotonic() - ended)))
        # the markers' rate over the 3 s since, as the first test measures it
        assert watch.marker_rate(3.0) >= 10.0, markers_before
    assert view.proc.poll() is None and 'Traceback' not in view.text()


def listening_ports(pid: int) -> set[int]:
    """The TCP ports process `pid` listens on (/proc: its sockets' inodes in LISTEN state)."""
    import os
    from pathlib import Path
    inodes = {os.readlink(f'/proc/{pid}/fd/{fd}')[8:-1] for fd in os.listdir(f'/proc/{pid}/fd')
              if os.readlink(f'/proc/{pid}/fd/{fd}').startswith('socket:[')}
    ports = set()
    for table in ('tcp', 'tcp6'):
        for line in Path(f'/proc/net/{table}').read_text().splitlines()[1:]:
            fields = line.split()
            if fields[3] == '0A' and fields[9] in inodes:
                ports.add(int(fields[1].rsplit(':', 1)[1], 16))
    return ports


def test_the_server_listens_on_foxglove_port(chain):
    view, port = chain
    assert listening_ports(view.proc.pid) == {port}


def test_port_zero_turns_the_server_off_and_the_markers_go_on():
    # a namespace of its own: the chain's view (same node name) runs on beside it
    # (and limb_pose:=false: the estimator is not asked for poses while the markers are watched)
    with NodeProcess('gripper_view.node', {'foxglove_port': 0, 'limb_pose': False}, namespace='/quiet') as view, \
            TestNode(namespace='/quiet') as tn:
        assert view.wait_for_output(VIEW_READY, 30), view.text()
        assert 'Foxglove: off' in view.text()
        watch = Watch(tn, '/quiet')
        assert tn.wait_until(lambda: len(watch.markers) > 20, 10)
        assert tn.wait_until(lambda: tn.node.count_subscribers('/quiet/joint_states') == 1, 10)
        assert tn.node.count_subscribers('/quiet/limb_pose') == 0
        assert listening_ports(view.proc.pid) == set()
        assert tn.wait_until(lambda: watch.diagnostics, 5) and watch.diagnostics[-1]['foxglove'] == 'off'
    assert view.proc.returncode == 0


def test_a_port_in_use_or_a_rate_below_ten_hertz_is_one_fatal_line():
    with socket.socket() as holder:
        holder.bind(('127.0.0.1', 0))
        holder.listen()
        taken = holder.getsockname()[1]
        for params, needle in (({'foxglove_port': taken}, "parameter 'foxglove_port': cannot serve on 127.0.0.1:"),
                               ({'rate': 5.0, 'foxglove_port': 0}, "parameter 'rate': must be within [10, 100] Hz")):
            view = NodeProcess('gripper_view.node', params)
            assert view.proc.wait(30) == 1, view.text()
            view.stop()
            fatal = [line for line in view.text().splitlines() if 'cannot start' in line]
            assert len(fatal) == 1 and needle in fatal[0], view.text()
            assert 'Traceback' not in view.text()


def test_nobody_watching_the_view_subscribes_to_nothing(chain):
    """limb_pose (which the estimator fits only while it has a subscriber) stands for every
    input: the view subscribes while its markers are watched, and lets go after."""
    topic = names.bag_topic(names.LIMB_POSE)
    with TestNode() as tn:
        assert tn.wait_until(lambda: tn.node.count_subscribers(topic) == 0, 15)
        watch = Watch(tn)
        assert tn.wait_until(lambda: tn.node.count_subscribers(topic) == 1, 15)
        for subscription in watch.subs:
            tn.node.destroy_subscription(subscription)
        assert tn.wait_until(lambda: tn.node.count_subscribers(topic) == 0, 15)
    with Client(chain[1]) as client:        # a Foxglove client's subscription is one too
        assert client.wait_for(lambda: topic in client.channels)
        client.subscribe([topic])
        with TestNode() as tn:
            assert tn.wait_until(lambda: tn.node.count_subscribers(topic) == 1, 15)

