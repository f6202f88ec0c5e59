"""The package builds with colcon, as on a robot PC, and the installed node runs from it."""
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from test.support.foxglove_client import free_port
from test.support.paths import REPO
from test.support.rosutil import NodeProcess

COLCON = Path(sys.executable).with_name('colcon')


@pytest.fixture(scope='module')
def installed(tmp_path_factory):
    """The package built and installed by colcon in a workspace of its own."""
    tmp_path = tmp_path_factory.mktemp('colcon')
    build = subprocess.run(
        [str(COLCON), '--log-base', str(tmp_path / 'log'), 'build', '--paths', str(REPO),
         '--build-base', str(tmp_path / 'build'), '--install-base', str(tmp_path / 'install')],
        cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert build.returncode == 0, build.stdout + build.stderr
    return tmp_path / 'install' / 'phri_gripper'


def test_colcon_installs_executables_config_and_the_package_marker(installed):
    for executable in ('force_estimator', 'gripper_driver', 'compliance_controller', 'grip_controller',
                       'arm_sim', 'gripper_pipeline', 'gripper_view', 'phri'):
        assert (installed / 'lib' / 'phri_gripper' / executable).exists(), executable
    share = installed / 'share' / 'phri_gripper'
    assert (share / 'package.xml').exists()
    assert (share / 'config' / 'grippers' / 'taislab_4f_compliant.yaml').exists()
    assert (share / 'config' / 'foxglove' / 'phri_gripper.json').exists()
    assert (share / 'config' / 'rviz' / 'phri_gripper.rviz').exists()
    assert (installed / 'share' / 'ament_index' / 'resource_index' / 'packages' / 'phri_gripper').exists()


@pytest.mark.parametrize('executable, ready', [
    ('force_estimator', 'estimating the interaction wrench'),
    ('gripper_driver', 'with the sim backend'),
    ('compliance_controller', 'compliance controller ready'),
    ('grip_controller', 'grip controller ready'),
    ('arm_sim', 'arm_sim ready'),
    ('gripper_pipeline', 'with the sim backend'),
    ('gripper_view', 'gripper view ready'),
])
def test_installed_node_starts_and_stops_cleanly(installed, executable, ready):
    # What `source install/setup.bash` would set for this package (no ROS install here).
    site = next((installed / 'lib').glob('python3*/site-packages'))
    env = dict(os.environ, AMENT_PREFIX_PATH=str(installed), PYTHONPATH=str(site))
    # the view's Foxglove server on a port of its own, not the default another run may hold
    params = {'foxglove_port': free_port()} if executable == 'gripper_view' else None
    node = NodeProcess(None, params, executable=installed / 'lib' / 'phri_gripper' / executable, env=env)
    started = node.wait_for_output(ready, timeout=30)
    assert node.stop() == 0 and started, node.text()      # Ctrl-C: a clean, successful end
    if executable == 'force_estimator':
        share = installed / 'share' / 'phri_gripper'
        assert f'description {share}/config/grippers/taislab_4f_compliant.yaml' in node.text()
    assert 'Traceback' not in node.text(), node.text()


def test_the_installed_estimator_runs_the_shipped_hybrid_model(installed):
    site = next((installed / 'lib').glob('python3*/site-packages'))
    env = dict(os.environ, AMENT_PREFIX_PATH=str(installed), PYTHONPATH=str(site))
    model = installed / 'share' / 'phri_gripper' / 'models' / 'taislab_4f_compliant_hybrid.npz'
    assert model.exists()
    node = NodeProcess(None, {'method': 'hybrid', 'model_path': str(model)},
                       executable=installed / 'lib' / 'phri_gripper' / 'force_estimator', env=env)
    started = node.wait_for_output('by the hybrid method', timeout=30)
    assert node.stop() == 0 and started, node.text()
    assert 'Traceback' not in node.text(), node.text()


class LaunchFile:
    """What launch/phri_gripper.launch.py names, read from its syntax tree (`launch` and
    `launch_ros` are not on PyPI, so it cannot run here)."""

    def __init__(self, path):
        import ast
        tree = ast.parse(path.read_text())
        self.names_assigned = {t.id: node.value for node in ast.walk(tree) if isinstance(node, ast.Assign)
                               for t in node.targets if isinstance(t, ast.Name)}
        self.arguments = ast.literal_eval(self.names_assigned['ARGUMENTS'])
        self.used_arguments = {n.slice.value for n in ast.walk(tree) if isinstance(n, ast.Subscript)
                               and isinstance(n.value, ast.Name) and n.value.id == 'arg'}
        self.nodes = []
        for call in ast.walk(tree):
            if isinstance(call, ast.Call) and getattr(call.func, 'id', None) == 'Node':
                kw = {k.arg: k.value for k in call.keywords}
                files, params = [], set()
                for item in kw['parameters'].elts:
                    item = self.names_assigned.get(getattr(item, 'id', None), item)
                    if isinstance(item, ast.Call) and item.func.id == 'config':
                        files.append(item.args[0].value)
                    elif isinstance(item, ast.Dict):
                        params |= {k.value for k in item.keys}
                remaps = [ast.literal_eval(t.elts[0]) for t in kw['remappings'].elts] if 'remappings' in kw else []
                self.nodes.append((kw['package'].value, kw['executable'].value, files, params, remaps))
        self.strings = {n.value for n in ast.walk(tree) if isinstance(n, ast.Constant) and isinstance(n.value, str)}


def test_the_launch_file_names_only_what_the_install_has(installed):
    share = installed / 'share' / 'phri_gripper'
    launch = LaunchFile(share / 'launch' / 'phri_gripper.launch.py')
    assert {'gripper', 'backend', 'port', 'protocol', 'namespace', 'twist_topic', 'enabling_device_topic',
            'protective_stop_topic', 'servo_status_topic', 'arm_pose_topic', 'view'} <= set(launch.arguments)
    assert launch.used_arguments == set(launch.arguments), 'an argument declared and unused, or used undeclared'
    ours = [n for n in launch.nodes if n[0] == 'phri_gripper']
    assert {n[1] for n in ours} == {'gripper_driver', 'force_estimator', 'compliance_controller', 'gripper_view'}
    for _, executable, files, params, remaps in ours:
        assert (installed / 'lib' / 'phri_gripper' / executable).exists(), executable
        assert files == [executable], 'each node reads its own defaults'
        declared = yaml.safe_load((share / 'config' / f'{executable}.yaml').read_text())
        declared = declared[executable]['ros__parameters']      # = what the node declares
        assert params <= set(declared), (executable, params - set(declared))
        # the controller's output and its hand-guiding inputs, each remapped by an argument
        controller_topics = {'twist_cmd', 'enabling_device', 'protective_stop', 'servo_status', 'arm_pose'}
        assert set(remaps) == (controller_topics if executable == 'compliance_controller' else set())
    # robot_state_publisher gets the gripper's xacro, which exists for every shipped gripper
    (rsp,) = [n for n in launch.nodes if n[0] != 'phri_gripper']
    assert rsp[:2] == ('robot_state_publisher', 'robot_state_publisher') and rsp[3] == {'robot_description'}
    assert {'urdf', '.urdf.xacro', 'xacro '} <= launch.strings
    for gripper in (p.stem for p in (share / 'config' / 'grippers').glob('*.yaml')):
        assert (share / 'urdf' / f'{gripper}.urdf.xacro').exists(), gripper
    assert (share / 'config' / 'grippers' / f"{launch.arguments['gripper'][0]}.yaml").exists()
    assert (share / 'config' / 'servo' / 'panda_servo.yaml').exists()
    # what the launch file needs on a robot PC beyond this package is declared for rosdep
    depends = set(re.findall(r'<exec_depend>([^<]+)</exec_depend>', (share / 'package.xml').read_text()))
    assert {'launch', 'launch_ros', 'robot_state_publisher', 'xacro', 'ament_index_python'} <= depends


def test_the_installed_xacro_expands_with_the_installed_descriptions(installed):
    share = installed / 'share' / 'phri_gripper'
    xacro = Path(sys.executable).with_name('xacro')
    run = subprocess.run([str(xacro), str(share / 'urdf' / 'taislab_4f_compliant.urdf.xacro')],
                         capture_output=True, text=True, timeout=60, cwd=installed)
    assert run.returncode == 0, run.stderr
    assert '<link name="gripper_link"/>' in run.stdout and 'finger4_distal_joint' in run.stdout
