<?xml version="1.0"?>
<!-- The uma_2f_rigid gripper on its own (robot_state_publisher, RViz). Geometry from
     config/grippers/uma_2f_rigid.yaml. To mount it on an arm, include phri_gripper.macro.xacro
     in the arm's xacro instead (docs/frames.md). -->
<robot name="uma_2f_rigid" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:arg name="prefix" default=""/>
  <xacro:include filename="phri_gripper.macro.xacro"/>
  <xacro:phri_gripper gripper="uma_2f_rigid" prefix="$(arg prefix)" descriptions="../config/grippers"/>
</robot>
