"""grip_cmd into the driver: checked, capped at the comfort bound, refused and counted
otherwise; offline (the gate) and through real topics (simulated and V8 devices)."""
import math

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool

from gripper_driver.grip_command import GripCommandRefused, GripGate
from gripper_driver.sim_backend import SIM_TORQUE_PER_DUTY
from gripper_model.description import load_description
from msg_conventions import names
from msg_conventions.ros import contract_qos
from phri_live.emulators import PtyPort, V8Emulator, v8_degrees_from_bag
from test.support.rosutil import NodeProcess, TestNode

FOUR = load_description('taislab_4f_compliant')
ACTUATORS = list(names.actuator_joint_names(4))
BOUND = FOUR.comfort.max_grip_pwm


def test_gate_orders_caps_and_refuses():
    gate = GripGate(FOUR, closed=True)
    np.testing.assert_array_equal(gate.accept(ACTUATORS[::-1], [0.3, 0.31, 0.32, 0.33]),
                                  [0.33, 0.32, 0.31, 0.3])
    np.testing.assert_array_equal(gate.accept(ACTUATORS, [0.3, 0.9, 0.3, 1.0]), [0.3, BOUND, 0.3, BOUND])
    assert (gate.accepted, gate.bounded) == (2, 1)
    refused = {
        'unknown_joint': (ACTUATORS[:3] + ['finger5_actuator_joint'], [0.3] * 4),
        'wrong_joints': (ACTUATORS[:3], [0.3] * 3),
        'out_of_range': (ACTUATORS, [0.3, -0.01, 0.3, 0.3]),
    }
    for cause, (joints, effort) in refused.items():
        with pytest.raises(GripCommandRefused) as err:
            gate.accept(joints, effort)
        assert err.value.cause == cause
    for bad in (math.nan, math.inf, 1.5):
        with pytest.raises(GripCommandRefused, match='out_of_range'):
            gate.accept(ACTUATORS, [0.3, 0.3, bad, 0.3])
    with pytest.raises(GripCommandRefused, match='wrong_joints'):
        gate.accept(ACTUATORS[:2] * 2, [0.3] * 4)
    with pytest.raises(GripCommandRefused, match='wrong_joints'):
        gate.accept(ACTUATORS, [0.3] * 3)
    gate.closed = False
    with pytest.raises(GripCommandRefused, match='grasp_open'):
        gate.accept(ACTUATORS, [0.3] * 4)
    with pytest.raises(GripCommandRefused, match='no_comfort_bound'):
        GripGate(load_description('uma_2f_rigid'), closed=True).accept(names.actuator_joint_names(2), [0.3] * 2)
    assert (gate.accepted, gate.bounded) == (2, 1)


class Probe(TestNode):
    def __init__(self):
        super().__init__()
        self.diagnostics, self.poses = [], []
        self.grip = self.node.create_publisher(JointState, names.GRIP_CMD, contract_qos())
        self.node.create_subscription(DiagnosticArray, names.DIAGNOSTICS, self.on_diagnostics, 10)
        self.node.create_subscription(PoseStamped, names.GROUND_TRUTH_LIMB_POSE, self.poses.append,
                                      contract_qos())
        self.grip_service = self.node.create_client(SetBool, 'gripper_driver/grip')

    def on_diagnostics(self, msg):
        self.diagnostics += [{kv.key: kv.value for kv in s.values} for s in msg.status
                             if 'gripper_driver' in s.name]

    def send(self, joints, effort):
        self.grip.publish(JointState(name=list(joints), effort=[float(v) for v in effort]))

    def reported(self, key, value):
        return self.wait_until(lambda: any(d.get(key) == value for d in self.diagnostics), 15)

    def call_grip(self, close):
        assert self.grip_service.wait_for_service(timeout_sec=10)
        future = self.grip_service.call_async(SetBool.Request(data=close))
        assert self.wait_until(future.done, 10)
        return future.result()


def test_sim_driver_sets_the_simulated_grip_and_counts_what_it_refuses():
    """The simulated servos' torque limit follows accepted commands (duty x the simulator's
    calibration), capped at the comfort bound; bad commands change nothing and are counted
    by cause; after ~/grip false a command is refused (grasp_open), and ~/grip true goes back
    to the fixed grasp. The limb's true pose is published with every sample."""
    params = {'sim_profile': 'hold', 'diagnostics_period': 0.2}
    with NodeProcess('gripper_driver.node', params) as driver, Probe() as probe:
        assert driver.wait_for_output('with the sim backend'), driver.text()
        assert probe.wait_matched(probe.grip), driver.text()
        fixed = ' '.join(['0.180'] * 4)
        assert probe.reported('sim_torque_limit', fixed)
        probe.send(ACTUATORS, [0.35, 0.35, 0.4, 0.4])
        assert probe.reported('sim_torque_limit', ' '.join(f'{SIM_TORQUE_PER_DUTY * d:.3f}' for d in
                                                            (0.35, 0.35, 0.4, 0.4)))
        probe.send(ACTUATORS, [0.9] * 4)
        capped = ' '.join([f'{SIM_TORQUE_PER_DUTY * BOUND:.3f}'] * 4)
        assert probe.reported('sim_torque_limit', capped)
        assert probe.reported('grip_cmd_bounded', '1')
        probe.send(ACTUATORS, [0.3, 0.3, math.nan, 0.3])
        probe.send(ACTUATORS, [0.3, 0.3, 1.2, 0.3])
        probe.send(ACTUATORS[:3] + ['finger9_actuator_joint'], [0.3] * 4)
        assert probe.reported('grip_cmd_refused_out_of_range', '2')
        assert probe.reported('grip_cmd_refused_unknown_joint', '1')
        assert probe.call_grip(False).success
        probe.send(ACTUATORS, [0.3] * 4)
        assert probe.reported('grip_cmd_refused_grasp_open', '1')
        assert probe.call_grip(True).success
        assert probe.reported('sim_torque_limit', fixed)
        assert probe.diagnostics[-1]['grip_cmd_accepted'] == '2'
        assert probe.wait_until(lambda: len(probe.poses) > 10)
        pose = probe.poses[-1]
        assert pose.header.frame_id == names.DEFAULT_FRAME and pose.pose.orientation.w > 0.99
        assert abs(pose.pose.position.x) < 0.01 and abs(pose.pose.position.z) < 0.01
        assert 'Traceback' not in driver.text()
    assert driver.proc.returncode == 0


def test_v8_driver_sends_the_grip_as_goal_pwm_per_finger(tmp_path):
    """V8: an accepted command goes out as one goal PWM line, duty x 885 per finger; none
    before the grasp was closed by ~/grip, none that was refused."""
    path = tmp_path / 'ttyV8'
    port = PtyPort(path)
    emulator = V8Emulator(port, v8_degrees_from_bag('bags/real/interT1')[700:], rate=100).start()
    try:
        with Probe() as probe, NodeProcess('gripper_driver.node', {
                'protocol': 'taislab_v8', 'port': str(path), 'diagnostics_period': 0.2}) as driver:
            assert probe.wait_matched(probe.grip), driver.text()
            probe.send(ACTUATORS, [0.3] * 4)
            assert probe.reported('grip_cmd_refused_grasp_open', '1')
            assert probe.call_grip(True).success
            probe.send(ACTUATORS, [0.3, 0.32, 0.34, 0.6])
            assert probe.wait_until(lambda: b'266,283,301,407\n' in emulator.commands), emulator.commands
            probe.send(ACTUATORS, [0.3, 0.3, -0.3, 0.3])
            assert probe.reported('grip_cmd_refused_out_of_range', '1')
            assert probe.reported('grip_cmd_bounded', '1')
            assert emulator.commands[-1] == b'266,283,301,407\n'
        assert driver.proc.returncode == 0
    finally:
        emulator.stop()
        port.close()
