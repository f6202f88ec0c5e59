"""The grasp stiffness each shipped description carries is its simulator model's: derived
again here (gripper_driver/sim/stiffness.py), to the description's rounding."""
import pytest

from gripper_driver.sim.stiffness import derive_grasp_stiffness
from gripper_model.description import available_grippers, load_description


@pytest.mark.parametrize('gripper', available_grippers())
def test_the_description_s_grasp_stiffness_is_its_model_s(gripper):
    description = load_description(gripper)
    lateral, yaw = derive_grasp_stiffness(description)
    assert description.grasp_stiffness.lateral == pytest.approx(lateral, abs=0.5)   # stored to 1 N/m
    assert description.grasp_stiffness.yaw == pytest.approx(yaw, abs=0.005)         # to 0.01 N m/rad


def test_a_grip_at_the_comfort_bound_stiffens_the_grasp_about_1_6_times():
    # The grip controller may close up to the comfort bound (goal PWM 0.46: 0.30 N m at the
    # servo, docs/simulator.md): the envelope's 1.5x nearly covers it (docs/stability.md).
    description = load_description('taislab_4f_compliant')
    closed = derive_grasp_stiffness(description)
    tight = derive_grasp_stiffness(description, grip_torque=0.30)
    assert 1.5 < tight[0] / closed[0] < 1.7 and 1.5 < tight[1] / closed[1] < 1.7
