<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>phri_gripper</name>
  <version>0.1.0</version>
  <description>
    Proprioceptive interaction-wrench estimation and active compliance for an
    underactuated pHRI gripper: serial/simulated driver, force estimator, compliance controller.
  </description>
  <maintainer email="phri-gripper@example.org">phri_gripper developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-sklearn</exec_depend>
  <exec_depend>python3-serial</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- launch/phri_gripper.launch.py and urdf/ -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>robot_state_publisher</exec_depend>
  <exec_depend>xacro</exec_depend>
  <!-- arm_sim: MuJoCo (the physics of the simulated Panda). Its PyPI package has no rosdep key:
       after rosdep install, pip install mujoco==4.2.0 (README.md, "On a robot PC") -->
  <!-- foxglove-sdk (gripper_view's Foxglove server) has no rosdep key either:
       pip install foxglove-sdk==0.30.3 (README.md, "On a robot PC") -->
  <!-- rosbags (the bags' reader and writer, for the phri tool) has no rosdep key:
       after rosdep install, pip install rosbags==0.11.9 (README.md, "On a robot PC") -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-xdist</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
