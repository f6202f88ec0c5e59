"""`phri synth` bags: deterministic, complete, readable by the project's own tools."""
import math

import numpy as np
import pytest
from rosbags.rosbag2 import Reader

from msg_conventions import names
from phri_live import cli
from phri_tools.bagio import TYPESTORE, read_gripper_bag


def synth(path, *extra):
    return cli.main(['synth', '--duration', '2', *extra, str(path)])


def bag_bytes(path):
    return {p.name: p.read_bytes() for p in sorted(path.iterdir())}


def test_same_seed_writes_the_same_bag_bit_for_bit(tmp_path):
    (tmp_path / 'a').mkdir(), (tmp_path / 'b').mkdir(), (tmp_path / 'c').mkdir()
    args = ('--profile', 'circle', '--seed', '7', '--realism', 'full')
    assert synth(tmp_path / 'a' / 'bag', *args) == 0
    assert synth(tmp_path / 'b' / 'bag', *args) == 0
    assert synth(tmp_path / 'c' / 'bag', '--profile', 'circle', '--seed', '8') == 0
    first = bag_bytes(tmp_path / 'a' / 'bag')
    assert first == bag_bytes(tmp_path / 'b' / 'bag')
    assert first != bag_bytes(tmp_path / 'c' / 'bag')


@pytest.mark.parametrize('gripper,n', [('taislab_4f_compliant', 4), ('uma_2f_rigid', 2)])
def test_bag_has_every_driver_topic_and_the_truth(tmp_path, gripper, n):
    path = tmp_path / 'bag'
    assert synth(path, '--gripper', gripper, '--profile', 'cross', '--rate', '50') == 0
    bag = read_gripper_bag(path, n)
    samples = 100   # 2 s at 50 Hz
    assert len(bag.stamps_ns) == samples and not bag.rejected
    np.testing.assert_array_equal(np.diff(bag.stamps_ns), 20_000_000)
    np.testing.assert_array_equal(bag.stamps_ns, bag.log_times_ns)
    assert np.isfinite(bag.joints).all()
    assert np.isfinite(bag.actuator_current).all() and np.isfinite(bag.actuator_pwm).all()
    assert np.all(np.abs(bag.actuator_pwm) <= 1)
    truth = bag.wrench_at_samples(names.bag_topic(names.GROUND_TRUTH_WRENCH))
    assert np.isfinite(truth).all()

    reader = Reader(path)
    reader.open()
    try:
        topics = {c.topic: c for c in reader.connections}
        assert set(topics) == {names.bag_topic(t) for t in (
            names.JOINT_STATES, names.ACTUATOR_CURRENT, names.ACTUATOR_PWM,
            names.GROUND_TRUTH_WRENCH, names.GROUND_TRUTH_LIMB_POSE)}
        for conn in topics.values():
            qos = conn.ext.offered_qos_profiles[0]
            assert (qos.reliability.name, qos.durability.name, qos.history.name, qos.depth) == \
                ('RELIABLE', 'VOLATILE', 'KEEP_LAST', 10)
        first = {}
        for conn, _, raw in reader.messages():
            first.setdefault(conn.topic, TYPESTORE.deserialize_cdr(raw, conn.msgtype))
    finally:
        reader.close()
    js = first[names.bag_topic(names.JOINT_STATES)]
    assert tuple(js.name) == names.joint_names(n) and len(js.velocity) == 0 and len(js.effort) == 0
    current = first[names.bag_topic(names.ACTUATOR_CURRENT)]
    assert tuple(current.name) == names.actuator_joint_names(n) and len(current.position) == 0
    pose = first[names.bag_topic(names.GROUND_TRUTH_LIMB_POSE)].pose
    assert pose.orientation.x == 0 and pose.orientation.y == 0
    assert math.isclose(pose.orientation.z ** 2 + pose.orientation.w ** 2, 1.0)
    assert js.header.frame_id == names.DEFAULT_FRAME


def test_phri_evaluate_reads_a_synthetic_bag(tmp_path, capsys):
    """The estimator on an ideal bag: Fx within 2 % of its range (the same physics)."""
    path = tmp_path / 'bag'
    assert synth(path, '--profile', 'push_x', '--realism', 'ideal') == 0
    capsys.readouterr()
    assert cli.main(['evaluate', str(path)]) == 0
    out = capsys.readouterr().out
    row = next(line for line in out.splitlines() if 'force_x' in line)
    rmse = float(row.split()[-4])
    bag = read_gripper_bag(path, 4)
    spread = np.ptp(bag.wrench_at_samples(names.bag_topic(names.GROUND_TRUTH_WRENCH))[:, 0])
    assert rmse <= 0.02 * spread


def test_synth_rejects_bad_arguments_with_a_clear_error(tmp_path, capsys):
    assert synth(tmp_path / 'x', '--realism', 'wind') == 2
    assert 'unknown realism' in capsys.readouterr().err
    assert synth(tmp_path / 'y', '--gripper', 'no_such_gripper') == 2
    (tmp_path / 'exists').mkdir()
    assert synth(tmp_path / 'exists') == 2
    assert 'already exists' in capsys.readouterr().err
