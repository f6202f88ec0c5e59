"""The package builds with colcon, as on a robot PC, and the installed node runs from it."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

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
    for executable in ('force_estimator', 'gripper_driver', 'compliance_controller', 'grip_controller', 'phri'):
        assert (installed / 'lib' / 'phri_gripper' / executable).exists(), executable
    share = installed / 'share' / 'phri_gripper'
    assert (share / 'package.xml').exists()
    assert (share / 'config' / 'grippers' / 'taislab_4f_compliant.yaml').exists()
    assert (installed / 'share' / 'ament_index' / 'resource_index' / 'packages' / 'phri_gripper').exists()


@pytest.mark.parametrize('executable, ready', [
    ('force_estimator', 'estimating the interaction wrench'),
    ('gripper_driver', 'with the sim backend'),
    ('compliance_controller', 'compliance controller ready'),
    ('grip_controller', 'grip controller ready'),
])
def test_installed_node_starts_and_stops_cleanly(installed, executable, ready):
    # What `source install/setup.bash` would set for this package (no ROS install here).
    site = next((installed / 'lib').glob('python3*/site-packages'))
    env = dict(os.environ, AMENT_PREFIX_PATH=str(installed), PYTHONPATH=str(site))
    node = NodeProcess(None, executable=installed / 'lib' / 'phri_gripper' / executable, env=env)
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
