"""Gripper descriptions: the shipped ones load; a bad one names its file and key."""
import dataclasses
import math

import pytest
import yaml

from gripper_model.description import DescriptionError, available_grippers, config_dir, load_description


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
    (lambda d: d['geometry'].update(a=-0.04), 'geometry.a', 'positive length'),
    (lambda d: d['geometry'].update(d='fifty'), 'geometry.d', 'must be a number'),
    (lambda d: d['elastic_link'].update(stiffness=0), 'elastic_link.stiffness', 'positive'),
    (lambda d: d['elastic_link'].update(rest_length=None), 'elastic_link.rest_length', 'both springs'),
    (lambda d: d.update(finger_type='soft'), 'finger_type', 'must be one of'),
    (lambda d: d.update(fingers=3), 'layout', 'one placement per finger'),
    (lambda d: d['layout'][2].update(side=0.5), 'layout[2].side', '+1 or -1'),
    (lambda d: d.update(contact_threshold=float('nan')), 'contact_threshold', 'must be in'),
    (lambda d: d['geometry'].update(c1=0.05), 'geometry.c1', 'beyond the phalanx'),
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
    with pytest.raises(DescriptionError, match='not valid YAML'):
        load_description(str(broken))
    with pytest.raises(DescriptionError, match='cannot read'):
        load_description(str(tmp_path / 'absent.yaml'))
