"""Gripper descriptions: the shipped ones load; a bad one names its file and key."""
import dataclasses
import math
import time

import numpy as np
import pytest
import yaml

from gripper_model.description import DescriptionError, available_grippers, config_dir, load_description
from test.support import hostile


def test_shipped_descriptions_load_with_their_published_values():
    assert {'taislab_4f_compliant', 'uma_2f_rigid'} <= set(available_grippers())
    four = load_description('taislab_4f_compliant')
    assert (four.n_fingers, four.finger_type) == (4, 'compliant')
    assert four.geometry.a == 0.040 and four.geometry.d == 0.050
    assert four.elastic_link.stiffness == 675.0 and four.return_spring.rest_length == 0.016
    # The two opposing pairs are D = 0.080 m apart along the forearm.
    assert max(p.y for p in four.layout) - min(p.y for p in four.layout) == pytest.approx(0.080)
    assert [p.side for p in four.layout] == [1, -1, -1, 1]
    two = load_description('uma_2f_rigid')
    assert (two.n_fingers, two.finger_type, two.geometry.c) == (2, 'rigid', 0.060)
    assert two.geometry.gamma == pytest.approx(math.radians(56))
    assert two.measured_joints == ('actuator', 'distal')


def test_description_by_path_equals_by_name():
    path = config_dir() / 'grippers' / 'taislab_4f_compliant.yaml'
    by_name = load_description('taislab_4f_compliant')
    assert load_description(str(path)) == dataclasses.replace(by_name, source=str(path))


def _write_variant(tmp_path, mutate):
    data = yaml.safe_load((config_dir() / 'grippers' / 'taislab_4f_compliant.yaml').read_text())
    mutate(data)
    path = tmp_path / 'variant.yaml'
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize('mutate, key, why', [
    (lambda d: d['geometry'].pop('a'), 'geometry.a', 'missing'),
    (lambda d: d['geometry'].update(a=-0.04), 'geometry.a', 'must be a length in'),
    (lambda d: d['geometry'].update(d='fifty'), 'geometry.d', 'must be a number'),
    (lambda d: d['elastic_link'].update(stiffness=0), 'elastic_link.stiffness', 'must be in [1.0'),
    (lambda d: d['elastic_link'].update(rest_length=None), 'elastic_link.rest_length', 'both springs'),
    (lambda d: d.update(finger_type='soft'), 'finger_type', 'must be one of'),
    (lambda d: d.update(fingers=3), 'layout', 'one placement per finger'),
    (lambda d: d['layout'][2].update(side=0.5), 'layout[2].side', '+1 or -1'),
    (lambda d: d.update(contact_threshold=float('nan')), 'contact_threshold', 'must be in'),
    (lambda d: d['geometry'].update(c1=0.05), 'geometry.c1', 'beyond the phalanx'),
    (lambda d: d['geometry'].update(a=None), 'geometry.a', 'must be a number, got null'),
    (lambda d: d.update(geometry=5), 'geometry', 'must be a mapping, got 5'),
    (lambda d: d.update(fingers=2.5), 'fingers', 'must be a whole number, got 2.5'),
    (lambda d: d.update(finger_type='soft'), 'finger_type', "must be one of ['compliant', 'rigid'], got 'soft'"),
    (lambda d: d['layout'][1].update(side=-1.5), 'layout[1].side', 'must be in [-1, 1]'),
    (lambda d: d.update(measured_joints=['thumb']), 'measured_joints',
     "must be a list drawn from ['actuator', 'proximal', 'distal'], got ['thumb']"),
    (lambda d: d['mount'].update(finger_base_x=-0.01), 'mount.finger_base_x', 'must be positive, got -0.01'),
])
def test_a_bad_value_is_an_error_naming_file_and_key(tmp_path, mutate, key, why):
    path = _write_variant(tmp_path, mutate)
    with pytest.raises(DescriptionError) as err:
        load_description(str(path))
    assert str(path) in str(err.value)
    assert f"'{key}'" in str(err.value)
    assert why in str(err.value)


def test_unknown_name_and_broken_yaml_are_clear_errors(tmp_path):
    with pytest.raises(DescriptionError, match="unknown gripper 'no_such_gripper'.*taislab_4f_compliant"):
        load_description('no_such_gripper')
    broken = tmp_path / 'broken.yaml'
    broken.write_text('geometry: [unclosed\n')
    with pytest.raises(DescriptionError, match='not valid YAML for a gripper description'):
        load_description(str(broken))
    with pytest.raises(DescriptionError, match='cannot read'):
        load_description(str(tmp_path / 'absent.yaml'))


@pytest.mark.parametrize('mutate, key, why', [
    (lambda d: d['geometry'].update(e=0.9), 'geometry.e', 'must be a length in [0.005, 0.2] m'),
    (lambda d: d['geometry'].update(d=0.001), 'geometry.d', 'must be a length in [0.005, 0.2] m'),
    (lambda d: d['geometry'].update(w=0.5), 'geometry.w', 'must be a length in [0.001, 0.1] m'),
    (lambda d: d['return_spring'].update(stiffness=1e9), 'return_spring.stiffness', 'must be in'),
    (lambda d: d['geometry'].update(psi=7.0), 'geometry.psi', 'must be in'),
    (lambda d: d['layout'][0].update(y=3.0), 'layout[0].y', 'must be in'),
    (lambda d: d.pop('limits'), 'limits', 'missing'),
    (lambda d: d['limits'].update(distal=[1.0, -1.0]), 'limits.distal', 'low < high'),
    (lambda d: d['limits'].update(proximal=[-1e308, 1e308]), 'limits.proximal', 'low < high'),
    (lambda d: d['limits'].update(current='lots'), 'limits.current', 'must be [low, high]'),
    (lambda d: d['limits'].update(pwm=[-2.0, 2.0]), 'limits.pwm', 'low < high'),
    (lambda d: d['limits'].update(distal=[0.5, 1.5]), 'contact_threshold', "outside the distal joint's range"),
])
def test_a_physically_impossible_value_is_an_error_naming_file_and_key(tmp_path, mutate, key, why):
    path = _write_variant(tmp_path, mutate)
    with pytest.raises(DescriptionError) as err:
        load_description(str(path))
    assert str(path) in str(err.value) and f"'{key}'" in str(err.value)
    assert why in str(err.value)


def test_rigid_coupler_that_cannot_close_the_loop_is_refused(tmp_path):
    data = yaml.safe_load((config_dir() / 'grippers' / 'uma_2f_rigid.yaml').read_text())
    data['geometry']['c'] = 0.19
    path = tmp_path / 'rigid.yaml'
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(DescriptionError, match="'geometry.c': a coupler of 0.19 m cannot close the loop"):
        load_description(str(path))


def test_shipped_limits_hold_every_sample_of_every_real_recording():
    from phri_tools.bagio import read_gripper_bag
    from test.support.paths import REAL_BAGS
    limits = load_description('taislab_4f_compliant').limits
    for bag_path in sorted(REAL_BAGS.iterdir()):
        if (bag_path / 'metadata.yaml').exists():
            joints = read_gripper_bag(bag_path, 4).joints
            assert limits.joints_within(joints).all(), bag_path.name


def written(path, content):
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content)
    return path


@pytest.mark.parametrize('make, why', [
    (hostile.alias_bomb_description, 'anchors (&name) and aliases (*name) are not allowed'),
    (hostile.deep_description, 'nested deeper than 8 levels'),
    (lambda path: written(path, 'a: ' + '9' * 5000 + '\n'), 'Exceeds the limit'),
    (lambda path: written(path, 'x' * 70_000), 'a gripper description has at most 65536'),
    (lambda path: written(path, b'name: \xff\xfe\n'), 'not UTF-8'),
    (lambda path: written(path, '- 1\n- 2\n'), 'must be a mapping'),
])
def test_a_hostile_description_is_refused_fast_in_one_short_line(tmp_path, make, why):
    path = make(tmp_path / 'hostile.yaml')
    started = time.process_time()
    with pytest.raises(DescriptionError) as err:
        load_description(str(path))
    assert why in str(err.value) and str(path) in str(err.value)
    assert '\n' not in str(err.value) and len(str(err.value)) < len(str(path)) + 200
    assert time.process_time() - started < 5.0       # (the alias bomb alone: minutes and gigabytes)


def test_an_error_quotes_only_an_excerpt_of_a_huge_value(tmp_path):
    path = _write_variant(tmp_path, lambda d: d['geometry'].update(a=['x' * 1000] * 50))
    with pytest.raises(DescriptionError) as err:
        load_description(str(path))
    assert "'geometry.a'" in str(err.value) and len(str(err.value)) < len(str(path)) + 150


def test_signal_limits_are_inclusive_per_sample_of_a_batch():
    limits = load_description('uma_2f_rigid').limits
    low, high = limits.joint_bounds()
    joints = np.tile((low + high) / 2, (4, 2, 1))      # 4 samples of 2 fingers
    joints[1, 0, 0], joints[2, 1, 2] = low[0], high[2]             # on a bound: within
    joints[3, 1, 1] = np.nextafter(low[1], -np.inf)                # just beyond: not
    assert limits.joints_within(joints).tolist() == [True, True, True, False]
    assert limits.joints_within(joints, columns=(0, 2)).tolist() == [True, True, True, True]
    current = np.zeros((5, 2))
    pwm = np.zeros((5, 2))
    current[1, 1], pwm[2, 0] = limits.current[1], limits.pwm[0]     # on a bound: within
    current[3, 0] = np.nextafter(limits.current[0], -np.inf)
    pwm[4, 1] = np.nextafter(limits.pwm[1], np.inf)
    assert limits.actuators_within(current, pwm).tolist() == [True, True, True, False, False]
    assert limits.actuators_within(current[0], pwm[0]).shape == ()    # one sample
