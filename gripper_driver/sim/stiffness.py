"""The grasp's own stiffness: how far the held forearm moves in the fingers per unit of the
person's force (sideways, gripper X) and torque (about gripper Z).

The arm-person loop of the compliance controller sees the person's arm in series with this
spring (docs/stability.md): the arm moves the gripper, the fingers and the soft forearm give,
then the person's arm does. It is derived from the simulator's model of the gripper
description (its springs, the servo's torque limit at the closed grasp, the median forearm's
soft tissue; `Realism.ideal()`, so no friction), as the secant between a push each way of
`force` and `torque`, less the simulator's weak arm spring that keeps a free forearm defined
(`hold_stiffness`), which is not the grasp's. The descriptions carry the result
(`grasp_stiffness`); test/driver/test_grasp_stiffness.py derives it again.
"""
import numpy as np

from gripper_model.description import GripperDescription

from .simulator import GraspSimulator, Realism

SETTLE_STEPS = 50        # 0.5 s at 100 Hz: the quasi-static grasp settles in a few
HOLD = (5.0, 5.0, 0.05)  # the simulator's default hold (N/m, N/m, N m/rad)


def derive_grasp_stiffness(description: GripperDescription, force: float = 2.0,
                           torque: float = 0.1, grip_torque: float | None = None) -> tuple[float, float]:
    """(lateral [N/m], yaw [N m/rad]) of the grasp, at the closed grasp or at the servos'
    `grip_torque` [N m]; yaw 0 where the fingers have no lever about Z (all at one y: the
    grasp neither holds nor senses a twist)."""
    sim = GraspSimulator(description, profile='hold', realism=Realism.ideal(), hold_stiffness=HOLD)
    if grip_torque is not None:
        sim.set_grip_torque(grip_torque)
    t = 0.0

    def held(wrench) -> np.ndarray:
        nonlocal t
        for _ in range(SETTLE_STEPS):
            t += 0.01
            sample = sim.step(t, human_wrench=wrench)
        return sample.limb_displacement

    lateral = 2.0 * force / (held((force, 0.0, 0.0))[0] - held((-force, 0.0, 0.0))[0]) - HOLD[0]
    if not sim.twist_held:
        return float(lateral), 0.0
    yaw = 2.0 * torque / (held((0.0, 0.0, torque))[2] - held((0.0, 0.0, -torque))[2]) - HOLD[2]
    return float(lateral), float(yaw)
