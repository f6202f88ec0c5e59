"""The driver's grasp simulator driven by the person's wrench from a topic (`sim_profile:=topic`,
what arm_sim publishes): the fingers deflect by what the person does, a stale wrench is not
applied, one in another frame is refused and counted."""
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import JointState

from msg_conventions import names
from msg_conventions.ros import contract_qos, ns_to_stamp
from test.support import rosutil
from test.support.rosutil import NodeProcess


class Person(rosutil.TestNode):
    def __init__(self):
        super().__init__()
        self.truth, self.joints, self.diagnostics = [], [], []
        self.node.create_subscription(WrenchStamped, names.GROUND_TRUTH_WRENCH, self.truth.append, contract_qos())
        self.node.create_subscription(JointState, names.JOINT_STATES, self.joints.append, contract_qos())
        self.node.create_subscription(DiagnosticArray, names.DIAGNOSTICS, self.on_diagnostics, 10)
        self.publisher = self.node.create_publisher(WrenchStamped, names.PERSON_WRENCH, contract_qos())

    def on_diagnostics(self, msg):
        for status in msg.status:
            if 'gripper_driver' in status.name:
                self.diagnostics.append({kv.key: kv.value for kv in status.values})

    def push(self, fx, fz, tz, seconds, frame='gripper_link'):
        """Publish the wrench at 100 Hz for `seconds`; the truth and joints received meanwhile."""
        first_truth, first_joints = len(self.truth), len(self.joints)
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            msg = WrenchStamped()
            msg.header.stamp = ns_to_stamp(self.node.get_clock().now().nanoseconds)
            msg.header.frame_id = frame
            msg.wrench.force.x, msg.wrench.force.z, msg.wrench.torque.z = fx, fz, tz
            self.publisher.publish(msg)
            time.sleep(0.01)
        truth = np.array([[m.wrench.force.x, m.wrench.force.z, m.wrench.torque.z] for m in self.truth[first_truth:]])
        joints = np.array([m.position for m in self.joints[first_joints:]])
        return truth, joints


def test_the_person_s_wrench_from_the_topic_deflects_the_simulated_grasp():
    with NodeProcess('gripper_driver.node', {'sim_profile': 'topic', 'sim_realism': 'ideal'}) as driver, \
            Person() as person:
        assert driver.wait_for_output('with the sim backend'), driver.text()
        assert person.wait_matched(person.publisher, timeout=15)
        assert person.wait_until(lambda: len(person.truth) > 50, 15)
        rest_truth, rest_joints = person.push(0.0, 0.0, 0.0, 1.0)
        truth, joints = person.push(6.0, 0.0, 0.1, 1.5)
        late = truth[len(truth) // 2:]          # settled (the quasi-static grasp follows within a step)
        # the limb's force on the gripper is the person's, less the person's hold spring
        # (5 N/m over a few mm: under 0.05 N)
        assert np.abs(late - [6.0, 0.0, 0.1]).max() < 0.05, late[-1]
        assert np.abs(joints[len(joints) // 2:].mean(0) - rest_joints.mean(0)).max() > 0.01   # rad: they deflect
        assert np.abs(rest_truth).max() < 0.05
        # a wrench in another frame is refused and counted; silence past the timeout: none applied
        person.push(6.0, 0.0, 0.0, 0.5, frame='panda_link0')
        time.sleep(0.5)
        quiet = person.truth[-20:]
        assert max(abs(m.wrench.force.x) for m in quiet) < 0.05
        assert person.wait_until(lambda: person.diagnostics and
                                 int(person.diagnostics[-1].get('dropped_person_wrench_frame', 0)) > 10, 5)
        assert int(person.diagnostics[-1]['steps_without_a_fresh_person_wrench']) > 50
    assert driver.proc.returncode == 0, driver.text()
