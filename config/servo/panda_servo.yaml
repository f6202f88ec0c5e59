# MoveIt Servo on a Franka Panda, commanded by phri_gripper's compliance_controller.
# Load it as Servo's `moveit_servo` parameters (the MoveIt Servo demos do:
# {"moveit_servo": yaml.safe_load(<this file>)}), with the robot description holding the
# gripper mounted on the flange (docs/frames.md), so that gripper_link is a link of the model.
# Remap the controller's output to Servo's input (launch/phri_gripper.launch.py does with
# twist_topic:=/servo_node/delta_twist_cmds):  twist_cmd:=/servo_node/delta_twist_cmds

move_group_name: panda_arm
planning_frame: panda_link0       # MoveIt's planning frame (Servo up to Iron reads it here;
                                  # later Servo takes it from the move group)
ee_frame: gripper_link            # the end-effector frame: the grasp centre of the mounted gripper
ee_frame_name: gripper_link       # the same, under the name Servo up to Iron reads
robot_link_command_frame: gripper_link   # Servo up to Iron: the twists' frame; later Servo
                                         # reads it from each twist's frame_id (gripper_link)

# The controller sends twists in m/s and rad/s (its own gains and limits bound them).
command_in_type: speed_units
scale:
  linear: 0.25                    # m/s: the controller's hard speed ceiling (max_speed ≤ 0.25)
  rotational: 0.5                 # rad/s: its angular limit

# A twist is stamped with the gripper sample it came from, so this bounds the age of the
# whole chain (sensor -> estimator -> controller -> Servo). The controller itself refuses
# wrenches older than 0.1 s and sends an explicit zero twist when its input stops.
incoming_command_timeout: 0.1
cartesian_command_in_topic: ~/delta_twist_cmds
apply_twist_commands_about_ee_frame: true

publish_period: 0.01              # 100 Hz, the gripper's sample rate
command_out_type: trajectory_msgs/JointTrajectory
command_out_topic: /panda_arm_controller/joint_trajectory
joint_topic: /joint_states
check_collisions: true
