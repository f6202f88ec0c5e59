"""The force_estimator node's actuator path over real DDS: a learned model of the 2-finger
gripper that reads servo current and PWM, each sample's three messages paired by stamp."""
import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import JointState

from force_estimator.estimator import WrenchEstimator
from force_estimator.learned import load_model, save_model
from force_estimator.training import Recording, fit
from gripper_driver.sim.simulator import Realism
from gripper_model.description import load_description
from msg_conventions import names
from msg_conventions.pairing import StampPairer
from msg_conventions.ros import contract_qos, ns_to_stamp, stamp_to_ns
from phri_tools.synth import simulate
from test.support.rosutil import NodeProcess, TestNode

TWO = load_description('uma_2f_rigid')
RATE = 50.0


def _recording(seed, profile, seconds):
    run = simulate(TWO, profile, seed, Realism.full(), seconds, RATE)
    return Recording(f'{profile}{seed}', run.joints, run.current, run.pwm, run.wrench, None, run.stamps_ns)


@pytest.fixture(scope='module')
def model_file(tmp_path_factory):
    model = fit([_recording(21, 'cross', 12.0), _recording(22, 'circle', 12.0)], TWO, 'learned', 'linear')
    path = save_model(tmp_path_factory.mktemp('model') / 'learned_2f.npz', model)
    assert load_model(path, TWO).needs_actuators          # current and PWM are among its inputs
    return path


def _joint_state(topic, stamp_ns, values):
    msg = JointState()
    msg.header.stamp = ns_to_stamp(int(stamp_ns))
    if topic == names.JOINT_STATES:
        msg.name, msg.position = list(names.joint_names(2)), [float(v) for v in values.reshape(-1)]
    else:
        msg.name, msg.effort = list(names.actuator_joint_names(2)), [float(v) for v in values]
    return msg


class Probe(TestNode):
    def __init__(self):
        super().__init__('actuator_probe')
        self.wrenches, self.diagnostics = {}, []
        self.publishers = {topic: self.node.create_publisher(JointState, topic, contract_qos())
                           for topic in (names.JOINT_STATES, names.ACTUATOR_CURRENT, names.ACTUATOR_PWM)}
        self.subscription = self.node.create_subscription(
            WrenchStamped, names.INTERACTION_WRENCH, self.on_wrench, contract_qos())
        self.node.create_subscription(DiagnosticArray, names.DIAGNOSTICS, self.diagnostics.append, 10)

    def on_wrench(self, msg):
        self.wrenches[stamp_to_ns(msg.header.stamp)] = (msg.wrench.force.x, msg.wrench.force.z, msg.wrench.torque.z)

    def publish(self, topic, stamp_ns, values):
        self.publishers[topic].publish(_joint_state(topic, stamp_ns, values))

    def estimation_report(self, predicate, timeout=10.0, node=None, required=True):
        def latest():
            for array in reversed(self.diagnostics):
                for status in array.status:
                    values = {kv.key: kv.value for kv in status.values}
                    if 'wrenches_published' in values and predicate(values):
                        return values
            return None
        found = self.wait_until(lambda: latest() is not None, timeout)
        last = [{kv.key: kv.value for kv in s.values} for a in self.diagnostics[-1:] for s in a.status]
        assert found or not required, f'no such estimation report: {last} {node.text() if node else ""}'
        return latest()


def handshake(probe, stamp):
    """Until the node reports a sample it refused (a joint missing), send that sample's three
    parts again, at one stamp: then each of its subscriptions has matched ours. Being
    refused, the sample never reaches the model's stream."""
    incomplete = np.zeros((2, 3))
    for _ in range(10):
        for topic in probe.publishers:
            msg = _joint_state(topic, stamp, incomplete if topic == names.JOINT_STATES else np.zeros(2))
            if topic == names.JOINT_STATES:
                msg.name, msg.position = msg.name[:-1], msg.position[:-1]
            probe.publishers[topic].publish(msg)
        if probe.estimation_report(lambda v: v.get('dropped_missing_joint') == '1', 2.0, required=False):
            return
    raise AssertionError('the node never received all three parts of a sample')


def test_current_and_pwm_paired_with_joint_states_drive_the_two_finger_learned_model(model_file):
    run = _recording(23, 'cross', 4.0)
    offline, valid = WrenchEstimator(load_model(model_file, TWO)).estimate_batch(run.joints, run.current, run.pwm)
    assert valid.all() and np.abs(offline).max() > 1.0       # the person pushes: not a trivial zero
    params = {'gripper': 'uma_2f_rigid', 'method': 'learned', 'model_path': str(model_file),
              'diagnostics_period': 0.2}
    with NodeProcess('force_estimator.node', params) as node, Probe() as probe:
        assert node.wait_for_output('estimating the interaction wrench'), node.text()
        assert probe.wait_matched(*probe.publishers.values(), probe.subscription), node.text()
        handshake(probe, int(run.stamps_ns[0]) - 10 ** 9)
        # the three parts of a sample in a different order each time; its wrench before the next
        orders = [(names.JOINT_STATES, names.ACTUATOR_CURRENT, names.ACTUATOR_PWM),
                  (names.ACTUATOR_PWM, names.JOINT_STATES, names.ACTUATOR_CURRENT),
                  (names.ACTUATOR_CURRENT, names.ACTUATOR_PWM, names.JOINT_STATES)]
        parts = {names.JOINT_STATES: run.joints, names.ACTUATOR_CURRENT: run.current, names.ACTUATOR_PWM: run.pwm}
        for k, stamp in enumerate(run.stamps_ns):
            for topic in orders[k % 3]:
                assert stamp not in probe.wrenches, 'a wrench before all three parts of its sample arrived'
                probe.publish(topic, stamp, parts[topic][k])
            assert probe.wait_until(lambda s=int(stamp): s in probe.wrenches, 5.0), f'no wrench for sample {k}'
        online = np.array([probe.wrenches[int(s)] for s in run.stamps_ns])
        # the node's one-sample path computes what the batch computes, to rounding
        np.testing.assert_allclose(online, offline, rtol=0, atol=1e-9)

        # joint_states without their current and PWM: never estimated. Each is followed on
        # the same topic by a whole sample, whose wrench shows it was handled: the newer
        # whole sample overtakes the lone one, which is given up at once and counted as
        # skipped (as a node behind skips what a newer sample overtakes), not left waiting.
        later = int(run.stamps_ns[-1]) + 10 ** 9 + np.arange(StampPairer(()).max_pending + 12) * int(1e9 / RATE)
        for i, stamp in enumerate(later):   # samples of the run: bit-identical ones would be a frozen sensor
            probe.publish(names.JOINT_STATES, stamp, run.joints[i % len(run.joints)])
            for topic in parts:
                probe.publish(topic, stamp + 1, parts[topic][i % len(run.joints)])
            assert probe.wait_until(lambda s=int(stamp) + 1: s in probe.wrenches, 5.0)
        report = probe.estimation_report(lambda v: v.get('samples_skipped_behind') == str(len(later)), node=node)

        assert report['wrenches_published'] == str(len(run.stamps_ns) + len(later))
        assert report['dropped_missing_joint'] == '1'            # the handshake's, and only it
        assert 'dropped_unpaired' not in report
        assert not any(int(s) in probe.wrenches for s in later)
    assert node.proc.returncode == 0, node.text()
