"""The default parameter files in config/ (installed to share/phri_gripper/config) are true:
every node accepts its file, and the file holds exactly the node's declared defaults."""
import pytest
import yaml

from test.support.paths import REPO
from test.support.rosutil import NodeProcess, TestNode, node_parameters

NODES = [('force_estimator', 'estimating the interaction wrench'),
         ('gripper_driver', 'with the sim backend'),
         ('compliance_controller', 'compliance controller ready'),
         ('grip_controller', 'grip controller ready')]


@pytest.mark.parametrize('name, ready', NODES)
def test_parameter_file_holds_the_declared_defaults_and_is_accepted(name, ready):
    path = REPO / 'config' / f'{name}.yaml'
    in_file = yaml.safe_load(path.read_text())[name]['ros__parameters']
    for extra in ((), ('--params-file', str(path))):
        with NodeProcess(f'{name}.node', extra_args=extra) as proc, TestNode() as tn:
            assert proc.wait_for_output(ready), proc.text()
            declared = node_parameters(tn, name)
        assert proc.stop() == 0, proc.text()
        assert declared == in_file, extra
