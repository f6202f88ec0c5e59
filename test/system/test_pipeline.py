"""gripper_pipeline: the three nodes in one process, seen from outside as the three processes
are: the same node names and services, every topic published, one wrench and one twist per
sample with its stamp, the estimate the estimator's core gives, and a clean Ctrl-C that
relaxes the servos. The V8 emulator plays a real recording on a pseudo-terminal."""
import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TwistStamped, WrenchStamped
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool, Trigger

from force_estimator.estimator import WrenchEstimator, make_model
from gripper_model.description import load_description
from msg_conventions import names
from msg_conventions.joints import JointLayout
from msg_conventions.ros import contract_qos, stamp_to_ns
from phri_live.emulators import EnablingDevice, PtyPort, V8Emulator, v8_degrees_from_bag
from test.support import rosutil
from test.support.rosutil import NodeProcess

PIPELINE = 'phri_live.pipeline'
NODES = ('gripper_driver', 'force_estimator', 'compliance_controller')


class Probe(rosutil.TestNode):
    def __init__(self):
        super().__init__()
        qos = contract_qos()
        qos.depth = 1000            # the test reads every message; the nodes publish with the contract's
        self.joint_states, self.wrenches, self.twists, self.estimation = [], [], [], []
        self.node.create_subscription(DiagnosticArray, names.DIAGNOSTICS, lambda a: self.estimation.extend(
            {kv.key: kv.value for kv in s.values} for s in a.status if s.name.endswith('estimation')), 10)
        self.subscriptions = [
            self.node.create_subscription(JointState, names.JOINT_STATES, self.joint_states.append, qos),
            self.node.create_subscription(WrenchStamped, names.INTERACTION_WRENCH, self.wrenches.append, qos),
            self.node.create_subscription(TwistStamped, names.TWIST_CMD, self.twists.append, qos)]

    def call_service(self, srv_type, name, request):
        return self.call(self.node.create_client(srv_type, name), request, timeout=10, come_up=15)


def by_stamp(messages):
    return {stamp_to_ns(m.header.stamp): m for m in messages}


def test_pipeline_is_the_three_nodes_with_every_topic_and_one_twist_per_sample(tmp_path):
    path = tmp_path / 'ttyV8'
    port = PtyPort(path)
    emulator = V8Emulator(port, v8_degrees_from_bag('bags/real/interT1')[500:], rate=100).start()
    try:
        with Probe() as probe, NodeProcess(PIPELINE, {'protocol': 'taislab_v8', 'port': str(path),
                                                      'method': 'analytical', 'diagnostics_period': 0.1}) as pipeline:
            assert probe.wait_matched(*probe.subscriptions), pipeline.text()
            running = lambda: {n for n, ns in probe.node.get_node_names_and_namespaces() if ns == '/gripper'}  # noqa: E731
            assert probe.wait_until(lambda: set(NODES) <= running()), running()
            # a command needs the open port: samples arriving say it is
            assert probe.wait_until(lambda: len(probe.joint_states) >= 10, 20), pipeline.text()
            assert probe.call_service(SetBool, 'gripper_driver/grip', SetBool.Request(data=True)).success
            EnablingDevice(probe.node).press()   # the pipeline's controller needs it held to arm

            def succeeds(srv_type, name, request):
                return probe.wait_until(lambda: probe.call_service(srv_type, name, request).success, 30, period=0.1)
            # ~/tare takes a still grasp, ~/enable a clean input inside the deadbands
            # (docs/safety.md): tare once the recording's grasp is in the fingers, then arm
            assert succeeds(Trigger, 'force_estimator/tare', Trigger.Request()), pipeline.text()
            assert succeeds(SetBool, 'compliance_controller/enable', SetBool.Request(data=True)), pipeline.text()
            tared = len(probe.joint_states)
            assert probe.wait_until(lambda: len(probe.twists) >= tared + 250, 20), pipeline.text()
            assert pipeline.stop() == 0, pipeline.text()
        assert probe.wait_until(lambda: emulator.commands[-1:] == [b'0,0,0,0\n'], 2), \
            f'the servos were not relaxed at Ctrl-C: {emulator.commands[-3:]}'
    finally:
        emulator.stop()
        port.close()

    joint_states, wrenches, twists = by_stamp(probe.joint_states), by_stamp(probe.wrenches), by_stamp(probe.twists)
    # a window after the tare where the probe heard all three topics: there each sample gave
    # exactly one of each, but for those the reader found behind a newer one in one read
    # (under load), which go on to nothing and are counted as the estimator's skipped ones
    window = sorted(joint_states)[tared + 10:-20]
    assert len(window) > 150
    skipped = [s for s in window if s not in wrenches]
    assert len(skipped) <= int(probe.estimation[-1]['samples_skipped_behind']), 'a sample gave no wrench'
    assert all(s in twists for s in window if s in wrenches), 'a wrench gave no twist'
    inside = lambda stamps: [s for s in stamps if window[0] <= s <= window[-1]]  # noqa: E731
    assert len(inside(wrenches)) == len(inside(twists)) == len(window) - len(skipped), 'a sample gave two'
    assert len(probe.twists) == len(twists) and len(probe.wrenches) == len(wrenches)

    # the estimate is the estimator core's for that sample (after the tare, the same offset)
    description = load_description('taislab_4f_compliant')
    core = WrenchEstimator(make_model(description, 'analytical'))
    layout = JointLayout(description.n_fingers, core.joint_roles)
    estimated = [s for s in window if s in wrenches]
    published = np.array([[m.wrench.force.x, m.wrench.force.z, m.wrench.torque.z]
                          for m in (wrenches[s] for s in estimated)])
    expected = np.array([core.estimate_one(layout.positions(m.name, m.position))
                         for m in (joint_states[s] for s in estimated)])
    offset = expected[0] - published[0]
    np.testing.assert_allclose(published, expected - offset, atol=1e-9)


def test_pipeline_follows_the_drivers_lifecycle(tmp_path):
    """Deactivated, the driver hands the estimator nothing (it publishes nothing); after a
    cleanup and a new configure (new publishers) the samples reach the controller again."""
    path = tmp_path / 'ttyV8'
    port = PtyPort(path)
    emulator = V8Emulator(port, v8_degrees_from_bag('bags/real/interT1')[500:], rate=100).start()
    try:
        with Probe() as probe, NodeProcess(PIPELINE, {'protocol': 'taislab_v8', 'port': str(path)}) as pipeline:
            assert probe.wait_matched(*probe.subscriptions), pipeline.text()

            def transition(transition_id):
                request = ChangeState.Request(transition=Transition(id=transition_id))
                assert probe.call_service(ChangeState, 'gripper_driver/change_state', request).success

            statuses = []
            probe.node.create_subscription(DiagnosticArray, names.DIAGNOSTICS,
                                           lambda m: statuses.extend(m.status), 10)

            def controller_received():
                return max([int(kv.value) for s in statuses if s.name.endswith('compliance')
                            for kv in s.values if kv.key == 'wrenches_received'] or [0])
            # the controller is disabled, so silent (docs/safety.md): what reaches it shows
            # in its diagnostics
            assert probe.wait_until(lambda: len(probe.wrenches) >= 20 and controller_received() > 0, 20), \
                pipeline.text()
            transition(Transition.TRANSITION_DEACTIVATE)
            probe.wait_until(lambda: False, 0.3)          # what was in flight arrives
            quiet = len(probe.joint_states), len(probe.wrenches)
            probe.wait_until(lambda: False, 0.5)
            assert (len(probe.joint_states), len(probe.wrenches)) == quiet, 'inactive, yet samples went on'
            for step in (Transition.TRANSITION_CLEANUP, Transition.TRANSITION_CONFIGURE,
                         Transition.TRANSITION_ACTIVATE):
                transition(step)
            count = len(probe.wrenches)
            assert probe.wait_until(lambda: len(probe.wrenches) >= count + 50, 20), pipeline.text()
            received = controller_received()
            assert probe.wait_until(lambda: controller_received() > received, 5)
            assert pipeline.stop() == 0, pipeline.text()
    finally:
        emulator.stop()
        port.close()
    assert 'Traceback' not in pipeline.text(), pipeline.text()


def test_lines_the_reader_finds_together_go_on_to_the_estimator_newest_only(tmp_path):
    """Two lines in one write (a reader behind finds them in one read): both are published,
    only the newer goes on to the estimator, and the older is counted as skipped."""
    import os
    import time

    from phri_live.emulators import v8_line
    path = tmp_path / 'ttyV8'
    port = PtyPort(path)
    every = [v8_line(row) for row in v8_degrees_from_bag('bags/real/interT1')]
    lines = [line for line, before in zip(every[1:], every) if line != before][:400]   # never frozen
    try:
        with Probe() as probe, NodeProcess(PIPELINE, {'protocol': 'taislab_v8', 'port': str(path),
                                                      'method': 'analytical', 'diagnostics_period': 0.1}) as pipeline:
            assert probe.wait_matched(*probe.subscriptions), pipeline.text()
            for line in lines[:200]:                                   # one at a time, until estimating
                os.write(port.master, line)
                if probe.wait_until(lambda: len(probe.wrenches) >= 5, 0.02):
                    break
            assert len(probe.wrenches) >= 5, pipeline.text()
            before = (len(probe.joint_states), len(probe.wrenches))
            time.sleep(0.1)
            pairs = lines[200:]
            for k in range(0, len(pairs), 2):
                os.write(port.master, pairs[k] + pairs[k + 1])
                time.sleep(0.02)
            assert probe.wait_until(lambda: len(probe.joint_states) - before[0] == len(pairs), 10), \
                pipeline.text()
            probe.wait_until(lambda: False, 0.3)                       # the last reports
            stamps = sorted(stamp_to_ns(m.header.stamp) for m in probe.joint_states[before[0]:])
            wrenched = {stamp_to_ns(m.header.stamp) for m in probe.wrenches[before[1]:]}
            skipped = int(probe.estimation[-1]['samples_skipped_behind'])
            assert pipeline.stop() == 0, pipeline.text()
    finally:
        port.close()
    assert wrenched <= set(stamps[1::2])                  # only the newer of a pair goes on
    assert len(wrenched) > len(pairs) // 4                # (a reader late by more merges pairs)
    assert skipped == len(stamps) - len(wrenched)         # each other one counted as skipped
