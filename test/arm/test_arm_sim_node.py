"""The arm_sim node in its own process, through real topics and services: the arm's state at
its rate, twists in both frames, a refused frame, the person's wrench, a blocked arm."""
import math
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, TwistStamped, WrenchStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import Int8
from std_srvs.srv import SetBool, Trigger

from arm_sim.arm import ArmSim
from arm_sim.person import rotation_log
from gripper_model.description import load_description
from msg_conventions import names
from msg_conventions.ros import contract_qos, stamp_to_ns
from phri_tools.arm_motion import rotation_from_quaternion
from test.support import rosutil
from test.support.rosutil import NodeProcess

MOUNT = load_description('taislab_4f_compliant').mount


class Probe(rosutil.TestNode):
    def __init__(self):
        super().__init__()
        self.poses, self.status, self.joints, self.wrenches, self.diagnostics = [], [], [], [], []
        qos = contract_qos()
        qos.depth = 1000
        self.node.create_subscription(PoseStamped, names.ARM_POSE, self.poses.append, qos)
        self.node.create_subscription(Int8, names.SERVO_STATUS, self.status.append, qos)
        self.node.create_subscription(JointState, names.ARM_JOINT_STATES, self.joints.append, qos)
        self.node.create_subscription(WrenchStamped, names.PERSON_WRENCH, self.wrenches.append, qos)
        self.node.create_subscription(DiagnosticArray, names.DIAGNOSTICS, self.on_diagnostics, 10)
        self.twist = self.node.create_publisher(TwistStamped, names.TWIST_CMD, contract_qos())

    def on_diagnostics(self, msg):
        for status in msg.status:
            if 'arm_sim' in status.name:
                self.diagnostics.append({kv.key: kv.value for kv in status.values})

    def send(self, twist, frame, seconds) -> int:
        """Publish the twist every 10 ms for `seconds`; how many were sent."""
        end, sent = time.monotonic() + seconds, 0
        while time.monotonic() < end:
            msg = TwistStamped()
            msg.header.stamp = self.node.get_clock().now().to_msg()
            msg.header.frame_id = frame
            t = msg.twist
            t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z = twist
            self.twist.publish(msg)
            sent += 1
            time.sleep(0.01)
        return sent

    def pose(self):
        """The latest (position, rotation) of gripper_link in panda_link0."""
        m = self.poses[-1].pose
        q = m.orientation
        return (np.array([m.position.x, m.position.y, m.position.z]),
                rotation_from_quaternion([q.x, q.y, q.z, q.w]))

    def call(self, srv, name, request):
        return super().call(self.node.create_client(srv, f'arm_sim/{name}'), request, attempts=3)


def angle(a, b) -> float:
    return math.acos(np.clip(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)), -1, 1))


def test_the_node_moves_the_arm_by_twists_and_publishes_its_state_and_the_person():
    with NodeProcess('arm_sim.node', {'person_task': 'push'}) as sim, Probe() as probe:
        assert sim.wait_for_output('arm_sim ready', 30), sim.text()
        assert probe.wait_matched(probe.twist) and probe.wait_until(lambda: len(probe.poses) > 400, 15)
        # arm_pose at >= 100 Hz by its stamps (the node ticks every 5 ms)
        stamps = np.array([stamp_to_ns(m.header.stamp) for m in probe.poses[-400:]]) * 1e-9
        assert (len(stamps) - 1) / (stamps[-1] - stamps[0]) >= 100.0
        assert probe.poses[-1].header.frame_id == 'panda_link0'
        assert list(probe.joints[-1].name) == [f'panda_joint{i}' for i in range(1, 8)]
        p0, r0 = probe.pose()
        probe.send((0.05, 0, 0, 0, 0, 0), 'gripper_link', 0.5)
        time.sleep(0.5)
        p1, r1 = probe.pose()
        assert angle(p1 - p0, r0[:, 0]) < math.radians(1.0)          # along gripper_link's own +x
        assert 0.02 < np.linalg.norm(p1 - p0) < 0.05 * 0.6 * 1.1      # 0.5 s and the timeout, at most
        probe.send((0, 0, 0, 0, 0, 0.3), 'gripper_link', 0.5)
        time.sleep(0.5)
        p2, r2 = probe.pose()
        turned = rotation_log(r2 @ r1.T)
        assert angle(turned, r1[:, 2]) < math.radians(1.0) and np.linalg.norm(turned) > 0.1
        # another frame: refused, counted; the arm stays
        sent = probe.send((0.05, 0, 0, 0, 0, 0), 'tool0', 0.5)
        time.sleep(0.3)
        assert np.linalg.norm(probe.pose()[0] - p2) < 1e-4
        assert probe.wait_until(lambda: probe.diagnostics and
                                int(probe.diagnostics[-1]['twists_refused_unknown_frame']) == sent, 5)
        assert {m.data for m in probe.status} == {0}
        # the person pushes: 4 cm along gripper X through their 200 N/m
        assert probe.call(Trigger, 'start_task', Trigger.Request()).success
        time.sleep(1.0)
        w = probe.wrenches[-1]
        assert w.header.frame_id == 'gripper_link'
        # the arm gives way by its joints' stiffness: in series with the person's spring k,
        # F = k e / (1 + k c), c the arm's compliance along gripper X at this pose
        arm = ArmSim(MOUNT.flange_z, MOUNT.palm_z, start=probe.joints[-1].position)
        x = arm.pose().rotation[:, 0]
        jac = arm.jacobian_at(np.array(probe.joints[-1].position))[:3]
        c = x @ jac @ np.diag(1 / arm.kp) @ jac.T @ x
        assert w.wrench.force.x == pytest.approx(200.0 * 0.04 / (1 + 200.0 * c), rel=0.02)
        # blocked: the joints hold whatever is commanded
        assert probe.call(SetBool, 'block', SetBool.Request(data=True)).success
        p3 = probe.pose()[0]
        probe.send((0.05, 0, 0, 0, 0, 0), 'gripper_link', 0.5)
        assert np.linalg.norm(probe.pose()[0] - p3) < 1e-6
        assert probe.call(SetBool, 'block', SetBool.Request(data=False)).success
    assert sim.proc.returncode == 0, sim.text()
    assert 'Traceback' not in sim.text()


@pytest.mark.parametrize('param, value, message', [
    ('person_task', 'dance', "person_task 'dance'"),
    ('start_joints', '[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]', 'outside the joint limits'),
    ('lower_singularity_threshold', '40.0', 'below hard_stop_singularity_threshold'),
    ('servo_period', '0.5', "parameter 'servo_period'"),
])
def test_a_configuration_the_arm_cannot_run_is_one_fatal_line(param, value, message):
    with NodeProcess('arm_sim.node', {param: value}) as sim:
        sim.proc.wait(30)
    assert sim.proc.returncode == 1, sim.text()
    fatal = [line for line in sim.text().splitlines() if 'cannot start' in line]
    assert len(fatal) == 1 and message in fatal[0], sim.text()
    assert 'Traceback' not in sim.text()
