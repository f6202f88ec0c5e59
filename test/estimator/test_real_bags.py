"""The analytical estimate on the authors' real recordings, and the offline tools on them.

Where the model is the same, our estimate is the authors' own, sample for sample: their
forces to 1e-4 N (they logged single-precision values: 16 N carries ~1e-6 N of rounding,
and the angles they started from less; the worst difference measured is 2.2e-5 N) and
their torque to 1e-5 N·m, in the interaction recordings after the one known difference,
their pair distance D = 0.075 m where we use the published 0.080 m (docs/model.md): their
torque is ours times 0.075 / 0.080 there. A bug of a few per cent anywhere in the model
breaks this by orders of magnitude more than the tolerance. The acceptance bound on top:
on the axis each recording exercises, our RMSE against ground truth is at most 1.1x the
authors' baseline RMSE and our estimate correlates with theirs at r >= 0.95.
"""
import subprocess
import sys

import numpy as np
import pytest
import yaml
from rosbags.rosbag2 import Reader

from gripper_model.description import load_description
from msg_conventions import names
from phri_tools.bagio import read_gripper_bag
from phri_tools.metrics import axis_metrics
from phri_tools.offline import estimate_bag
from test.support.bagutil import write_joint_state_bag
from test.support.paths import REAL_BAGS, REPO

# Axis each recording exercises (bags/real/README.md); column of the wrench arrays.
EXERCISED = {'interY1': 0, 'interY2': 0, 'interT1': 2, 'interT2': 2, 'interT3': 2,
             'interZ1': 1, 'interZ2': 1, 'complY1': 0, 'complT1': 2}
FOUR_FINGER = load_description('taislab_4f_compliant')
GT = names.bag_topic(names.GROUND_TRUTH_WRENCH)
BASELINE = names.bag_topic(names.BASELINE_WRENCH)
FORCE_TOLERANCE, TORQUE_TOLERANCE = 1e-4, 1e-5      # N, N·m (module docstring)
AUTHORS_PAIR_DISTANCE = {'inter': 0.075, 'compl': 0.080}   # m, what their live estimate used


@pytest.mark.parametrize('bag_name', sorted(EXERCISED))
def test_analytical_lands_where_the_authors_did(bag_name):
    result = estimate_bag(REAL_BAGS / bag_name, FOUR_FINGER)
    axis = EXERCISED[bag_name]
    truth = result.bag.wrench_at_samples(GT)[:, axis]
    baseline = result.bag.wrench_at_samples(BASELINE)[:, axis]
    ours = result.wrench[:, axis]
    assert result.valid.all()
    theirs = result.bag.wrench_at_samples(BASELINE)
    ours_d = np.ptp([place.y for place in FOUR_FINGER.layout])          # 0.080 m
    torque_scale = AUTHORS_PAIR_DISTANCE[bag_name[:5]] / ours_d
    np.testing.assert_allclose(result.wrench[:, :2], theirs[:, :2], rtol=0, atol=FORCE_TOLERANCE)
    np.testing.assert_allclose(torque_scale * result.wrench[:, 2], theirs[:, 2], rtol=0, atol=TORQUE_TOLERANCE)
    assert axis_metrics(ours, truth).rmse <= 1.1 * axis_metrics(baseline, truth).rmse
    assert axis_metrics(ours, baseline).correlation >= 0.95


def _phri(*args):
    return subprocess.run([sys.executable, '-m', 'phri_live.cli', *map(str, args)],
                          cwd=REPO, capture_output=True, text=True, timeout=120)


def test_phri_estimate_writes_every_topic_plus_one_wrench_per_sample(tmp_path):
    out = tmp_path / 'estimated'
    run = _phri('estimate', '--gripper', 'taislab_4f_compliant', REAL_BAGS / 'complT1', out)
    assert run.returncode == 0, run.stderr
    with Reader(REAL_BAGS / 'complT1') as source, Reader(out) as written:
        source_counts = {c.topic: c.msgcount for c in source.connections}
        written_counts = {c.topic: c.msgcount for c in written.connections}
    metadata = yaml.safe_load((out / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert (metadata['version'], metadata['storage_identifier']) == (9, 'mcap')
    topic = names.bag_topic(names.INTERACTION_WRENCH)
    assert written_counts.pop(topic) == source_counts[names.bag_topic(names.JOINT_STATES)]
    assert written_counts == source_counts
    estimated = read_gripper_bag(out, 4)
    stamps, values = estimated.wrenches[topic]
    np.testing.assert_array_equal(stamps, estimated.stamps_ns)
    np.testing.assert_array_equal(values, estimate_bag(REAL_BAGS / 'complT1', FOUR_FINGER).wrench)


def test_phri_evaluate_prints_ours_and_the_baseline_and_plots(tmp_path):
    plot = tmp_path / 'interY1.png'
    run = _phri('evaluate', '--plot', plot, REAL_BAGS / 'interY1')
    assert run.returncode == 0, run.stderr
    lines = run.stdout.splitlines()
    ours = [line for line in lines if line.startswith('analytical (ours)')]
    theirs = [line for line in lines if line.startswith('baseline (authors)')]
    assert [line.split()[2] for line in ours[:3]] == list(names.WRENCH_AXES)
    assert len(ours) == len(theirs) == 4 and 'binary' in ours[3] and 'binary' in theirs[3]
    assert plot.stat().st_size > 10_000


def test_phri_evaluate_scores_a_recorded_estimate_like_the_one_it_computes(tmp_path):
    out = tmp_path / 'estimated'
    assert _phri('estimate', REAL_BAGS / 'interT2', out).returncode == 0
    direct = _phri('evaluate', REAL_BAGS / 'interT2')
    recorded = _phri('evaluate', '--topic', '/gripper/interaction_wrench', out)
    assert direct.returncode == 0 and recorded.returncode == 0, recorded.stderr
    rows = lambda run, label: [line[len(label):].split() for line in run.stdout.splitlines()  # noqa: E731
                               if line.startswith(label)]
    # The recorded topic holds the very numbers `evaluate` computes: same table, same intent row.
    assert rows(recorded, '/gripper/interaction_wrench') == rows(direct, 'analytical (ours)')
    assert len(rows(recorded, '/gripper/interaction_wrench')) == 4        # three axes + intent
    assert rows(recorded, 'baseline (authors)') == rows(direct, 'baseline (authors)')
    missing = _phri('evaluate', '--topic', '/gripper/nothing_here', REAL_BAGS / 'interT2')
    assert missing.returncode == 2 and 'no /gripper/nothing_here topic' in missing.stderr
    assert '/gripper/ground_truth/wrench' in missing.stderr and 'Traceback' not in missing.stderr


def test_a_bag_without_joint_states_is_a_clear_error(tmp_path):
    bag = write_joint_state_bag(tmp_path / 'elsewhere', [(10**9, names.joint_names(4), np.zeros(12))],
                                topic='/other/joint_states')
    run = _phri('estimate', bag, tmp_path / 'out')
    assert run.returncode == 2
    assert 'no /gripper/joint_states topic' in run.stderr and 'Traceback' not in run.stderr


def test_a_bag_of_another_gripper_is_a_clear_error(tmp_path):
    two_finger = [(10**9 + i, names.joint_names(2), np.full(6, 0.5)) for i in range(5)]
    bag = write_joint_state_bag(tmp_path / 'two_finger', two_finger)
    run = _phri('evaluate', '--gripper', 'taislab_4f_compliant', bag)
    assert run.returncode == 2
    assert 'no joint_states sample fits gripper taislab_4f_compliant' in run.stderr
    assert 'finger3_actuator_joint' in run.stderr and 'Traceback' not in run.stderr


def test_nan_and_missing_joints_are_dropped_and_counted(tmp_path):
    joints = names.joint_names(4)
    good = [0.4, 1.1, 0.8] * 4
    nan = list(good)
    nan[5] = float('nan')
    samples = [(10**9 + i * 10**7, joints, good) for i in range(6)]
    samples[1] = (samples[1][0], joints, nan)
    samples[3] = (samples[3][0], joints[:-1], good[:-1])
    bag = write_joint_state_bag(tmp_path / 'faulty', samples)
    run = _phri('estimate', bag, tmp_path / 'out')
    assert run.returncode == 0, run.stderr
    assert '4 wrenches for 6 joint_states samples' in run.stdout
    assert '1 missing_joint' in run.stdout and '1 non_finite' in run.stdout
    written = read_gripper_bag(tmp_path / 'out', 4).wrenches[names.bag_topic(names.INTERACTION_WRENCH)]
    assert np.isfinite(written[1]).all() and len(written[1]) == 4
    kept = [s[0] for i, s in enumerate(samples) if i not in (1, 3)]
    np.testing.assert_array_equal(written[0], kept)
