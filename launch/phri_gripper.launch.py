"""The gripper on a robot PC: its model, the driver, the estimator and the controller.

    ros2 launch phri_gripper phri_gripper.launch.py gripper:=taislab_4f_compliant \
        backend:=serial port:=/dev/ttyACM0 protocol:=taislab_v8 namespace:=gripper \
        twist_topic:=/servo_node/delta_twist_cmds servo_status_topic:=/servo_node/status \
        arm_pose_topic:=/franka_robot_state_broadcaster/current_pose

view:=true adds gripper_view: markers, and a Foxglove server on ws://localhost:8765
(config/foxglove/, config/rviz/; docs/view.md); robot_state_publisher gives it the tf and
the robot_description.

robot_state_publisher turns the driver's joint_states into the gripper's tf from
urdf/<gripper>.urdf.xacro; each node reads its defaults from config/<node>.yaml. With
twist_topic:=/servo_node/delta_twist_cmds the controller commands MoveIt Servo
(config/servo/panda_servo.yaml; the arm's model must hold the gripper: docs/frames.md).
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import Command, LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue

SHARE = get_package_share_directory('phri_gripper')
ARGUMENTS = {
    'gripper': ('taislab_4f_compliant', 'gripper description (config/grippers/<gripper>.yaml)'),
    'backend': ('', 'driver backend: serial or sim; empty: serial when a port is given, else sim'),
    'port': ('', 'serial port of the gripper, e.g. /dev/ttyACM0'),
    'protocol': ('taislab_v8', 'serial protocol: taislab_v8 or phri_frame_v1'),
    'namespace': ('gripper', 'namespace of the nodes and their topics'),
    'twist_topic': ('twist_cmd', "the controller's output; /servo_node/delta_twist_cmds for MoveIt Servo"),
    # hand guiding: the controller's further inputs (docs/safety.md)
    'enabling_device_topic': ('enabling_device', 'the enabling device (std_msgs/Bool, true while held)'),
    'protective_stop_topic': ('protective_stop', 'the protective stop (std_msgs/Bool, true: stop)'),
    'servo_status_topic': ('servo_status', "MoveIt Servo's status (std_msgs/Int8): /servo_node/status"),
    'arm_pose_topic': ('arm_pose', "gripper_link's measured pose in the arm's base frame "
                       "(geometry_msgs/PoseStamped), e.g. a robot state broadcaster's current pose"),
    'require_enabling_device': ('true', 'the arm moves only while the enabling device is held'),
    'require_arm_feedback': ('false', 'enable needs a fresh arm_pose and a stale one stops'),
    'view': ('false', 'true: also gripper_view (markers and a Foxglove server, docs/view.md)'),
}


def config(node):
    return os.path.join(SHARE, 'config', f'{node}.yaml')


def generate_launch_description():
    arg = {name: LaunchConfiguration(name) for name in ARGUMENTS}
    xacro_file = [os.path.join(SHARE, 'urdf', ''), arg['gripper'], '.urdf.xacro']
    gripper = {'gripper': arg['gripper']}
    return LaunchDescription([
        *(DeclareLaunchArgument(name, default_value=default, description=doc)
          for name, (default, doc) in ARGUMENTS.items()),
        Node(package='robot_state_publisher', executable='robot_state_publisher',
             namespace=arg['namespace'],
             parameters=[{'robot_description': ParameterValue(
                 Command(['xacro ', *xacro_file]), value_type=str)}]),
        Node(package='phri_gripper', executable='gripper_driver', namespace=arg['namespace'],
             parameters=[config('gripper_driver'), gripper, {
                 'backend': arg['backend'], 'port': arg['port'], 'protocol': arg['protocol']}]),
        Node(package='phri_gripper', executable='force_estimator', namespace=arg['namespace'],
             parameters=[config('force_estimator'), gripper]),
        Node(package='phri_gripper', executable='compliance_controller', namespace=arg['namespace'],
             parameters=[config('compliance_controller'), gripper, {
                 'require_enabling_device': ParameterValue(arg['require_enabling_device'], value_type=bool),
                 'require_arm_feedback': ParameterValue(arg['require_arm_feedback'], value_type=bool)}],
             remappings=[('twist_cmd', arg['twist_topic']),
                         ('enabling_device', arg['enabling_device_topic']),
                         ('protective_stop', arg['protective_stop_topic']),
                         ('servo_status', arg['servo_status_topic']),
                         ('arm_pose', arg['arm_pose_topic'])]),
        Node(package='phri_gripper', executable='gripper_view', namespace=arg['namespace'],
             parameters=[config('gripper_view'), gripper, {'publish_description': False}],
             condition=IfCondition(arg['view'])),
    ])
