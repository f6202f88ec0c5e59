"""The contract in code: joint names, JointState <-> arrays, exact-stamp pairing."""
import re

import numpy as np
import pytest

from msg_conventions import names
from msg_conventions.joints import JointError, JointLayout
from msg_conventions.pairing import StampPairer, pair_indices
from test.support.paths import REPO


def test_joint_names_follow_the_contract():
    assert names.joint_names(2) == (
        'finger1_actuator_joint', 'finger1_proximal_joint', 'finger1_distal_joint',
        'finger2_actuator_joint', 'finger2_proximal_joint', 'finger2_distal_joint')
    assert names.actuator_joint_names(4)[3] == 'finger4_actuator_joint'
    assert names.bag_topic(names.GROUND_TRUTH_WRENCH) == '/gripper/ground_truth/wrench'
    with pytest.raises(ValueError):
        names.joint_name(1, 'middle')


def test_layout_maps_any_message_order_onto_finger_role_columns():
    layout = JointLayout(4)
    shuffled = list(reversed(layout.names))
    values = np.arange(12.0)[::-1]          # value i belongs to layout.names[i]
    sample = layout.positions(shuffled, values)
    assert sample.shape == (4, 3)
    np.testing.assert_array_equal(sample.reshape(-1), np.arange(12.0))
    assert layout.flat(sample) == list(np.arange(12.0))


def test_layout_rejects_missing_joints_and_length_mismatch():
    layout = JointLayout(4)
    with pytest.raises(JointError, match='finger4_distal_joint'):
        layout.positions(layout.names[:-1], np.zeros(11))
    with pytest.raises(JointError, match='11 values for 12'):
        layout.positions(layout.names, np.zeros(11))


def test_layout_with_optional_roles_fills_nan():
    layout = JointLayout(2, required_roles=('actuator', 'distal'))
    measured = ['finger1_actuator_joint', 'finger1_distal_joint',
                'finger2_actuator_joint', 'finger2_distal_joint']
    sample = layout.positions(measured, [1.0, 2.0, 3.0, 4.0])
    np.testing.assert_array_equal(sample[:, [0, 2]], [[1.0, 2.0], [3.0, 4.0]])
    assert np.isnan(sample[:, 1]).all()


def test_stamp_pairer_matches_exact_stamps_in_any_arrival_order():
    pairer = StampPairer(['joints', 'current', 'pwm'], max_pending=3)
    assert pairer.add('current', 10, 'c10') is None
    assert pairer.add('joints', 10, 'j10') is None
    assert pairer.add('pwm', 11, 'p11') is None
    assert pairer.add('pwm', 10, 'p10') == ('j10', 'c10', 'p10')
    for stamp in (20, 21, 22, 23):          # four incomplete stamps: 11 is evicted first
        pairer.add('joints', stamp, stamp)
    assert pairer.evicted == 2
    assert pairer.add('current', 11, 'c11') is None   # 11 was evicted, so no pair


def test_a_completed_stamp_gives_up_the_older_incomplete_ones_and_keeps_the_newer():
    pairer = StampPairer(['joints', 'current', 'pwm'])
    pairer.add('joints', 10, 'j10')                   # a sample the consumer fell behind on
    pairer.add('current', 11, 'c11')                  # parts of one whose joints it skipped
    pairer.add('joints', 13, 'j13')                   # one newer than the one that completes
    for stream in ('joints', 'current', 'pwm'):
        done = pairer.add(stream, 12, stream)
    assert done == ('joints', 'current', 'pwm')
    assert pairer.superseded == 1 and pairer.evicted == 0   # 10 (its joints were taken); 11 uncounted
    assert pairer.add('current', 10, 'c10') is None and pairer.add('pwm', 10, 'p10') is None
    assert pairer.add('current', 13, 'c13') is None and pairer.add('pwm', 13, 'p13') == ('j13', 'c13', 'p13')


def test_pair_indices_vectorised():
    reference = np.array([5, 6, 7, 8])
    other = np.array([8, 5, 9])
    np.testing.assert_array_equal(pair_indices(reference, other), [1, -1, -1, 0])
    np.testing.assert_array_equal(pair_indices(reference, np.array([], dtype=np.int64)), [-1] * 4)


def test_values_at_matching_stamps_nan_elsewhere():
    from msg_conventions.pairing import values_at
    out = values_at(np.array([5, 6, 7]), np.array([7, 5]), np.array([[70.0, 71.0], [50.0, 51.0]]))
    np.testing.assert_array_equal(out[[0, 2]], [[50.0, 51.0], [70.0, 71.0]])
    assert np.isnan(out[1]).all()


def test_every_topic_type_is_the_interface_documents():
    rows = re.findall(r'^\| `([a-z_/]+)` \| (\w+)/(\w+) \|', (REPO / 'docs' / 'interface.md').read_text(), re.M)
    documented = {topic: f'{package}/msg/{kind}' for topic, package, kind in rows}
    typed = {t: kind for t, kind in names.TOPIC_TYPES.items() if t != names.DIAGNOSTICS}
    assert typed.items() <= documented.items(), set(typed.items()) - set(documented.items())
    # every documented topic this module names has its type (a node's own, as gripper_view's
    # markers, is that node's to name)
    spelled = {v for k, v in vars(names).items() if k.isupper() and isinstance(v, str)}
    assert set(documented) & spelled == set(typed), set(documented) & spelled ^ set(typed)
    assert names.TOPIC_TYPES[names.DIAGNOSTICS] == 'diagnostic_msgs/msg/DiagnosticArray'
