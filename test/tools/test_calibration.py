"""Calibrating a gripper that is not one of the shipped two, as docs/calibration.md walks it:
recordings with a reference from a sensor in its own frame, `phri train`, `phri evaluate
--cv`, the model installed and run by the force_estimator node.

The recordings are `phri synth` runs of a gripper description written here (longer
proximal phalanges, a shorter servo lever, stiffer springs), turned into what a user
records: the joints at 100 Hz, and an F/T sensor under the gripper (frame `ft_sensor`,
rotated and offset from gripper_link, reporting the reaction) sampling halfway between
the joint samples.
"""
import shutil
import subprocess
import sys

import numpy as np
import pytest
import yaml
from geometry_msgs.msg import WrenchStamped as WrenchStampedMsg
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys.stores.ros2_kilted import builtin_interfaces__msg__Time as Time
from rosbags.typesys.stores.ros2_kilted import geometry_msgs__msg__Vector3 as Vector3
from rosbags.typesys.stores.ros2_kilted import geometry_msgs__msg__Wrench as Wrench
from rosbags.typesys.stores.ros2_kilted import geometry_msgs__msg__WrenchStamped as WrenchStamped
from rosbags.typesys.stores.ros2_kilted import std_msgs__msg__Header as Header
from sensor_msgs.msg import JointState

from force_estimator.analytical import AnalyticalModel
from force_estimator.training import cross_validate
from gripper_model.description import load_description
from msg_conventions import names
from msg_conventions.ros import contract_qos, stamp_to_ns
from msg_conventions.share import share_path
from phri_live import cli
from phri_tools.bagio import CONTRACT_QOS, TYPESTORE, WRENCH_TYPE, read_gripper_bag
from phri_tools.metrics import axis_metrics
from phri_tools.recordings import load_recordings
from phri_tools.reference import Reference, reference_at_samples, rotation_from_rpy
from test.support.paths import REPO
from test.support.rosutil import NodeProcess, TestNode

SENSOR_TOPIC = '/ft_sensor/wrench'
SENSOR_FRAME = 'ft_sensor'
RPY_DEG = (180.0, 0.0, 90.0)          # the sensor's axes in gripper_link
OFFSET_M = (0.01, 0.0, -0.06)         # its origin in gripper_link: 6 cm behind the palm
MOUNT = ['--truth-topic', SENSOR_TOPIC, '--truth-rpy', ','.join(map(str, RPY_DEG)),
         '--truth-offset', ','.join(map(str, OFFSET_M)), '--truth-reaction']
RECORDINGS = [(profile, seed) for profile in ('push_x', 'twist', 'cross', 'circle') for seed in (1, 2)]


def phri(*args, timeout=600):
    done = subprocess.run([sys.executable, '-m', 'phri_live.cli', *map(str, args)], cwd=REPO,
                          capture_output=True, text=True, timeout=timeout)
    assert done.returncode == 0, done.stdout + done.stderr
    return done.stdout


def own_gripper(directory):
    """A description other than the shipped two: other link lengths and springs."""
    description = yaml.safe_load(share_path('config', 'grippers', 'taislab_4f_compliant.yaml').read_text())
    description['name'] = 'workshop_4f'
    description['geometry'].update(a=0.046, d=0.044)
    description['return_spring']['stiffness'] = 80.0
    description['elastic_link']['stiffness'] = 900.0
    path = directory / 'workshop_4f.yaml'
    path.write_text(yaml.safe_dump(description))
    return path


def sensor_wrench_cdr(stamp_ns, wrench6):
    f, t = wrench6[:3], wrench6[3:]
    msg = WrenchStamped(
        header=Header(stamp=Time(sec=int(stamp_ns // 10**9), nanosec=int(stamp_ns % 10**9)), frame_id=SENSOR_FRAME),
        wrench=Wrench(force=Vector3(x=f[0], y=f[1], z=f[2]), torque=Vector3(x=t[0], y=t[1], z=t[2])))
    return bytes(TYPESTORE.serialize_cdr(msg, WRENCH_TYPE))


def in_sensor_frame(truth3):
    """gripper_link [fx, fz, τz] (the rest zero) -> what the sensor reports, in its frame."""
    R, p = rotation_from_rpy(*np.radians(RPY_DEG)), np.array(OFFSET_M)
    force = np.zeros((len(truth3), 3))
    torque = np.zeros((len(truth3), 3))
    force[:, 0], force[:, 2], torque[:, 2] = truth3[:, 0], truth3[:, 1], truth3[:, 2]
    f_s = force @ R                                   # R^T f
    t_s = (torque - np.cross(p, force)) @ R           # R^T (τ - p x f)
    return -np.hstack([f_s, t_s])                     # the sensor reports the reaction


def as_user_recording(synth_bag, out, n_fingers=4):
    """The joint topics at every second sample, the sensor at the samples in between."""
    bag = read_gripper_bag(synth_bag, n_fingers)
    truth = bag.wrench_at_samples(names.bag_topic(names.GROUND_TRUTH_WRENCH))
    joint_topics = {names.bag_topic(t) for t in (names.JOINT_STATES, names.ACTUATOR_CURRENT, names.ACTUATOR_PWM)}
    sensor = in_sensor_frame(truth)
    writer = Writer(out, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    with Reader(synth_bag) as reader:
        conns = {c.id: writer.add_connection(c.topic, c.msgtype, typestore=TYPESTORE,
                                             offered_qos_profiles=[CONTRACT_QOS])
                 for c in reader.connections if c.topic in joint_topics}
        ft = writer.add_connection(SENSOR_TOPIC, WRENCH_TYPE, typestore=TYPESTORE, offered_qos_profiles=[CONTRACT_QOS])
        index = {int(s): i for i, s in enumerate(bag.stamps_ns)}
        for conn, log_time, raw in reader.messages(connections=[c for c in reader.connections if c.id in conns]):
            i = index[log_time]
            if i % 2 == 0:
                writer.write(conns[conn.id], log_time, raw)
            elif conn.topic == names.bag_topic(names.JOINT_STATES):
                writer.write(ft, log_time, sensor_wrench_cdr(log_time, sensor[i]))
    writer.close()
    return truth


@pytest.fixture(scope='module')
def workshop(tmp_path_factory):
    """The user's gripper description and eight recordings of it, with their true wrench."""
    tmp = tmp_path_factory.mktemp('workshop')
    gripper = own_gripper(tmp)
    bags, truths = [], {}
    for profile, seed in RECORDINGS:
        synth = tmp / f'synth_{profile}_{seed}'
        assert cli.main(['synth', '--gripper', str(gripper), '--profile', profile, '--seed', str(seed),
                         '--duration', '8', '--rate', '200', str(synth)]) == 0
        bag = tmp / f'{profile}_{seed}'
        truths[bag.name] = as_user_recording(synth, bag)
        shutil.rmtree(synth)
        bags.append(bag)
    return tmp, gripper, bags, truths


def test_the_reference_is_moved_into_gripper_link_and_resampled_onto_the_joints(workshop):
    _, _, bags, truths = workshop
    bag = read_gripper_bag(bags[0], 4)
    reference = Reference(SENSOR_TOPIC, RPY_DEG, OFFSET_M, reaction=True, mount_given=True)
    resampled, report = reference_at_samples(bags[0], bag.stamps_ns, reference)
    truth = truths[bags[0].name]          # at 200 Hz; the joints are its even samples
    # Each joint sample lies halfway between two sensor samples: their mean, exactly.
    midpoints = (truth[1:-1:2] + truth[3::2]) / 2
    np.testing.assert_allclose(resampled[1:], midpoints[:len(resampled) - 1], rtol=0, atol=1e-9)
    assert np.isnan(resampled[0]).all()                  # before the sensor's first sample
    assert report.covered == len(bag.stamps_ns) - 1 and report.frame_id == SENSOR_FRAME


def pooled_rmse(estimates: dict, recordings) -> np.ndarray:
    """Per-axis RMSE over every held-out sample with a reference, as `phri evaluate --cv` pools it."""
    estimate = np.vstack([estimates[r.name] for r in recordings])
    truth = np.vstack([r.truth for r in recordings])
    return np.array([axis_metrics(estimate[:, k], truth[:, k]).rmse for k in range(3)])


def test_train_evaluate_install_and_run_on_a_gripper_of_ones_own(workshop):
    tmp, gripper, bags, _ = workshop
    model = tmp / 'workshop_4f_hybrid.npz'
    trained = phri('train', '--gripper', gripper, '--method', 'hybrid', *MOUNT, '--output', model, *bags)
    assert trained.count(f'reference {SENSOR_TOPIC} (frame {SENSOR_FRAME}') == len(bags)
    assert 'negated' in trained and 'workshop_4f' in trained

    cv = phri('evaluate', '--cv', '--gripper', gripper, '--methods', 'analytical,hybrid', *MOUNT, *bags)
    assert cv.count(f'reference {SENSOR_TOPIC}') == len(bags) and 'leave-one-recording-out over 8' in cv
    # On recordings it never saw, the hybrid beats the analytical model on every axis, pooled
    # (the same folds as the table printed, unrounded: on torque z the two are close).
    description = load_description(str(gripper))
    reference = Reference(SENSOR_TOPIC, RPY_DEG, OFFSET_M, reaction=True, mount_given=True)
    recordings = load_recordings(bags, description, reference)
    held_out, _ = cross_validate(recordings, description, 'hybrid')
    analytical = AnalyticalModel(description)
    hybrid_rmse = pooled_rmse(held_out, recordings)
    analytical_rmse = pooled_rmse({r.name: analytical.wrench(r.joints) for r in recordings}, recordings)
    assert (hybrid_rmse < analytical_rmse).all(), (hybrid_rmse, analytical_rmse)
    printed = next(line for line in cv.splitlines() if line.startswith('hybrid (linear)'))
    assert all(f'{v:.3f}' in printed for v in hybrid_rmse), printed     # the table says the same

    # Install it and run the node with it: the node's wrenches are `phri estimate`'s.
    installed = tmp / 'install' / 'share' / 'models' / model.name
    installed.parent.mkdir(parents=True)
    shutil.copy(model, installed)
    held_out = bags[-1]
    offline_bag = tmp / 'offline'
    phri('estimate', '--gripper', gripper, '--method', 'hybrid', '--model', installed, held_out, offline_bag)
    stamps, values = read_gripper_bag(offline_bag, 4).wrenches[names.bag_topic(names.INTERACTION_WRENCH)]
    params = {'gripper': str(gripper), 'method': 'hybrid', 'model_path': str(installed)}
    with NodeProcess('force_estimator.node', params) as node, TestNode('calibration_probe') as tn:
        assert node.wait_for_output('by the hybrid method'), node.text()
        online = feed_sample_by_sample(tn, held_out, set(stamps.tolist()))
        assert node.stop() == 0, node.text()
    np.testing.assert_allclose(np.array([online[s] for s in stamps.tolist()]), values, rtol=0, atol=1e-9)


def feed_sample_by_sample(tn, bag, answered: set) -> dict:
    """Publish the bag's joint topics into the node a sample at a time, in recorded order,
    waiting for the wrench of each sample that has one: nothing is lost to a busy machine
    (the estimate's history depends on every sample). Returns {stamp: (fx, fz, tz)}."""
    online = {}

    def on_wrench(m):
        online[stamp_to_ns(m.header.stamp)] = (m.wrench.force.x, m.wrench.force.z, m.wrench.torque.z)
    sub = tn.node.create_subscription(WrenchStampedMsg, names.INTERACTION_WRENCH, on_wrench,
                                      QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
    topics = [names.bag_topic(t) for t in (names.JOINT_STATES, names.ACTUATOR_CURRENT, names.ACTUATOR_PWM)]
    pubs = {t: tn.node.create_publisher(JointState, t, contract_qos()) for t in topics}
    assert tn.wait_matched(sub, *pubs.values())
    with Reader(bag) as reader:
        rows = [(c.topic, t, bytes(raw)) for c, t, raw in
                reader.messages(connections=[c for c in reader.connections if c.topic in pubs])]
    for k, (topic, log_time, raw) in enumerate(rows):
        pubs[topic].publish(raw)
        last_of_sample = k + 1 == len(rows) or rows[k + 1][1] != log_time
        if last_of_sample and log_time in answered:       # synth logs every message at its stamp
            assert tn.wait_until(lambda: log_time in online, timeout=10), f'no wrench for {log_time}'
    return online


def test_a_reference_that_cannot_be_used_is_named_in_one_line(workshop, capsys, tmp_path):
    _, gripper, bags, _ = workshop
    base = ['train', '--gripper', str(gripper), '--output', str(tmp_path / 'm.npz')]
    cases = [
        (['--truth-topic', '/arm/wrench'], f'no reference topic /arm/wrench (its WrenchStamped topics: {SENSOR_TOPIC}'),
        (['--truth-topic', SENSOR_TOPIC], f'is in frame {SENSOR_FRAME}, not gripper_link: give its mount'),
        (['--truth-topic', SENSOR_TOPIC, '--truth-rpy', '180,0'], '--truth-rpy \'180,0\': expected three numbers'),
        (['--truth-topic', names.bag_topic(names.JOINT_STATES), '--truth-rpy', '0,0,0'],
         'is a sensor_msgs/msg/JointState, not a geometry_msgs/msg/WrenchStamped'),
    ]
    for options, message in cases:
        assert cli.main([*base, *options, str(bags[0])]) == 2
        err = capsys.readouterr().err
        assert message in err and err.count('\n') == 1, err
    assert not (tmp_path / 'm.npz').exists()
