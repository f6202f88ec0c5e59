"""arm_sim: a MuJoCo Franka Panda with the gripper at its flange, behind a Servo-like twist
interface, holding a simulated person's forearm (docs/arm_sim.md). The core has no rclpy:

    from arm_sim import ArmSim, PersonParams, ServoParams
    arm = ArmSim(flange_z=-0.08, palm_z=-0.0245, task='guide')
    arm.command([0.05, 0, 0, 0, 0, 0.1], 'gripper_link')   # a twist, received now
    arm.advance(0.01)                                       # physics and Servo, 10 ms on
    arm.pose(), arm.velocity(), arm.joints(), arm.status    # gripper_link in panda_link0; Servo's code
    arm.start_task(); arm.person_wrench_in_gripper()         # the person pulls; their wrench on the grasp

`node.py` is the ROS wrapper (the `arm_sim` executable).
"""
from .arm import COMMAND_FRAMES, ArmSim, JointGains
from .person import TASKS, Person, PersonParams
from .servo import ServoParams

__all__ = ['ArmSim', 'JointGains', 'COMMAND_FRAMES', 'Person', 'PersonParams', 'TASKS', 'ServoParams']
