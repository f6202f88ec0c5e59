"""The gripper_driver as a managed node, driven through the real lifecycle services of a
node in its own process: configure opens the port (or starts the simulator), activate
streams, deactivate relaxes the servos and stops publishing, cleanup closes the port."""
import os
import time

from diagnostic_msgs.msg import DiagnosticArray
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool

from msg_conventions import names
from msg_conventions.ros import contract_qos, stamp_to_ns
from phri_live.emulators import PtyPort, V8Emulator, v8_degrees_from_bag
from test.support import rosutil
from test.support.rosutil import NodeProcess

DRIVER = 'gripper_driver.node'
NODE = 'gripper_driver'


class Manager(rosutil.TestNode):
    """What `ros2 lifecycle set` does, plus a view of the node's topics."""

    def __init__(self):
        super().__init__()
        self.joint_states, self.reports = [], []
        self.subscription = self.node.create_subscription(
            JointState, names.JOINT_STATES, self.joint_states.append, contract_qos())
        self.node.create_subscription(DiagnosticArray, names.DIAGNOSTICS, self.on_diagnostics, 10)
        self.change = self.node.create_client(ChangeState, f'{NODE}/change_state')
        self.get = self.node.create_client(GetState, f'{NODE}/get_state')
        self.grip_client = self.node.create_client(SetBool, f'{NODE}/grip')

    def on_diagnostics(self, msg):
        for status in msg.status:
            if NODE in status.name:
                self.reports.append((status.hardware_id, status.message,
                                     {kv.key: kv.value for kv in status.values}))

    def transition(self, transition_id) -> bool:
        return self.call(self.change, ChangeState.Request(transition=Transition(id=transition_id))).success

    def state(self) -> str:
        return self.call(self.get, GetState.Request(), attempts=3).current_state.label

    def grip(self, close):
        return self.call(self.grip_client, SetBool.Request(data=close))

    def next_report(self, predicate=lambda values: True, timeout=10.0):
        """The first /diagnostics report from now on whose values satisfy `predicate`."""
        seen = len(self.reports)
        found = []

        def arrived():
            found[:] = [r for r in self.reports[seen:] if predicate(r[2])]
            return bool(found)
        assert self.wait_until(arrived, timeout), self.reports[-1:]
        return found[0]


def open_by(pid: int, device: str) -> bool:
    """Whether process `pid` holds `device` open."""
    fd_dir = f'/proc/{pid}/fd'
    for fd in os.listdir(fd_dir):
        try:
            if os.readlink(os.path.join(fd_dir, fd)) == device:
                return True
        except OSError:
            pass
    return False


def test_sim_driver_streams_only_while_active_and_comes_back_after_cleanup():
    with Manager() as manager, NodeProcess(DRIVER, {'autostart': False}) as driver:
        assert manager.state() == 'unconfigured', driver.text()
        hardware_id, _, values = manager.next_report()
        assert hardware_id == 'sim' and values['lifecycle_state'] == 'unconfigured'

        assert manager.transition(Transition.TRANSITION_CONFIGURE), driver.text()
        assert manager.state() == 'inactive'
        assert manager.wait_matched(manager.subscription), 'configure made no joint_states publisher'
        # the simulator runs (its clock advances between two reports) and nothing is published
        first = float(manager.next_report(lambda v: 'sim_time' in v)[2]['sim_time'])
        assert float(manager.next_report(lambda v: 'sim_time' in v)[2]['sim_time']) > first
        assert not manager.joint_states
        assert not manager.grip(True).success                   # ~/grip needs the node active

        assert manager.transition(Transition.TRANSITION_ACTIVATE)
        assert manager.wait_until(lambda: len(manager.joint_states) >= 20, 10), driver.text()
        assert manager.grip(True).success

        assert manager.transition(Transition.TRANSITION_DEACTIVATE)
        deactivated_ns = time.time_ns()
        _, message, values = manager.next_report(lambda v: v['lifecycle_state'] == 'inactive')
        assert values['sim_grasp_closed'] == 'False', 'deactivate did not relax the servos'
        assert 'not publishing' in message
        count = len(manager.joint_states)
        manager.next_report()                                    # a second later, still nothing
        assert len(manager.joint_states) == count
        assert max(stamp_to_ns(m.header.stamp) for m in manager.joint_states) < deactivated_ns

        assert manager.transition(Transition.TRANSITION_CLEANUP)
        assert manager.state() == 'unconfigured'
        assert manager.wait_until(lambda: manager.subscription.get_publisher_count() == 0, 10)
        manager.next_report(lambda v: v['lifecycle_state'] == 'unconfigured' and 'sim_time' not in v)

        # configure and activate again: the same node streams again
        assert manager.transition(Transition.TRANSITION_CONFIGURE)
        assert manager.transition(Transition.TRANSITION_ACTIVATE)
        assert manager.wait_until(lambda: len(manager.joint_states) >= count + 20, 10), driver.text()
        assert manager.transition(Transition.TRANSITION_ACTIVE_SHUTDOWN)
        assert manager.state() == 'finalized'
        assert driver.stop() == 0, driver.text()
    assert 'Traceback' not in driver.text(), driver.text()


def test_serial_driver_opens_relaxes_and_closes_the_port_on_transitions(tmp_path):
    path = tmp_path / 'ttyV8'
    port = PtyPort(path)
    device = os.ttyname(port._slave)
    emulator = V8Emulator(port, v8_degrees_from_bag('bags/real/interT1')[700:], rate=100).start()
    try:
        with Manager() as manager, NodeProcess(DRIVER, {'autostart': False, 'port': str(path)}) as driver:
            assert manager.state() == 'unconfigured', driver.text()
            hardware_id, _, _ = manager.next_report()
            assert hardware_id == str(path)
            assert not open_by(driver.proc.pid, device)

            assert manager.transition(Transition.TRANSITION_CONFIGURE), driver.text()
            manager.next_report(lambda v: v.get('link_state') == 'connected')
            assert open_by(driver.proc.pid, device)
            assert not manager.joint_states

            assert manager.transition(Transition.TRANSITION_ACTIVATE)
            assert manager.wait_until(lambda: len(manager.joint_states) >= 20, 10), driver.text()
            assert manager.grip(True).success
            assert manager.wait_until(lambda: b'248,248,248,248\n' in emulator.commands, 5)

            assert manager.transition(Transition.TRANSITION_DEACTIVATE)
            deactivated_ns = time.time_ns()
            assert manager.wait_until(lambda: emulator.commands[-1:] == [b'0,0,0,0\n'], 5), \
                'deactivate did not relax the servos'
            count = len(manager.joint_states)
            _, _, values = manager.next_report(lambda v: v['lifecycle_state'] == 'inactive')
            samples = int(values['samples_decoded'])
            _, _, values = manager.next_report()
            assert int(values['samples_decoded']) > samples      # the port is still read...
            assert len(manager.joint_states) == count             # ...and nothing published
            assert max(stamp_to_ns(m.header.stamp) for m in manager.joint_states) < deactivated_ns
            assert open_by(driver.proc.pid, device)

            assert manager.transition(Transition.TRANSITION_CLEANUP)
            assert not open_by(driver.proc.pid, device), 'cleanup left the port open'
            assert driver.stop() == 0, driver.text()
        assert 'Traceback' not in driver.text(), driver.text()
    finally:
        emulator.stop()
        port.close()


def test_a_failed_configure_keeps_the_node_unconfigured_and_says_why():
    with Manager() as manager, NodeProcess(DRIVER, {'autostart': False, 'backend': 'teleport'}) as driver:
        assert not manager.transition(Transition.TRANSITION_CONFIGURE)
        assert manager.state() == 'unconfigured'
        hardware_id, message, _ = manager.next_report()
        assert "unknown backend 'teleport'" in message
        assert driver.stop() == 0, driver.text()
    assert driver.text().count("unknown backend 'teleport'") == 1, driver.text()
    assert 'Traceback' not in driver.text(), driver.text()
