"""`phri record` and `phri play` over real DDS, in their own processes, against rclpy nodes here."""
import math
import shutil
import signal
import subprocess
import sys
import threading
import time

import pytest
import yaml
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.rosbag2 import Reader
from rosbags.rosbag2.storage_mcap import McapReader
from sensor_msgs.msg import JointState

from msg_conventions import names
from msg_conventions.ros import contract_qos, stamp_to_ns
from phri_live import cli
from phri_live.play import open_bag
from phri_live.record import MCAP_MESSAGE_OVERHEAD, partial_path
from phri_tools.bagio import TYPESTORE
from test.support.paths import REAL_BAGS, REPO
from test.support.rosutil import TestNode

JOINTS = list(names.joint_names(4))


class Phri:
    """`phri ARGS...` in its own process, its output collected as it comes."""

    def __init__(self, *args):
        self.proc = subprocess.Popen([sys.executable, '-m', 'phri_live.cli', *map(str, args)], cwd=REPO,
                                     stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        self.lines: list[str] = []
        self._reader = threading.Thread(target=lambda: self.lines.extend(self.proc.stdout), daemon=True)
        self._reader.start()

    def text(self) -> str:
        return ''.join(self.lines)

    def wait_for(self, needle: str, timeout: float = 20.0) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and self.proc.poll() is None:
            if needle in self.text():
                return True
            time.sleep(0.02)
        self._reader.join(timeout=1)
        return needle in self.text()

    def finish(self, sig=signal.SIGINT, timeout: float = 30.0) -> int:
        if self.proc.poll() is None and sig is not None:
            self.proc.send_signal(sig)
        try:
            self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        self._reader.join(timeout=2)
        return self.proc.returncode


def joint_state(i: int) -> JointState:
    msg = JointState(name=JOINTS, position=[i * 1e-3] * len(JOINTS))
    msg.header.stamp.sec, msg.header.stamp.nanosec = 1000 + i // 1000, (i % 1000) * 1000
    return msg


def bag_messages(path, topic):
    with Reader(path) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        return [(t, bytes(raw)) for _, t, raw in reader.messages(connections=conns)]


def publish_paced(publishers, count: int, rate: float):
    start = time.monotonic()
    for i in range(count):
        while time.monotonic() < start + i / rate:
            time.sleep(0.0005)
        for pub in publishers:
            pub.publish(joint_state(i))


@pytest.fixture
def probe():
    with TestNode('record_probe') as tn:
        yield tn


def test_record_loses_nothing_another_subscriber_sees_and_closes_on_ctrl_c(tmp_path, probe):
    out = tmp_path / 'session'
    js = probe.node.create_publisher(JointState, names.JOINT_STATES, contract_qos())
    current = probe.node.create_publisher(JointState, names.ACTUATOR_CURRENT, contract_qos())
    seen = []
    probe.node.create_subscription(JointState, names.JOINT_STATES, seen.append,
                                   QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
    recorder = Phri('record', out)
    try:
        assert recorder.wait_for(f'recording {names.bag_topic(names.JOINT_STATES)} '), recorder.text()
        assert recorder.wait_for(f'recording {names.bag_topic(names.ACTUATOR_CURRENT)} '), recorder.text()
        assert probe.wait_until(lambda: js.get_subscription_count() >= 2 and current.get_subscription_count() >= 1)
        # While it records, the target does not exist: only the partial recording beside it.
        assert not out.exists() and partial_path(out).is_dir()
        count, rate = 400, 200.0
        publish_paced([js, current], count, rate)
        assert probe.wait_until(lambda: len(seen) >= count, timeout=20)
        assert all(p.wait_for_all_acked() for p in (js, current))
    finally:
        code = recorder.finish()
    assert code == 0, recorder.text()
    assert out.is_dir() and not partial_path(out).exists()
    assert sorted(p.name for p in out.iterdir()) == ['metadata.yaml', 'session_0.mcap']
    recorded = bag_messages(out, names.bag_topic(names.JOINT_STATES))
    assert len(recorded) >= len(seen) == count
    stamps = [stamp_to_ns(TYPESTORE.deserialize_cdr(raw, 'sensor_msgs/msg/JointState').header.stamp)
              for _, raw in recorded]
    assert stamps == [stamp_to_ns(joint_state(i).header.stamp) for i in range(count)]   # in order
    assert len(bag_messages(out, names.bag_topic(names.ACTUATOR_CURRENT))) == count
    with Reader(out) as reader:
        conn = next(c for c in reader.connections if c.topic == names.bag_topic(names.JOINT_STATES))
        assert conn.msgtype == 'sensor_msgs/msg/JointState' and conn.ext.serialization_format == 'cdr'
        qos = conn.ext.offered_qos_profiles
        assert len(qos) == 1 and qos[0].reliability.name == 'RELIABLE' and qos[0].durability.name == 'VOLATILE'
        assert reader.message_count == 2 * count
    assert f'{out}: {2 * count} messages of 2 topics' in recorder.text()
    # The fields `ros2 bag info` reads from a version 9 bag.
    info = yaml.safe_load((out / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    assert info['relative_file_paths'] == ['session_0.mcap'] and info['message_count'] == 2 * count
    assert [f['path'] for f in info['files']] == ['session_0.mcap'] and info['files'][0]['message_count'] == 2 * count
    topics = {t['topic_metadata']['name']: t for t in info['topics_with_message_count']}
    meta = topics[names.bag_topic(names.JOINT_STATES)]
    assert meta['message_count'] == count and meta['topic_metadata']['serialization_format'] == 'cdr'
    assert meta['topic_metadata']['type_description_hash'].startswith('RIHS01_')
    assert meta['topic_metadata']['offered_qos_profiles'][0]['reliability'] == 'reliable'


def test_named_topics_of_the_contract_are_subscribed_before_any_publisher_appears(tmp_path, probe):
    out = tmp_path / 'early'
    topic = names.bag_topic(names.JOINT_STATES)
    recorder = Phri('record', out, names.JOINT_STATES, names.ACTUATOR_PWM)
    try:
        assert recorder.wait_for(f'recording {topic} (sensor_msgs/msg/JointState)'), recorder.text()
        # No publisher exists yet, and the graph already holds the recorder's subscription:
        # a driver started now is matched by discovery alone, as by any other subscriber.
        assert probe.node.count_publishers(topic) == 0
        assert probe.wait_until(lambda: probe.node.count_subscribers(topic) >= 1)
        js = probe.node.create_publisher(JointState, names.JOINT_STATES, contract_qos())
        assert recorder.wait_for(f'{topic}: a publisher matched (1 now)'), recorder.text()
        assert probe.wait_until(lambda: js.get_subscription_count() >= 1)
        publish_paced([js], 50, 200.0)
        assert js.wait_for_all_acked()
    finally:
        assert recorder.finish() == 0, recorder.text()
    recorded = [deserialize_message(raw, JointState) for _, raw in bag_messages(out, topic)]
    assert recorded == [joint_state(i) for i in range(50)]
    with Reader(out) as reader:           # only what came is in the bag, with the QoS offered
        (conn,) = reader.connections
        assert conn.topic == topic and conn.ext.offered_qos_profiles[0].reliability.name == 'RELIABLE'


def test_record_splits_by_size_and_stops_at_its_duration(tmp_path, probe):
    js = probe.node.create_publisher(JointState, names.JOINT_STATES, contract_qos())
    split = tmp_path / 'split'
    recorder = Phri('record', split, names.JOINT_STATES, '--max-size', '20K', '--split')
    try:
        assert recorder.wait_for('/gripper/joint_states: a publisher matched'), recorder.text()
        assert probe.wait_until(lambda: js.get_subscription_count() >= 1)
        publish_paced([js], 300, 500.0)
        assert js.wait_for_all_acked()
    finally:
        assert recorder.finish() == 0, recorder.text()
    files = sorted(p.name for p in split.glob('*.mcap'))
    # A file is full once it holds 20 KiB: that many messages each, the last one the rest.
    size = len(serialize_message(joint_state(0))) + MCAP_MESSAGE_OVERHEAD
    assert len(files) == math.ceil(300 / math.ceil(20 * 1024 / size)), files
    recorded = bag_messages(split, names.bag_topic(names.JOINT_STATES))
    assert len(recorded) == 300 and [t for t, _ in recorded] == sorted(t for t, _ in recorded)

    limited = tmp_path / 'limited'
    recorder = Phri('record', limited, '--duration', '0.5')
    assert recorder.finish(sig=None) == 0, recorder.text()      # it stops by itself
    assert (limited / 'metadata.yaml').is_file()


def test_a_killed_recording_never_looks_complete_and_still_plays(tmp_path, probe):
    out = tmp_path / 'cut'
    js = probe.node.create_publisher(JointState, names.JOINT_STATES, contract_qos())
    recorder = Phri('record', out, names.JOINT_STATES)
    try:
        assert recorder.wait_for('/gripper/joint_states: a publisher matched'), recorder.text()
        assert probe.wait_until(lambda: js.get_subscription_count() >= 1)
        publish_paced([js], 100, 200.0)
        partial = partial_path(out)
        # The recorder puts its chunks on disk as it goes: wait for all 100 to be there.
        assert probe.wait_until(lambda: _salvageable(partial) == 100, timeout=10)
    finally:
        recorder.finish(sig=signal.SIGKILL)
    assert not out.exists()
    assert not list(partial.rglob('metadata.yaml'))       # nothing there claims to be complete
    bag = open_bag(partial)
    assert 'did not finish' in bag.note
    played = [deserialize_message(raw, JointState) for _, _, raw in bag.messages({'/gripper/joint_states'})]
    assert played == [joint_state(i) for i in range(100)]


def _salvageable(partial):
    try:
        return sum(t.count for t in open_bag(partial).topics.values())
    except Exception:    # not yet anything on disk
        return 0


# ---------------------------------------------------------------- play
def _collect(tn, topic, msg_type=JointState, qos=None):
    received = []
    sub = tn.node.create_subscription(msg_type, topic, lambda raw: received.append((time.monotonic(), raw)),
                                      qos or QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE),
                                      raw=True)
    return sub, received


def test_play_republishes_in_order_with_the_recorded_qos_and_timing(tmp_path, probe):
    bag = REAL_BAGS / 'interT1'
    expected = bag_messages(bag, names.bag_topic(names.JOINT_STATES))
    _, received = _collect(probe, names.JOINT_STATES)
    player = Phri('play', bag, '--rate', '4', '--wait', '20', '--topics', names.bag_topic(names.JOINT_STATES))
    try:
        assert probe.wait_until(lambda: probe.node.count_publishers(names.JOINT_STATES) >= 1, timeout=20)
        info = probe.node.get_publishers_info_by_topic(names.bag_topic(names.JOINT_STATES))
        assert info and info[0].qos_profile.reliability == ReliabilityPolicy.RELIABLE
        assert info[0].qos_profile.durability == DurabilityPolicy.VOLATILE
        assert probe.wait_until(lambda: len(received) >= len(expected), timeout=60)
    finally:
        assert player.finish(sig=None) == 0, player.text()
    assert [raw for _, raw in received] == [raw for _, raw in expected]
    # Never faster than the recording allows: the span of arrivals is at least the recorded one / rate.
    recorded_span = (expected[-1][0] - expected[0][0]) * 1e-9
    assert received[-1][0] - received[0][0] >= recorded_span / 4 * 0.99
    assert f'played {len(expected)} messages on 1 topics' in player.text()


def test_play_with_clock_makes_recorded_stamps_current_for_a_sim_time_node(tmp_path):
    from rclpy.parameter import Parameter
    bag = tmp_path / 'synthetic'
    assert cli.main(['synth', '--duration', '2', '--rate', '50', '--profile', 'push_x', str(bag)]) == 0
    with TestNode('sim_time_probe') as tn:
        tn.node.set_parameters([Parameter('use_sim_time', Parameter.Type.BOOL, True)])
        ages = []

        def on_wrench(msg):
            ages.append((tn.node.get_clock().now().nanoseconds - stamp_to_ns(msg.header.stamp)) * 1e-9)
        from geometry_msgs.msg import WrenchStamped
        tn.node.create_subscription(WrenchStamped, names.GROUND_TRUTH_WRENCH, on_wrench,
                                    QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
        player = Phri('play', bag, '--clock', '--start', '0.5', '--wait', '20',
                      '--topics', names.bag_topic(names.GROUND_TRUTH_WRENCH))
        try:
            assert tn.wait_until(lambda: len(ages) >= 75, timeout=30), (len(ages), player.text())
        finally:
            assert player.finish(sig=None) == 0, player.text()
    # 2 s at 50 Hz from 0.5 s on: 75 wrenches, each judged against the bag's time as it was
    # recorded: not ahead of the clock, and younger than the controller's 0.1 s limit.
    assert len(ages) == 75
    assert all(0.0 <= age < 0.1 for age in ages), [(k, age) for k, age in enumerate(ages) if not 0.0 <= age < 0.1]


def test_play_of_a_truncated_real_bag_plays_up_to_its_last_complete_message(tmp_path, probe):
    source = REAL_BAGS / 'interT1' / 'interT1.mcap'
    topic = names.bag_topic(names.JOINT_STATES)
    intact = [raw for _, raw in bag_messages(REAL_BAGS / 'interT1', topic)]
    # Cut the file in the middle of its last chunk, as a power loss would while writing it.
    # Oracle from the intact file's own index: the messages of the chunks before that one.
    reader = McapReader(source)
    reader.open()
    channel = next(c.id for c in reader.connections if c.topic == topic)
    last = reader.chunks[-1]
    cut_at = last.chunk_start_offset + last.chunk_length // 2
    in_whole_chunks = sum(c.channel_count.get(channel, 0) for c in reader.chunks[:-1])
    reader.close()
    cut = tmp_path / 'interT1_cut'
    cut.mkdir()
    (cut / 'interT1_cut.mcap').write_bytes(source.read_bytes()[:cut_at])

    _, received = _collect(probe, names.JOINT_STATES)
    player = Phri('play', cut, '--rate', '4', '--wait', '20', '--topics', topic)
    assert player.finish(sig=None, timeout=60) == 0, player.text()
    assert 'playing the' in player.text() and 'cut short' in player.text()
    played = int(player.text().split('played ')[1].split()[0])
    # More than the whole chunks hold (the front of the cut one is read too), less than all.
    assert in_whole_chunks < played < len(intact)
    assert probe.wait_until(lambda: len(received) >= played, timeout=10)
    assert [raw for _, raw in received] == intact[:played]


def _one_line_error(capsys, argv) -> str:
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and 'Traceback' not in err, err
    return err


def test_play_refuses_another_grippers_bag_and_a_corrupt_one_in_one_line(tmp_path, capsys):
    two_finger = tmp_path / 'two_finger'
    assert cli.main(['synth', '--gripper', 'uma_2f_rigid', '--duration', '1', str(two_finger)]) == 0
    capsys.readouterr()
    assert 'another gripper than taislab_4f_compliant' in _one_line_error(capsys, ['play', str(two_finger)])
    junk = tmp_path / 'junk.mcap'
    junk.write_bytes(b'not a bag at all')
    assert 'not an MCAP file' in _one_line_error(capsys, ['play', str(junk)])
    assert 'no such bag' in _one_line_error(capsys, ['play', str(tmp_path / 'missing')])


def test_a_corrupt_bag_plays_up_to_the_damage_then_stops_in_one_line(tmp_path, probe, capsys):
    corrupt = tmp_path / 'corrupt'
    shutil.copytree(REAL_BAGS / 'interT2', corrupt)
    mcap = corrupt / 'interT2.mcap'
    data = bytearray(mcap.read_bytes())
    data[len(data) // 3:len(data) // 3 + 4096] = bytes(4096)      # a zeroed block mid-file
    mcap.write_bytes(bytes(data))
    topic = names.bag_topic(names.JOINT_STATES)
    intact = [raw for _, raw in bag_messages(REAL_BAGS / 'interT2', topic)]
    _, received = _collect(probe, names.JOINT_STATES)
    # Read as it plays: what comes before the damage goes out, then one line and exit 2.
    error = _one_line_error(capsys, ['play', str(corrupt), '--topics', topic, '--rate', '50', '--wait', '20'])
    assert f'{corrupt}: corrupt: ' in error and 'messages played)' in error
    played = int(error.split('(after ')[1].split()[0])
    assert 0 < played < len(intact)
    assert probe.wait_until(lambda: len(received) >= played, timeout=10)
    assert [raw for _, raw in received] == intact[:played]
