"""The controller, fed the estimate, commands motion the way the person pushes and twists:
on the real active-compliance recordings, the commanded twist against the arm's recorded
motion (which followed the person), both in gripper_link."""
import numpy as np
import pytest

from compliance_controller.law import TWIST_INDEX
from gripper_model.description import load_description
from phri_tools.arm_motion import agreement, arm_motion, commanded_twist, rotation_from_rpy, rotation_vector
from phri_tools.offline import estimate_bag
from test.support.paths import REPO

FOUR = load_description('taislab_4f_compliant')


def test_rotation_vector_inverts_a_known_rotation():
    axis = np.array([1.0, -2.0, 0.5]) / np.linalg.norm([1.0, -2.0, 0.5])
    angle = 0.7
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    rotation = np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k     # Rodrigues
    np.testing.assert_allclose(rotation_vector(rotation), angle * axis, atol=1e-12)
    np.testing.assert_allclose(rotation_from_rpy(0, 0, np.pi / 2) @ [1, 0, 0], [0, 1, 0], atol=1e-15)


@pytest.mark.parametrize('bag, axis, kind, index, moving_above', [
    ('complY1', 0, 'linear', 0, 0.01),      # sideways: vx from Fx against the arm's x velocity
    ('complT1', 2, 'angular', 2, 0.05),     # twist: wz from Tz against the arm's z rate
])
def test_the_controller_commands_the_arms_recorded_motion(bag, axis, kind, index, moving_above):
    path = REPO / 'bags' / 'real' / bag
    result = estimate_bag(path, FOUR)
    twist = commanded_twist(result.wrench, result.bag.stamps_ns)
    linear, angular = arm_motion(path).at(result.bag.stamps_ns)
    arm = (linear if kind == 'linear' else angular)[:, index]
    other = np.delete(linear if kind == 'linear' else angular, index, axis=1)
    # the person moved the arm along this one axis of gripper_link (the frame is right)...
    assert np.nanstd(arm) > 5 * np.nanstd(other, axis=0).max()
    found = agreement(twist[:, TWIST_INDEX[axis]], arm, moving_above)
    # ...and the controller commands that motion: the same sign nearly everywhere both move
    # (the arm lags its command by ~0.1 s, so the sign differs only around reversals)
    assert found.moving > 1000
    assert found.correlation > 0.9 and found.same_sign > 0.95, found
