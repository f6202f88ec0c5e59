"""The grip loop as a user runs it: gripper_driver's simulated gripper, force_estimator and
grip_controller, each in its own process, over real DDS. The simulated person pulls the
forearm out of the grasp (`pull_free`, seed 1: about 13 N when the fixed grasp starts to
slide, 5 s in). With the grip controller enabled the forearm moves at most half as far as
with the fixed grasp, and the grip command never passes the comfort bound."""
import numpy as np
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool

from gripper_model.description import load_description
from msg_conventions import names
from msg_conventions.ros import contract_qos, stamp_to_ns
from test.support.rosutil import NodeProcess, TestNode

BOUND = load_description('taislab_4f_compliant').comfort.max_grip_pwm
SIM = {'backend': 'sim', 'sim_profile': 'pull_free', 'sim_seed': 1, 'sim_profile_period': 12.0}
RUN_FOR = 7.0     # s of the profile: the fixed grasp slides from 5.0 s on (bench/results/grip.md)


def largest_displacement(regulate: bool):
    """The forearm's largest |x, z| in the grasp [m] over the first RUN_FOR s of the profile,
    and every grip command received."""
    poses, commands = [], []
    with NodeProcess('force_estimator.node') as estimator, NodeProcess('grip_controller.node') as grip, \
            TestNode('grip_loop_probe') as tn:
        tn.node.create_subscription(PoseStamped, names.GROUND_TRUTH_LIMB_POSE, lambda m: poses.append(
            (stamp_to_ns(m.header.stamp), m.pose.position.x, m.pose.position.z)), contract_qos())
        tn.node.create_subscription(JointState, names.GRIP_CMD, lambda m: commands.append(list(m.effort)),
                                    contract_qos())
        assert estimator.wait_for_output('estimating the interaction wrench'), estimator.text()
        assert grip.wait_for_output('grip controller ready'), grip.text()
        if regulate:
            enable = tn.node.create_client(SetBool, 'grip_controller/enable')
            assert enable.wait_for_service(timeout_sec=15.0)
            future = enable.call_async(SetBool.Request(data=True))
            assert tn.wait_until(future.done, 10.0) and future.result().success
        with NodeProcess('gripper_driver.node', SIM) as driver:
            assert tn.wait_until(lambda: poses and poses[-1][0] - poses[0][0] > RUN_FOR * 1e9, RUN_FOR + 30.0), \
                driver.text()
            assert driver.stop() == 0, driver.text()
        assert grip.stop() == 0 and estimator.stop() == 0
    stamps, x, z = np.array(poses).T
    held = stamps - stamps[0] <= RUN_FOR * 1e9
    return np.hypot(x[held], z[held]).max(), commands


def test_the_regulated_grip_halves_the_pull_out_of_the_grasp_within_the_comfort_bound():
    fixed, fixed_commands = largest_displacement(regulate=False)
    regulated, commands = largest_displacement(regulate=True)
    assert fixed > 0.010, f'the fixed grasp should let the forearm slide: {fixed * 1e3:.2f} mm'
    assert fixed_commands == []                    # disabled: no grip command at all
    assert regulated <= 0.5 * fixed, f'{regulated * 1e3:.2f} mm regulated, {fixed * 1e3:.2f} mm fixed'
    assert commands and max(max(c) for c in commands) > 0.28      # it did close
    assert max(max(c) for c in commands) <= BOUND
