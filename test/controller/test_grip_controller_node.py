"""grip_controller in its own process: contact_forces in, grip_cmd out, over real DDS."""
import math

from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool

from msg_conventions import names
from msg_conventions.contact import contact_effort
from msg_conventions.ros import contract_qos, ns_to_stamp
from test.support.rosutil import NodeProcess, TestNode

READY = 'grip controller ready'
FLOOR, STEP, BOUND = 0.28, 0.005, 0.46


class Probe(TestNode):
    def __init__(self):
        super().__init__()
        self.commands, self.diagnostics = [], []
        self.contacts = self.node.create_publisher(JointState, names.CONTACT_FORCES, contract_qos())
        self.node.create_subscription(JointState, names.GRIP_CMD, self.commands.append, contract_qos())
        self.node.create_subscription(DiagnosticArray, names.DIAGNOSTICS, self.on_diagnostics, 10)
        self.enable_client = self.node.create_client(SetBool, 'grip_controller/enable')

    def on_diagnostics(self, msg):
        self.diagnostics += [{kv.key: kv.value for kv in s.values} for s in msg.status
                             if 'grip_controller' in s.name]

    def send(self, normal, tangential, squeeze, age=0.0, names_=None):
        stamp = self.node.get_clock().now().nanoseconds - int(age * 1e9)
        msg = JointState(name=list(names_ or names.contact_force_names(4)),
                         effort=contact_effort([normal] * 4, [tangential] * 4, [squeeze] * 4))
        msg.header.stamp = ns_to_stamp(stamp)
        self.contacts.publish(msg)

    def enable(self, on):
        assert self.enable_client.wait_for_service(timeout_sec=10)
        future = self.enable_client.call_async(SetBool.Request(data=on))
        assert self.wait_until(future.done, 10)
        return future.result()

    def reported(self, key, value):
        return self.wait_until(lambda: any(d.get(key) == value for d in self.diagnostics), 15)


def test_grip_follows_table_1_only_while_enabled_and_holds_on_bad_or_stale_input():
    with NodeProcess('grip_controller.node', {'diagnostics_period': 0.2, 'rate': 1000.0}) as node, \
            Probe() as probe:
        assert node.wait_for_output(READY), node.text()
        assert probe.wait_matched(probe.contacts), node.text()
        assert probe.wait_until(lambda: probe.node.count_publishers(names.GRIP_CMD) > 0)
        probe.send(2.0, 1.2, 5.0)                         # R = 0.83: no grip, but disabled
        assert probe.reported('contact_forces_received', '1')
        assert probe.commands == []
        assert probe.enable(True).success
        assert probe.wait_until(lambda: len(probe.commands) == 1)
        assert list(probe.commands[0].name) == list(names.actuator_joint_names(4))
        assert list(probe.commands[0].effort) == [FLOOR] * 4
        probe.send(2.0, 1.2, 5.0)
        assert probe.wait_until(lambda: len(probe.commands) == 2)
        # outside the cone: to what it asks with the safety factor, FLOOR x 1.2 / R, at once
        assert [round(v, 6) for v in probe.commands[1].effort] == [round(FLOOR * 1.2 / (0.5 * 2.0 / 1.2), 6)] * 4
        # stale, non-finite, malformed: counted, the grip holds
        probe.send(2.0, 1.2, 5.0, age=0.5)
        probe.send(2.0, math.nan, 5.0)
        probe.send(2.0, 1.2, 5.0, names_=list(names.contact_force_names(4))[:-1] + ['finger9_squeeze'])
        assert probe.reported('dropped_stale', '1')
        assert probe.reported('dropped_non_finite', '1')
        assert probe.reported('dropped_bad_message', '1')
        assert len(probe.commands) == 2
        sent = 5
        while probe.commands[-1].effort[0] < BOUND - 1e-9 and sent < 40:   # more load than the bound holds
            count = len(probe.commands)
            probe.send(2.0, 5.0, 5.0)
            sent += 1
            assert probe.wait_until(lambda: len(probe.commands) > count, 5)
        assert sent == 5 + 1                              # R = 0.2 asks for 0.40 x 6: the bound, at once
        probe.send(2.0, 5.0, 5.0)                         # at the bound: it holds, the limb may slide
        assert probe.reported('at_comfort_bound', 'True')
        assert max(max(c.effort) for c in probe.commands) <= BOUND + 1e-12
        # the estimator goes quiet: over three more reports no command, the grip stays put
        held, reports = len(probe.commands), len(probe.diagnostics)
        assert probe.wait_until(lambda: len(probe.diagnostics) >= reports + 3)
        assert len(probe.commands) == held and probe.diagnostics[-1]['grip_cmd'] == ' '.join(['0.460'] * 4)
        assert probe.enable(False).success
        assert probe.wait_until(lambda: list(probe.commands[-1].effort) == [FLOOR] * 4)
        count = len(probe.commands)
        probe.send(2.0, 5.0, 5.0)
        assert probe.reported('contact_forces_received', str(sent + 2))
        assert len(probe.commands) == count
    assert node.proc.returncode == 0
    assert 'Traceback' not in node.text()


def test_a_gripper_without_comfort_bound_is_refused():
    with NodeProcess('grip_controller.node', {'gripper': 'uma_2f_rigid'}) as node:
        assert node.wait_for_output('comfort bound'), node.text()
        node.proc.wait(10)
    assert node.proc.returncode == 1
    assert 'Traceback' not in node.text()
