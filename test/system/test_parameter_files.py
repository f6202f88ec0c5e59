"""The default parameter files in config/ (installed to share/phri_gripper/config), generated
from the specs (test_parameter_spec.py holds them equal), are what the nodes run with: every
node accepts its file and then holds exactly the file's values."""
import pytest
import yaml

from test.support.foxglove_client import free_port
from test.support.paths import REPO
from test.support.rosutil import NodeProcess, TestNode, node_parameters

NODES = [('force_estimator', 'estimating the interaction wrench'),
         ('gripper_driver', 'with the sim backend'),
         ('compliance_controller', 'compliance controller ready'),
         ('grip_controller', 'grip controller ready'),
         ('arm_sim', 'arm_sim ready'),
         ('gripper_view', 'gripper view ready')]


@pytest.mark.parametrize('name, ready', NODES)
def test_a_node_accepts_its_parameter_file_and_holds_its_values(name, ready):
    path = REPO / 'config' / f'{name}.yaml'
    in_file = yaml.safe_load(path.read_text())[name]['ros__parameters']
    port = []
    if name == 'gripper_view':     # its server on a free port, not the default another run may hold
        in_file['foxglove_port'] = free_port()
        port = ['-p', f'foxglove_port:={in_file["foxglove_port"]}']
    with NodeProcess(f'{name}.node', extra_args=('--params-file', str(path), *port)) as proc, TestNode() as tn:
        assert proc.wait_for_output(ready), proc.text()
        declared = node_parameters(tn, name)
    assert proc.stop() == 0, proc.text()
    assert declared == in_file
