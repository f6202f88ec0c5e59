"""The URDF of every gripper (urdf/<gripper>.urdf.xacro), expanded with `xacro` as a robot PC
does: the contract's joints and frames, and finger chains whose forward kinematics are
gripper_model's, placed in gripper_link as the description's mount and layout say."""
import os
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from gripper_model.description import available_grippers, load_description
from gripper_model.kinematics import finger_points
from msg_conventions import names
from test.support.paths import REPO

XACRO = Path(sys.executable).with_name('xacro')
# Angles across the range the fingers use on the real recordings, and beyond.
SAMPLES = np.array([[0.0, 0.0, 0.0], [0.35, 1.05, 0.52], [0.76, 1.83, -0.01],
                    [-0.4, 0.6, 1.4], [1.2, 2.2, 0.9]])


def expand(gripper: str, *mappings: str) -> ET.Element:
    run = subprocess.run([str(XACRO), str(REPO / 'urdf' / f'{gripper}.urdf.xacro'), *mappings],
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    return ET.fromstring(run.stdout)


def origin(element) -> np.ndarray:
    """The 4x4 transform of a joint's <origin xyz rpy> (URDF: R = Rz(yaw) Ry(pitch) Rx(roll))."""
    node = element.find('origin')
    xyz = np.array([float(v) for v in (node.get('xyz', '0 0 0') if node is not None else '0 0 0').split()])
    r, p, y = (float(v) for v in (node.get('rpy', '0 0 0') if node is not None else '0 0 0').split())
    rx = np.array([[1, 0, 0], [0, np.cos(r), -np.sin(r)], [0, np.sin(r), np.cos(r)]])
    ry = np.array([[np.cos(p), 0, np.sin(p)], [0, 1, 0], [-np.sin(p), 0, np.cos(p)]])
    rz = np.array([[np.cos(y), -np.sin(y), 0], [np.sin(y), np.cos(y), 0], [0, 0, 1]])
    out = np.eye(4)
    out[:3, :3], out[:3, 3] = rz @ ry @ rx, xyz
    return out


def about_axis(axis, angle) -> np.ndarray:
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    out = np.eye(4)
    out[:3, :3] = np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k
    return out


class Urdf:
    def __init__(self, robot: ET.Element):
        self.links = {link.get('name') for link in robot.findall('link')}
        self.joints = {j.get('name'): j for j in robot.findall('joint')}
        self.parent_joint = {j.find('child').get('link'): j for j in robot.findall('joint')}

    def pose(self, link: str, positions: dict, root: str) -> np.ndarray:
        """Forward kinematics: `link` in `root` for the given joint positions."""
        chain = []
        while link != root:
            joint = self.parent_joint[link]
            chain.append(joint)
            link = joint.find('parent').get('link')
        pose = np.eye(4)
        for joint in reversed(chain):
            pose = pose @ origin(joint)
            if joint.get('type') == 'revolute':
                axis = np.array([float(v) for v in joint.find('axis').get('xyz').split()])
                pose = pose @ about_axis(axis, positions[joint.get('name')])
        return pose


@pytest.mark.parametrize('gripper', available_grippers())
def test_the_urdf_has_the_contracts_joints_and_frames(gripper):
    urdf = Urdf(expand(gripper))
    n = load_description(gripper).n_fingers
    revolute = {name for name, j in urdf.joints.items() if j.get('type') == 'revolute'}
    assert revolute == set(names.joint_names(n))
    assert {'gripper_base', 'gripper_link', 'palm'} <= urdf.links
    roots = urdf.links - set(urdf.parent_joint)
    assert roots == {'gripper_base'}, 'one tree, rooted at the mounting flange'
    prefixed = Urdf(expand(gripper, 'prefix:=left_'))
    assert prefixed.links == {f'left_{link}' for link in urdf.links}
    assert set(prefixed.joints) == {f'left_{joint}' for joint in urdf.joints}


@pytest.mark.parametrize('gripper', available_grippers())
def test_finger_chains_match_the_kinematics_in_gripper_link(gripper):
    description = load_description(gripper)
    geo, mount = description.geometry, description.mount
    urdf = Urdf(expand(gripper))
    flange = urdf.pose('gripper_link', {}, 'gripper_base')
    np.testing.assert_allclose(flange[:3, 3], [0, 0, -mount.flange_z], atol=1e-12)
    np.testing.assert_allclose(flange[:3, :3], np.eye(3), atol=1e-12)
    for i, place in enumerate(description.layout, start=1):
        for theta_a, theta_1, theta_2 in SAMPLES:
            positions = {f'finger{i}_actuator_joint': theta_a, f'finger{i}_proximal_joint': theta_1,
                         f'finger{i}_distal_joint': theta_2}
            points = finger_points(geo, theta_a, theta_1, theta_2)
            for link, point in ((f'finger{i}_distal', points.p1), (f'finger{i}_crank_tip', points.p2),
                                (f'finger{i}_lever_tip', points.p3)):
                # in gripper_link: the finger plane's real axis along −side·X, imaginary along Z
                pose = np.linalg.inv(flange) @ urdf.pose(link, positions, 'gripper_base')
                expected = [-place.side * (mount.finger_base_x + point.real), place.y,
                            mount.finger_base_z + point.imag]
                np.testing.assert_allclose(pose[:3, 3], expected, atol=1e-12, err_msg=link)
            for link, direction in ((f'finger{i}_proximal', points.proximal_dir),
                                    (f'finger{i}_distal', points.distal_dir)):
                pose = np.linalg.inv(flange) @ urdf.pose(link, positions, 'gripper_base')
                np.testing.assert_allclose(
                    pose[:3, 0], [-place.side * direction.real, 0.0, direction.imag], atol=1e-12)
                # every joint axis lies along the forearm (gripper Y)
                assert abs(abs(pose[1, 2]) - 1.0) < 1e-12


def test_the_macro_mounts_on_an_arm_from_another_file(tmp_path):
    """An arm's xacro elsewhere includes the macro; the description is still found."""
    arm = tmp_path / 'arm.urdf.xacro'
    arm.write_text(f'''<?xml version="1.0"?>
<robot name="arm" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <link name="panda_link8"/>
  <xacro:include filename="{REPO / 'urdf' / 'phri_gripper.macro.xacro'}"/>
  <xacro:phri_gripper gripper="taislab_4f_compliant" parent="panda_link8" rpy="0 0 ${{pi/2}}"/>
</robot>''')
    run = subprocess.run([str(XACRO), str(arm)], capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    urdf = Urdf(ET.fromstring(run.stdout))
    pose = urdf.pose('gripper_link', {}, 'panda_link8')
    # the recordings' mounting: gripper X along the flange's +y, Z along its +z
    np.testing.assert_allclose(pose[:3, 0], [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(pose[:3, 2], [0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(pose[:3, 3], [0, 0, 0.080], atol=1e-12)


@pytest.mark.parametrize('cwd', ['.', 'urdf', 'config'])
@pytest.mark.parametrize('gripper', available_grippers())
def test_a_gripper_xacro_named_relative_to_any_working_directory_expands_the_same(gripper, cwd):
    """`xacro urdf/<gripper>.urdf.xacro` from the repository's root, and the like from
    elsewhere: the description is found from the xacro's own folder, not the working one."""
    relative = os.path.relpath(REPO / 'urdf' / f'{gripper}.urdf.xacro', REPO / cwd)
    run = subprocess.run([str(XACRO), relative], capture_output=True, text=True, timeout=60, cwd=REPO / cwd)
    assert run.returncode == 0, run.stderr
    assert ET.tostring(ET.fromstring(run.stdout)) == ET.tostring(expand(gripper))
