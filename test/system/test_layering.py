"""The packages' arrows point one way, and the cores stay free of ROS.

Layers, bottom first: msg_conventions; gripper_model; the components (driver, estimator,
controllers), which never import each other; phri_tools, the offline tools, which touch no ROS
at all (bags go through rosbags); phri_live on top, the live tools and executables. Every import
is read from the source (function-level ones too), so a cycle hidden inside a function fails here.
"""
import ast
from pathlib import Path

import pytest

from test.support.paths import REPO

LAYER = {
    'msg_conventions': 0,
    'gripper_model': 1,
    'gripper_driver': 2, 'force_estimator': 2, 'compliance_controller': 2, 'grip_controller': 2,
    'arm_sim': 2,
    'gripper_view': 2,
    'phri_tools': 3,
    'phri_live': 4,
}
ROS_MODULES = {'rclpy', 'sensor_msgs', 'geometry_msgs', 'std_msgs', 'std_srvs', 'diagnostic_msgs',
               'rcl_interfaces', 'builtin_interfaces', 'lifecycle_msgs', 'rosgraph_msgs',
               'visualization_msgs'}
# Below the top layer only these modules may touch ROS: the nodes and the contract's ROS glue.
ROS_ALLOWED = {'node.py', 'ros.py'}
NOT_RUNTIME = {'test', 'bench'}


def imported_packages(path: Path) -> set[str]:
    """The top-level names of every module `path` imports (relative imports: its own package)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found.update(alias.name.split('.')[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.add(node.module.split('.')[0])
    return found


def runtime_modules():
    for package in LAYER:
        for path in sorted((REPO / package).rglob('*.py')):
            yield package, path


def test_every_runtime_package_is_layered():
    on_disk = {p.parent.name for p in REPO.glob('*/__init__.py')} - NOT_RUNTIME
    assert on_disk <= set(LAYER), f'packages without a layer: {sorted(on_disk - set(LAYER))}'


@pytest.mark.parametrize('package, path', list(runtime_modules()),
                         ids=lambda v: str(v.relative_to(REPO)) if isinstance(v, Path) else v)
def test_imports_point_down_only(package, path):
    imported = imported_packages(path)
    assert not imported & NOT_RUNTIME, f'{path.name} imports a test-only package'
    for other in imported & set(LAYER) - {package}:
        assert LAYER[other] < LAYER[package], (
            f'{package} (layer {LAYER[package]}) imports {other} (layer {LAYER[other]})')
    if package == 'phri_tools':
        assert not imported & ROS_MODULES, f'{path.relative_to(REPO)} is an offline tool but imports ROS'
    elif LAYER[package] < LAYER['phri_live'] and path.name not in ROS_ALLOWED:
        assert not imported & ROS_MODULES, f'{path.relative_to(REPO)} is a core module but imports ROS'
