"""Completing a sample with the joints a gripper does not measure."""
import numpy as np

from gripper_model.kinematics import five_bar_theta1


class JointCompleter:
    """Fills θ1 of a rigid five-bar finger (measured: θa, θ2) from the kinematics of
    Ballesteros et al. (2020), where the sample leaves it NaN. Other grippers pass through."""

    def __init__(self, description):
        self.geometry = description.geometry
        self.active = (description.finger_type == 'rigid'
                       and 'proximal' not in description.measured_joints)

    def __call__(self, joints: np.ndarray) -> np.ndarray:
        joints = np.array(joints, dtype=float)
        if self.active:
            missing = np.isnan(joints[:, 1])
            joints[missing, 1] = five_bar_theta1(self.geometry, joints[missing, 0], joints[missing, 2])
        return joints
