"""gripper_driver with the simulated gripper (backend:=sim, the default with no port):
the serial backend's topics plus ground truth, over real DDS, and ~/grip on the grasp."""
import numpy as np
from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool

from force_estimator.analytical import AnalyticalModel
from gripper_model.description import load_description
from msg_conventions import names
from msg_conventions.joints import JointLayout
from msg_conventions.ros import contract_qos, stamp_to_ns
from test.support.rosutil import NodeProcess, TestNode

READY = 'with the sim backend'


class Recorder:
    def __init__(self, tn: TestNode):
        self.messages = {t: {} for t in (names.JOINT_STATES, names.ACTUATOR_CURRENT,
                                         names.ACTUATOR_PWM, names.GROUND_TRUTH_WRENCH)}
        for topic, store in self.messages.items():
            kind = WrenchStamped if topic == names.GROUND_TRUTH_WRENCH else JointState
            tn.node.create_subscription(kind, topic, lambda m, s=store: s.__setitem__(
                stamp_to_ns(m.header.stamp), m), contract_qos())

    def complete_stamps(self):
        return sorted(set.intersection(*(set(m) for m in self.messages.values())))


def _call(tn, client, data: bool):
    future = client.call_async(SetBool.Request(data=data))
    assert tn.wait_until(future.done, 10.0)
    return future.result()


def test_sim_backend_publishes_what_the_serial_one_does_plus_truth_and_grips():
    description = load_description('taislab_4f_compliant')
    layout = JointLayout(4)
    params = {'sim_profile': 'push_x', 'sim_realism': 'ideal', 'sim_seed': 4}
    with NodeProcess('gripper_driver.node', params) as driver, TestNode() as tn:
        assert driver.wait_for_output(READY), driver.text()
        recorder = Recorder(tn)
        assert tn.wait_until(lambda: len(recorder.complete_stamps()) >= 300, 30.0)
        stamps = recorder.complete_stamps()
        # One set per sample, same stamp on all four topics, taken every 10 ms.
        steps = np.diff(stamps) * 1e-9
        assert (steps > 0).all() and abs(np.median(steps) - 0.01) < 0.002
        joints = np.array([layout.positions(recorder.messages[names.JOINT_STATES][s].name,
                                            recorder.messages[names.JOINT_STATES][s].position)
                           for s in stamps])
        truth = np.array([[w.wrench.force.x, w.wrench.force.z, w.wrench.torque.z] for w in
                          (recorder.messages[names.GROUND_TRUTH_WRENCH][s] for s in stamps)])
        current = [recorder.messages[names.ACTUATOR_CURRENT][s] for s in stamps]
        assert current[0].name == list(names.actuator_joint_names(4)) and len(current[0].effort) == 4
        # Without friction and noise the analytical estimate of the published joints is the
        # simulator's truth (the same physics solved the other way), laterally and in torque,
        # to the solver's tolerance: 1e-7 N·m per joint over 20 mm contact levers is 5e-6 N
        # per pad, 4e-5 N over 8 pads, and 1.6e-6 N·m at D/2 = 40 mm.
        estimate = AnalyticalModel(description).wrench(joints)
        np.testing.assert_allclose(estimate[:, 0], truth[:, 0], atol=4e-5)
        np.testing.assert_allclose(estimate[:, 2], truth[:, 2], atol=1.6e-6)

        grip = tn.node.create_client(SetBool, 'gripper_driver/grip')
        assert grip.wait_for_service(timeout_sec=10.0)
        assert _call(tn, grip, False).success
        def opened():
            # The servo levers back at their open stop (θa = 0) and nothing pushes the gripper.
            last = recorder.complete_stamps()[-1]    # the topics arrive independently
            levers = np.array(recorder.messages[names.JOINT_STATES][last].position).reshape(4, 3)[:, 0]
            wrench = recorder.messages[names.GROUND_TRUTH_WRENCH][last].wrench
            return bool(np.all(np.abs(levers) < 0.01) and abs(wrench.force.x) < 1e-9)
        assert tn.wait_until(opened, 10.0), 'the grasp never opened'
        assert _call(tn, grip, True).success
        assert tn.wait_until(lambda: not opened(), 10.0), 'the grasp never closed again'
    assert driver.stop() == 0, driver.text()


def test_sim_backend_for_the_two_finger_gripper_adds_the_five_bar_theta1():
    with NodeProcess('gripper_driver.node', {'gripper': 'uma_2f_rigid', 'sim_realism': 'ideal'}) as driver, \
            TestNode() as tn:
        assert driver.wait_for_output(READY), driver.text()
        recorder = Recorder(tn)
        assert tn.wait_until(lambda: len(recorder.complete_stamps()) >= 20, 30.0)
        msg = recorder.messages[names.JOINT_STATES][recorder.complete_stamps()[-1]]
        assert list(msg.name) == list(names.joint_names(2))
        assert np.isfinite(msg.position).all()
    assert driver.stop() == 0, driver.text()


def test_a_bad_sim_configuration_is_a_clear_startup_error():
    proc = NodeProcess('gripper_driver.node', {'sim_profile': 'dance'})
    proc.proc.wait(timeout=30)
    assert proc.stop() == 1
    assert 'cannot start' in proc.text() and "sim_profile 'dance'" in proc.text()
    assert 'Traceback' not in proc.text()
