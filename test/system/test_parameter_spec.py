"""One spec per node (`<package>/parameters.yaml`, msg_conventions.params): the files made
from it are up to date, its choices are the code's, what derives from max_input_age does,
and a spec that does not say what a parameter is cannot load. No process is started."""
import pytest

from msg_conventions import names
from msg_conventions.params import SHARED_SPEC, Parameter, ParameterError, SpecError, load_spec, parse_spec, stale

NODES = ('gripper_driver', 'force_estimator', 'grip_controller', 'arm_sim')


def test_the_config_files_and_the_tables_are_generated_from_the_specs():
    assert stale() == [], 'run: python -m msg_conventions.params --write'


def test_the_choices_of_a_spec_are_those_the_code_makes():
    from force_estimator.estimator import METHODS
    from force_estimator.filters import FILTERS
    from gripper_driver.backend import GraspCommand
    from gripper_driver.node import BACKENDS
    from gripper_driver.protocols import PROTOCOLS
    from gripper_driver.sim import PROFILES
    from gripper_driver.sim_backend import TOPIC
    driver, estimator = load_spec('gripper_driver'), load_spec('force_estimator')
    assert driver['backend'].choices == ('', *BACKENDS)
    assert driver['protocol'].choices == tuple(PROTOCOLS)
    assert driver['sim_profile'].choices == (*PROFILES, TOPIC)
    for mode in driver['close_mode'].choices:
        GraspCommand(close_mode=mode)
    assert estimator['method'].choices == tuple(METHODS)
    assert estimator['filter'].choices == tuple(FILTERS)
    from arm_sim.model import READY
    from arm_sim.person import TASKS
    arm = load_spec('arm_sim')
    assert arm['person_task'].choices == tuple(TASKS) and arm.default('start_joints') == list(READY)


def test_what_spans_max_input_age_derives_from_its_one_default():
    from force_estimator.filters import RESET_GAP
    age = SHARED_SPEC.default('max_input_age')
    assert load_spec('grip_controller').default('max_input_age') == age
    assert RESET_GAP == names.MAX_INPUT_AGE == age
    assert names.SAMPLE_QUEUE_DEPTH == round(age * names.FASTEST_SAMPLE_RATE)


def test_a_shared_parameter_takes_what_the_node_does_not_set():
    grip = load_spec('grip_controller')['max_input_age']
    assert (grip.default, grip.unit, grip.read_only) == (0.1, 's', True)
    assert grip.bounds == (0.005, 2.0) and 'grip holds' in grip.description
    assert load_spec('gripper_driver')['gripper'] == SHARED_SPEC['gripper']


def test_every_parameter_is_described_and_its_default_valid():
    for node in NODES:
        for parameter in load_spec(node):
            assert parameter.description, parameter.name
            assert parameter.check(parameter.default) == parameter.default


@pytest.mark.parametrize('entry, message', [
    ({'type': 'double', 'default_value': 1.0}, 'no description'),
    ({'type': 'float', 'default_value': 1.0, 'description': 'd'}, "type 'float'"),
    ({'type': 'double', 'default_value': 1.0, 'description': 'd', 'minimum': 0}, 'unknown field'),
    ({'type': 'double', 'default_value': 'one', 'description': 'd'}, 'expected a number'),
    ({'type': 'double', 'default_value': 5.0, 'description': 'd', 'validation': {'bounds<>': [0, 1]}},
     'must be within [0, 1]'),
    ({'type': 'string', 'default_value': 'c', 'description': 'd', 'validation': {'one_of<>': [['a', 'b']]}},
     'not one of its choices'),
    ({'type': 'double', 'default_value': 1.0, 'description': 'd', 'validation': {'gt<>': [0]}},
     'unknown validation'),
    ({'type': 'double', 'default_value': 1.0, 'description': 'd', 'loosens': 'sideways'}, 'loosens'),
])
def test_a_spec_that_does_not_say_what_a_parameter_is_does_not_load(entry, message):
    import yaml
    with pytest.raises(SpecError, match=message.replace('[', r'\[').replace(']', r'\]')):
        parse_spec(yaml.safe_dump({'node': {'p': entry}}), 'test.yaml')


def test_a_namespace_is_a_prefix_of_its_parameters():
    spec = parse_spec('node:\n  axis:\n    gain: {type: double, default_value: 1.0, description: d}\n', 'test.yaml')
    assert list(spec.parameters) == ['axis.gain']


@pytest.mark.parametrize('value, message', [
    ('lots', "parameter 'p': expected a number (a double; an integer is accepted), got str 'lots'"),
    (True, "parameter 'p': expected a number (a double; an integer is accepted), got bool True"),
    (float('nan'), "parameter 'p': must be within [0.01, 60] s, got nan"),
    (61.0, "parameter 'p': must be within [0.01, 60] s, got 61.0"),
    ([1.0], "parameter 'p': expected a number (a double; an integer is accepted), got [1.0]"),
])
def test_a_value_of_another_type_or_outside_the_bounds_is_one_line(value, message):
    p = Parameter('p', 'double', 1.0, 'd', bounds=(0.01, 60.0), unit='s')
    with pytest.raises(ParameterError) as raised:
        p.check(value)
    assert str(raised.value) == message
    assert p.check(2) == 2.0 and type(p.check(2)) is float


def test_every_run_time_parameter_of_the_controller_says_which_change_loosens_safety():
    from compliance_controller.law import SPEC
    writable = [p.name for p in SPEC if not p.read_only]
    assert writable and all(SPEC[name].loosens for name in writable)


def test_the_controller_cores_hold_every_run_time_parameter_with_the_spec_default():
    from compliance_controller.law import AXES, SPEC, ComplianceParams, spec_fields
    from compliance_controller.safety import SafetyLimits
    held = {}
    for core in (ComplianceParams(), SafetyLimits()):
        for name in spec_fields(type(core)):
            value = getattr(core, name)
            held.update({name: value} if name in SPEC else {f'{a}.{name}': v for a, v in zip(AXES, value)})
    writable = {p.name for p in SPEC if not p.read_only}
    assert writable <= set(held), f'run-time parameters no core holds: {sorted(writable - set(held))}'
    for name, value in held.items():
        assert value == pytest.approx(SPEC.default(name)), name
