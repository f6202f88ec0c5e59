"""The rewrite of the authors' wrench signs to REP 103 (phri_tools.rep103): force.z of the
ground truth and the baseline negated, every other byte kept, never twice."""
import subprocess
import sys
from pathlib import Path

import pytest

from msg_conventions import names
from phri_tools import rep103
from phri_tools.bagio import BagError, copy_with_topic, read_topics, wrench_cdr
from test.support.bagutil import write_joint_state_bag
from test.support.paths import REPO

TRUTH = names.bag_topic(names.GROUND_TRUTH_WRENCH)
BASELINE = names.bag_topic(names.BASELINE_WRENCH)
ESTIMATE = names.bag_topic(names.INTERACTION_WRENCH)
REAL = sorted(p for p in (REPO / 'bags' / 'real').iterdir() if p.is_dir())


def authors_bag(tmp_path: Path) -> Path:
    """A bag as the first conversion wrote them: joint_states, truth and baseline, and one
    wrench topic that is not the authors' (left alone)."""
    joints = write_joint_state_bag(tmp_path / 'joints', [
        (10**9 + k, names.joint_names(4), [0.1 * k] * 12) for k in range(3)])
    wrenches = [(10**9 + k, wrench_cdr(10**9 + k, 'gripper_link', 1.0 + k, -2.0 - k, 0.3 * k))
                for k in range(3)]
    step = copy_with_topic(joints, tmp_path / 'truth', TRUTH, 'geometry_msgs/msg/WrenchStamped', wrenches)
    assert step == 3
    copy_with_topic(tmp_path / 'truth', tmp_path / 'baseline', BASELINE,
                    'geometry_msgs/msg/WrenchStamped', wrenches)
    copy_with_topic(tmp_path / 'baseline', tmp_path / 'authors', ESTIMATE,
                    'geometry_msgs/msg/WrenchStamped', wrenches)
    return tmp_path / 'authors'


def raw_messages(path):
    _, rows = read_topics(path, lambda topic, msgtype: True)
    return rows


def test_force_z_of_truth_and_baseline_is_negated_and_nothing_else_changes(tmp_path):
    source = authors_bag(tmp_path)
    assert not rep103.is_converted(source)
    changed = rep103.convert(source, tmp_path / 'rep103')
    assert changed == {TRUTH: 3, BASELINE: 3}
    assert rep103.is_converted(tmp_path / 'rep103')
    before, after = raw_messages(source), raw_messages(tmp_path / 'rep103')
    assert before.keys() == after.keys()
    for topic in before:
        assert [t for t, _ in before[topic]] == [t for t, _ in after[topic]], topic
        for (_, old), (_, new) in zip(before[topic], after[topic]):
            if topic in (TRUTH, BASELINE):
                assert new.wrench.force.z == -old.wrench.force.z
                assert (new.wrench.force.x, new.wrench.torque.z, new.header.stamp.nanosec) == \
                    (old.wrench.force.x, old.wrench.torque.z, old.header.stamp.nanosec)
            elif topic == ESTIMATE:
                assert new.wrench.force.z == old.wrench.force.z      # not the authors': kept
            else:
                assert list(new.position) == list(old.position)


def test_a_converted_bag_is_refused_so_the_sign_never_flips_twice(tmp_path):
    rep103.convert(authors_bag(tmp_path), tmp_path / 'once')
    with pytest.raises(BagError, match='already in the REP 103 convention'):
        rep103.convert(tmp_path / 'once', tmp_path / 'twice')
    run = subprocess.run([sys.executable, '-m', 'phri_tools.rep103', str(tmp_path / 'once'),
                          str(tmp_path / 'cli')], capture_output=True, text=True, cwd=REPO)
    assert run.returncode == 1 and 'already in the REP 103 convention' in run.stderr
    assert 'Traceback' not in run.stderr


@pytest.mark.parametrize('bag', REAL, ids=lambda p: p.name)
def test_the_shipped_real_recordings_are_in_the_rep103_convention(bag):
    assert rep103.is_converted(bag)
