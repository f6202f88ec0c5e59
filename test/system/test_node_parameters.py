"""Every node, as installed, against parameters a user gets wrong: a wrong type, a period
that would burn a core, a baud rate no port can take. Each is one fatal line naming the
parameter and what it must be, exit code 1, no traceback; an integer where a double is
declared is what the user meant and is accepted."""
import sys
from pathlib import Path

import pytest

from test.support import hostile

BIN = Path(sys.executable).parent
NAMESPACE = ['-r', '__ns:=/gripper']


def start(node: str, *params: str, **options) -> hostile.Run:
    args = [BIN / node, '--ros-args', *NAMESPACE]
    for param in params:
        args += ['-p', param]
    return hostile.run(args, timeout=60, **options)


def assert_fatal(run: hostile.Run, *needles: str):
    assert run.returncode == 1, run.output
    assert 'Traceback' not in run.output, run.output
    fatal = [line for line in run.output.splitlines() if 'cannot start' in line]
    assert len(fatal) == 1, run.output
    for needle in needles:
        assert needle in fatal[0], fatal[0]


@pytest.mark.parametrize('node, param, needles', [
    ('compliance_controller', 'force_limit:=lots', ["parameter 'force_limit'", 'expected a number']),
    ('compliance_controller', 'force_limit:=500.0', ["parameter 'force_limit'", 'must be within [5, 140]']),
    ('compliance_controller', 'diagnostics_period:=-1.0', ["parameter 'diagnostics_period'", 'within [0.01, 3600]']),
    ('compliance_controller', 'diagnostics_period:=0.0', ["parameter 'diagnostics_period'", 'within [0.01, 3600]']),
    ('compliance_controller', 'command_frame_rpy:=[0.0, nan, 0.0]', ["'command_frame_rpy'", 'got nan']),
    ('force_estimator', 'diagnostics_period:=0.0', ["parameter 'diagnostics_period'", 'within [0.01, 3600] s']),
    ('force_estimator', 'tare_window:=lots', ["parameter 'tare_window'", 'expected an integer', "'lots'"]),
    ('force_estimator', 'tare_window:=0', ["parameter 'tare_window'", 'within [1, 100000]']),
    ('force_estimator', 'filter_window:=0', ["parameter 'filter_window'", 'within [1, 1000]']),
    ('force_estimator', 'gripper:=42', ["parameter 'gripper'", 'expected a string']),
    ('gripper_driver', 'baud:=fast', ["parameter 'baud'", 'expected an integer', "'fast'"]),
    ('gripper_driver', 'baud:=9999999999', ["parameter 'baud'", 'within [0, 1.2e+07]']),
    ('gripper_driver', 'reconnect_period:=0.0', ["parameter 'reconnect_period'", 'within [0.01, 60] s']),
    ('gripper_driver', 'reconnect_period:=-1.0', ["parameter 'reconnect_period'", 'within [0.01, 60] s']),
    ('gripper_driver', 'diagnostics_period:=0.0', ["parameter 'diagnostics_period'"]),
    ('gripper_driver', 'velocity_window:=0', ["parameter 'velocity_window'"]),
])
def test_a_bad_parameter_is_one_fatal_line(node, param, needles):
    assert_fatal(start(node, param), *needles)


@pytest.mark.parametrize('params, needle', [
    (['backend:=serial', 'port:=/tmp/no_such_tty', 'baud:=1'], 'baud 1: taislab_v8 sends a sample'),
    (['backend:=serial', 'port:=/tmp/no_such_tty', 'protocol:=phri_frame_v1', 'baud:=9600'],
     'needs at least 490000 baud'),
])
def test_a_baud_rate_the_protocol_cannot_use_is_one_fatal_line(params, needle):
    assert_fatal(start('gripper_driver', *params), needle)


def test_a_hostile_gripper_description_is_one_fatal_line_within_seconds(tmp_path):
    bomb = hostile.alias_bomb_description(tmp_path / 'bomb.yaml')
    for node in ('force_estimator', 'gripper_driver'):
        run = start(node, f'gripper:={bomb}')
        assert_fatal(run, 'aliases (*name) are not allowed')
        assert run.seconds < 30 and run.peak_mb < 400


def test_an_integer_for_a_double_is_accepted():
    run = start('compliance_controller', 'force_limit:=50', 'torque_limit:=2',
                until_output='compliance controller ready')
    assert run.returncode == 0, run.output
    assert 'cannot start' not in run.output
    # both limits are in force as the numbers given (the defaults are 60 N and 2.4 N m)
    assert '50.0 N, 2.0 N m' in run.output, run.output
