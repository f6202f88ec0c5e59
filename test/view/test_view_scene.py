"""The view's ROS-free core: the shapes it draws, the URDF's transforms, the schemas it
serves and the layout files, against the gripper's kinematics and the URDF."""
import math

import numpy as np
import pytest
import yaml

from gripper_model.description import load_description
from gripper_model.kinematics import five_bar_theta1
from gripper_view import layout, scene
from gripper_view.robot import RobotModel, Transform, expand_xacro, joint_angles, quaternion_multiply
from gripper_view.schemas import SchemaError, ros2msg_schema
from msg_conventions import names
from test.support.paths import REPO

GRIPPERS = ('taislab_4f_compliant', 'uma_2f_rigid')


def rotate(q, v):
    """The vector v rotated by the unit quaternion q (x, y, z, w)."""
    p = quaternion_multiply(quaternion_multiply(q, np.array([*v, 0.0])), q * np.array([-1, -1, -1, 1]))
    return p[:3]


def pose_in_root(transforms: list[Transform], link: str):
    """(translation, rotation) of `link` in the tree's root, composed from the transforms."""
    by_child = {t.child: t for t in transforms}
    position, rotation = np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0])
    while link in by_child:
        t = by_child[link]
        position = t.translation + rotate(t.rotation, position)
        rotation = quaternion_multiply(t.rotation, rotation)
        link = t.parent
    return position, rotation


def in_gripper_link(transforms, link, point):
    """A point of `link` expressed in gripper_link."""
    p, q = pose_in_root(transforms, link)
    g, gq = pose_in_root(transforms, 'gripper_link')
    world = p + rotate(q, point)
    return rotate(gq * np.array([-1, -1, -1, 1]), world - g)


def sample(description, rng):
    joints = np.column_stack([rng.uniform(-0.6, 0.6, description.n_fingers),
                              rng.uniform(0.3, 1.5, description.n_fingers),
                              rng.uniform(0.1, 1.2, description.n_fingers)])
    if 'proximal' not in description.measured_joints:
        joints[:, 1] = np.nan
    return joints


@pytest.fixture(scope='module', params=GRIPPERS)
def gripper(request):
    return load_description(request.param), RobotModel(expand_xacro(request.param))


def test_the_fingers_drawn_are_where_the_urdf_puts_the_links(gripper):
    """The scene's phalanges and pads (from the kinematics) and the URDF's links (from the
    transforms the view publishes) are one geometry: O1, O2 and the pad centres agree."""
    description, robot = gripper
    geo = description.geometry
    rng = np.random.default_rng(7)
    for _ in range(5):
        joints = sample(description, rng)
        transforms = robot.transforms(joint_angles(description, joints))
        chains, centres, _, _ = scene.finger_geometry(description, joints)
        for f in range(description.n_fingers):
            link = f'finger{f + 1}'
            np.testing.assert_allclose(in_gripper_link(transforms, f'{link}_proximal', (0, 0, 0)), chains[f, 0],
                                       atol=1e-12)
            np.testing.assert_allclose(in_gripper_link(transforms, f'{link}_distal', (0, 0, 0)), chains[f, 1],
                                       atol=1e-12)
            pads = (in_gripper_link(transforms, f'{link}_proximal', (geo.c1, geo.w / 2, 0)) +
                    in_gripper_link(transforms, f'{link}_distal', (geo.c2, geo.w / 2, 0))) / 2
            np.testing.assert_allclose(pads, centres[f], atol=1e-12)


def test_an_unmeasured_proximal_joint_follows_from_the_five_bar_kinematics():
    description = load_description('uma_2f_rigid')
    joints = np.array([[0.2, np.nan, 0.4], [-0.1, np.nan, 0.6]])
    angles = joint_angles(description, joints)
    expected = five_bar_theta1(description.geometry, joints[:, 0], joints[:, 2])
    assert np.isfinite(expected).all()
    assert [angles['finger1_proximal_joint'], angles['finger2_proximal_joint']] == pytest.approx(expected)
    moving = {t.child for t in RobotModel(expand_xacro('uma_2f_rigid')).transforms(angles)}
    assert {'finger1_proximal', 'finger2_proximal'} <= moving


def test_every_shape_is_drawn_in_a_frame_of_the_urdf(gripper):
    description, robot = gripper
    inputs = scene.Inputs(joints=sample(description, np.random.default_rng(1)), wrench=np.array([4.0, -2.0, 0.2]),
                          wrench_truth=np.array([4.5, -2.5, 0.25]), intent=np.array([4.0, 0.0]),
                          contact=np.ones((3, description.n_fingers)), limb=np.array([0.001, 0.0, 0.05]),
                          limb_truth=np.zeros(3), controller='running')
    shapes = scene.scene(description, inputs)
    # the node puts every shape in PREFIXgripper_link: the frame the URDF defines, prefixed alike
    assert names.DEFAULT_FRAME in robot.links
    assert 'p_' + names.DEFAULT_FRAME in RobotModel(expand_xacro(description.name, 'p_')).links
    drawn = {s.ns for s in shapes}
    assert {'wrench', 'wrench_torque', 'wrench_truth', 'wrench_truth_torque', 'intent', 'limb', 'limb_truth',
            'fingers', 'contact_normal', 'contact_tangential', 'controller', 'status'} <= drawn
    for s in shapes:
        assert np.isfinite(s.points).all(), s


def test_the_wrench_arrow_is_the_force_times_its_scale():
    description = load_description('taislab_4f_compliant')
    scales = scene.Scales(force=0.004)
    (arrow,) = [s for s in scene.scene(description, scene.Inputs(wrench=np.array([3.0, -4.0, 0.0])), scales)
                if s.ns == 'wrench']
    np.testing.assert_allclose(arrow.points[0], 0.0)
    np.testing.assert_allclose(arrow.points[1], [0.012, 0.0, -0.016])     # (3, 0, -4) N x 4 mm/N


@pytest.mark.parametrize('torque', [0.3, -0.3, 5.0])
def test_the_torque_arc_turns_by_its_scale_about_z(torque):
    scales = scene.Scales(torque=3.0, torque_radius=0.05)
    line, head = scene.torque_arc('t', torque, scales, (1, 1, 1, 1))
    assert np.allclose(line.points[:, 2], 0.0) and np.allclose(np.linalg.norm(line.points[:, :2], axis=1), 0.05)
    angles = np.unwrap(np.arctan2(line.points[:, 1], line.points[:, 0]))
    sweep = min(abs(torque) * 3.0, 1.9 * math.pi)            # capped short of a full turn
    assert angles[-1] - angles[0] == pytest.approx(math.copysign(sweep, torque))
    # the arrowhead points on along the arc: counter-clockwise seen from +Z for a positive torque
    direction = head.points[1] - head.points[0]
    turn = np.cross(line.points[-1], direction)[2]
    assert np.sign(turn) == np.sign(torque)


def test_a_finger_is_slipping_past_mu_times_its_normal_force_else_its_grip_state():
    description = load_description('taislab_4f_compliant')
    # normal, tangential, squeeze per finger: off, slipping, inside the cone, exactly on it
    contact = np.array([[0.0, 2.0, 2.0, 2.0], [0.0, 1.01, 0.5, 1.0], [0.0, 4.0, 4.0, 4.0]])
    states = scene.finger_states(scene.Inputs(contact=contact, grip={'enabled': True}), mu=0.5)
    assert states == ['off', 'slipping', 'regulated', 'regulated']
    states = scene.finger_states(scene.Inputs(contact=contact, grip={'enabled': True, 'at_bound': True}), 0.5)
    assert states == ['off', 'slipping', 'at_bound', 'at_bound']
    assert scene.finger_states(scene.Inputs(contact=contact), 0.5)[2] == 'fixed'
    joints = sample(description, np.random.default_rng(2))
    shapes = scene.scene(description, scene.Inputs(joints=joints, contact=contact))
    fingers = {s.id: s.colour for s in shapes if s.ns == 'fingers'}
    assert fingers[1] == scene.COLOURS['slipping'] and fingers[0] == scene.COLOURS['off']
    # a finger off the forearm has no contact arrows; the others have the squeeze along the normal
    normals = {s.id: s for s in shapes if s.ns == 'contact_normal'}
    assert set(normals) == {1, 2, 3}
    length = np.linalg.norm(normals[2].points[1] - normals[2].points[0])
    assert length == pytest.approx(scene.Scales().force * 4.0)


def test_the_controller_state_is_the_palm_colour():
    description = load_description('taislab_4f_compliant')
    for state in ('running', 'stopping', 'latched', 'disabled', None, 'something new'):
        (palm,) = [s for s in scene.scene(description, scene.Inputs(controller=state)) if s.ns == 'controller']
        assert palm.colour == scene.COLOURS[state if state in scene.COLOURS else 'unknown']


def test_the_forearm_lies_along_gripper_y_turned_by_its_yaw():
    shape = scene.forearm('limb', (0.002, 0.01, 0.3), scene.Scales(), (1, 1, 1, 1))
    axis = rotate(np.array(shape.orientation), (0, 0, 1))         # a cylinder's axis is its own Z
    np.testing.assert_allclose(axis, [-math.sin(0.3), math.cos(0.3), 0.0], atol=1e-12)
    np.testing.assert_allclose(shape.points[0], [0.002, 0.0, 0.01])


def test_the_schemas_carry_every_type_a_message_uses():
    text = ros2msg_schema('visualization_msgs/msg/MarkerArray')
    used = [line.split()[1] for line in text.splitlines() if line.startswith('MSG: ')]
    assert {'visualization_msgs/Marker', 'std_msgs/Header', 'builtin_interfaces/Time', 'geometry_msgs/Pose',
            'std_msgs/ColorRGBA', 'builtin_interfaces/Duration'} <= set(used)
    assert len(used) == len(set(used))
    assert text.startswith('visualization_msgs/Marker[] markers') or 'Marker[] markers' in text.split('=' * 80)[0]
    with pytest.raises(SchemaError):
        ros2msg_schema('no_such_msgs/msg/Thing')
    with pytest.raises(SchemaError):
        ros2msg_schema('not a type')


def test_the_foxglove_layout_is_what_the_module_builds_and_names_served_topics():
    assert layout.main(['--check']) == 0, 'run .venv/bin/python -m gripper_view.layout'
    text = (REPO / 'config' / 'foxglove' / 'phri_gripper.json').read_text()
    for topic in ('markers', 'robot_description', names.INTERACTION_WRENCH, names.GROUND_TRUTH_WRENCH,
                  names.GRIP_CMD, names.TWIST_CMD):
        assert f'"{names.bag_topic(topic)}' in text, topic
    assert f'"{names.DIAGNOSTICS}"' in text and f'"{names.DEFAULT_FRAME}"' in text


def test_the_rviz_configuration_shows_the_same_view():
    config = yaml.safe_load((REPO / 'config' / 'rviz' / 'phri_gripper.rviz').read_text())['Visualization Manager']
    assert config['Global Options']['Fixed Frame'] in RobotModel(expand_xacro(names.DEFAULT_GRIPPER)).links
    displays = {d['Class']: d for d in config['Displays']}
    assert displays['rviz_default_plugins/MarkerArray']['Topic']['Value'] == names.bag_topic('markers')
    model = displays['rviz_default_plugins/RobotModel']['Description Topic']
    assert model['Value'] == names.bag_topic('robot_description')
    assert model['Durability Policy'] == 'Transient Local'
