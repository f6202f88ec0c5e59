<?xml version="1.0"?>
<!-- The phri_gripper macro: a gripper's links and joints from its description,
     config/grippers/<gripper>.yaml (the one source of the numbers).

     Frames (docs/frames.md):
       ${prefix}gripper_base   the mounting flange (root link); Z along the approach axis
       ${prefix}gripper_link   the grasp centre, X lateral (closing direction), Y along the
                               forearm (the finger joint axes), Z out of the palm toward the limb
       ${prefix}palm           the palm's surface
       ${prefix}finger{i}_base each finger's plane frame: origin at its proximal joint O1, x the
                               direction of angle zero (pointing away from the grasp centre),
                               y along gripper Z, joints about z; angles as in the papers
       ${prefix}finger{i}_{proximal,distal,lever}: the phalanges and the servo lever, each with
                               its x along the link; finger{i}_crank_tip is P2 (where the springs
                               attach), finger{i}_lever_tip is P3
     Joints: ${prefix}finger{i}_{actuator,proximal,distal}_joint, the contract's names. The elastic
     link (or rigid coupler) closes a loop a URDF tree cannot hold: it is not a joint here, and
     each of the three joints follows its own measured angle in joint_states.

     Mounting on an arm: parent="panda_link8" (any link) adds a fixed joint from it, with
     xyz / rpy the flange's pose in the parent.

     descriptions: the folder of the descriptions. xacro reads a relative one from the folder
     of the file that calls the macro (so the shipped <gripper>.urdf.xacro files, beside this
     one, pass "../config/grippers" and expand from any working directory). Default: this
     package's, found from where this file was included; it is absolute, and so right from
     any file, when the include is (an arm's xacro: $(find phri_gripper)/urdf/...). -->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:property name="phri_gripper_descriptions" lazy_eval="false"
                  value="${xacro.abs_filename('../config/grippers')}"/>

  <xacro:macro name="phri_gripper"
               params="gripper prefix:='' parent:='' xyz:='0 0 0' rpy:='0 0 0' descriptions:=''">
    <xacro:property name="d" value="${xacro.load_yaml(
        (descriptions or phri_gripper_descriptions) + '/' + gripper + '.yaml')}"/>
    <xacro:property name="m" value="${d['mount']}"/>
    <xacro:property name="g" value="${d['geometry']}"/>

    <link name="${prefix}gripper_base">
      <visual>
        <origin xyz="0 0 ${(m['palm_z'] - m['flange_z']) / 2}"/>
        <geometry><cylinder radius="0.045" length="${m['palm_z'] - m['flange_z']}"/></geometry>
      </visual>
    </link>
    <xacro:if value="${parent != ''}">
      <joint name="${prefix}gripper_mount_joint" type="fixed">
        <parent link="${parent}"/>
        <child link="${prefix}gripper_base"/>
        <origin xyz="${xyz}" rpy="${rpy}"/>
      </joint>
    </xacro:if>

    <link name="${prefix}gripper_link"/>
    <joint name="${prefix}gripper_link_joint" type="fixed">
      <parent link="${prefix}gripper_base"/>
      <child link="${prefix}gripper_link"/>
      <origin xyz="0 0 ${-m['flange_z']}"/>
    </joint>

    <link name="${prefix}palm"/>
    <joint name="${prefix}palm_joint" type="fixed">
      <parent link="${prefix}gripper_base"/>
      <child link="${prefix}palm"/>
      <origin xyz="0 0 ${m['palm_z'] - m['flange_z']}"/>
    </joint>

    <xacro:phri_gripper_fingers prefix="${prefix}" d="${d}" i="1"/>
  </xacro:macro>

  <!-- Fingers i..N, one after the other (xacro has no loop). -->
  <xacro:macro name="phri_gripper_fingers" params="prefix d i">
    <xacro:if value="${i &lt;= d['fingers']}">
      <xacro:phri_gripper_finger prefix="${prefix}" d="${d}" i="${i}"/>
      <xacro:phri_gripper_fingers prefix="${prefix}" d="${d}" i="${i + 1}"/>
    </xacro:if>
  </xacro:macro>

  <!-- A revolute joint about the finger plane's normal. The mechanism's limits are not
       modelled (the joints follow measured angles): the range is one turn. -->
  <xacro:macro name="phri_gripper_revolute" params="name parent child xyz">
    <joint name="${name}" type="revolute">
      <parent link="${parent}"/>
      <child link="${child}"/>
      <origin xyz="${xyz}"/>
      <axis xyz="0 0 1"/>
      <limit lower="${-pi}" upper="${pi}" effort="0" velocity="0"/>
    </joint>
  </xacro:macro>

  <xacro:macro name="phri_gripper_finger" params="prefix d i">
    <xacro:property name="m" value="${d['mount']}"/>
    <xacro:property name="g" value="${d['geometry']}"/>
    <xacro:property name="side" value="${d['layout'][i - 1]['side']}"/>
    <xacro:property name="y" value="${d['layout'][i - 1]['y']}"/>
    <xacro:property name="f" value="${prefix}finger${i}"/>

    <!-- O1 at (−side·finger_base_x, y, finger_base_z) in gripper_link; plane x along −side·X,
         y along Z, so the joint axes (z) lie along side·Y. -->
    <link name="${f}_base"/>
    <joint name="${f}_base_joint" type="fixed">
      <parent link="${prefix}palm"/>
      <child link="${f}_base"/>
      <origin xyz="${-side * m['finger_base_x']} ${y} ${m['finger_base_z'] - m['palm_z']}"
              rpy="${pi / 2} 0 ${pi * (1 + side) / 2}"/>
    </joint>

    <link name="${f}_proximal">
      <visual>
        <origin xyz="${g['a'] / 2} 0 0"/>
        <geometry><box size="${g['a']} ${g['w']} ${g['w']}"/></geometry>
      </visual>
    </link>
    <xacro:phri_gripper_revolute name="${f}_proximal_joint" parent="${f}_base"
                                 child="${f}_proximal" xyz="0 0 0"/>

    <link name="${f}_distal">
      <visual>
        <origin xyz="${g['a'] / 2} 0 0"/>
        <geometry><box size="${g['a']} ${g['w']} ${g['w']}"/></geometry>
      </visual>
    </link>
    <xacro:phri_gripper_revolute name="${f}_distal_joint" parent="${f}_proximal"
                                 child="${f}_distal" xyz="${g['a']} 0 0"/>

    <!-- P2 = O2 + b∠(θ1 + θ2 − ψ): the crank's tip, fixed to the distal phalanx. -->
    <link name="${f}_crank_tip"/>
    <joint name="${f}_crank_tip_joint" type="fixed">
      <parent link="${f}_distal"/>
      <child link="${f}_crank_tip"/>
      <origin xyz="${g['b'] * cos(-g['psi'])} ${g['b'] * sin(-g['psi'])} 0"/>
    </joint>

    <!-- The servo lever, about the servo axis at e∠(−γ) from O1; its tip P3 at d∠θa. -->
    <link name="${f}_lever">
      <visual>
        <origin xyz="${g['d'] / 2} 0 0"/>
        <geometry><box size="${g['d']} ${g['w'] / 2} ${g['w'] / 2}"/></geometry>
      </visual>
    </link>
    <xacro:phri_gripper_revolute name="${f}_actuator_joint" parent="${f}_base" child="${f}_lever"
                                 xyz="${g['e'] * cos(-g['gamma'])} ${g['e'] * sin(-g['gamma'])} 0"/>
    <link name="${f}_lever_tip"/>
    <joint name="${f}_lever_tip_joint" type="fixed">
      <parent link="${f}_lever"/>
      <child link="${f}_lever_tip"/>
      <origin xyz="${g['d']} 0 0"/>
    </joint>
  </xacro:macro>
</robot>
