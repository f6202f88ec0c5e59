<?xml version="1.0"?>
<!-- The taislab_4f_compliant gripper on its own (robot_state_publisher, RViz). Geometry from
     config/grippers/taislab_4f_compliant.yaml. To mount it on an arm, include phri_gripper.macro.xacro
     in the arm's xacro instead (docs/frames.md). -->
<robot name="taislab_4f_compliant" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:arg name="prefix" default=""/>
  <xacro:include filename="phri_gripper.macro.xacro"/>
  <xacro:phri_gripper gripper="taislab_4f_compliant" prefix="$(arg prefix)" descriptions="../config/grippers"/>
</robot>
