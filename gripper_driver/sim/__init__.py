"""A quasi-static grasp simulator: a gripper holding a person's soft forearm. No rclpy.

API (used by the driver's `backend:=sim` and by closed-loop tests):

    from gripper_model.description import load_description
    from gripper_driver.sim import GraspSimulator, Realism

    sim = GraspSimulator(load_description('taislab_4f_compliant'), profile='push_x',
                         seed=1, realism=Realism.full(), duration=20.0, rate_hz=100.0)
    sample = sim.step(t)                   # t in s, increasing
    sample = sim.step(t, human_wrench=(fx, fz, tz), gripper_pose_offset=(x, z, phi))
    sim.grip(False)                        # open; sim.grip(True) closes again

`SimSample` fields: stamp_ns (int), joints (F, 3) [θa, θ1, θ2] as read by the sensors,
current (F,) [A], pwm (F,) [-1, 1], true_wrench (3,) [Fx, Fz, Tz] on the gripper (gripper
frame), limb_displacement (3,) [x, z, φ] from the rest grasp, true_joints, closed.

`Realism` switches each effect the analytical model does not know (servo dynamics,
friction and hysteresis, noise, quantisation, person variation); `Realism.ideal()` is the
estimator's own physics. `phri_tools.synth` runs a whole profile into arrays (`simulate`)
and writes them as a rosbag2 bag (`write_bag`; `phri synth`). The model is in `physics`
(docstring) and docs/simulator.md.
"""
from .physics import SimulationError
from .profiles import PROFILES, Profile
from .simulator import GraspSimulator, Realism, SimSample

__all__ = ['GraspSimulator', 'Realism', 'SimSample', 'SimulationError', 'Profile', 'PROFILES']
