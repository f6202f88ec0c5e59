"""The force_estimator node in its own process, over real DDS topics and services."""
import math

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.srv import DescribeParameters
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from force_estimator.analytical import AnalyticalModel
from force_estimator.contact_forces import ContactForces
from force_estimator.filters import output_filters
from gripper_model.description import load_description
from msg_conventions import names
from msg_conventions.contact import contact_arrays
from msg_conventions.ros import ns_to_stamp, stamp_to_ns
from phri_live.replay import Replayer, joint_state_messages
from phri_tools.offline import estimate_bag
from test.support.paths import REAL_BAGS
from test.support.rosutil import NodeProcess

NODE = 'force_estimator.node'
FOUR = load_description('taislab_4f_compliant')
READY = 'estimating the interaction wrench'


@pytest.fixture
def estimator():
    with NodeProcess(NODE, {'gripper': 'taislab_4f_compliant'}) as proc:
        assert proc.wait_for_output(READY), proc.text()
        yield proc
        assert proc.stop() == 0, proc.text()      # Ctrl-C is a clean, successful end


def test_replayed_recording_gives_what_phri_estimate_gives(estimator):
    bag = REAL_BAGS / 'complT1'
    offline = estimate_bag(bag, load_description('taislab_4f_compliant'))
    with Replayer() as replayer:
        assert replayer.wait_for_estimator()
        result = replayer.replay(joint_state_messages(bag), speed=0.0)
    assert sorted(result.wrenches) == sorted(offline.bag.stamps_ns.tolist())   # one per sample, its stamp
    online = np.array([result.wrenches[s][:3] for s in offline.bag.stamps_ns])
    np.testing.assert_allclose(online, offline.wrench, rtol=1e-12, atol=1e-12)
    assert {w[3] for w in result.wrenches.values()} == {names.DEFAULT_FRAME}


def test_the_kalman_filter_over_topics_gives_what_phri_estimate_gives_and_filters_the_contact_forces():
    """filter:=kalman: the replayed recording's interaction_wrench is the offline estimate with
    the same filter, and contact_forces the offline contact forces through theirs."""
    bag = REAL_BAGS / 'interY1'
    offline = estimate_bag(bag, FOUR, output_filter='kalman')
    contact_filter = output_filters(FOUR.name, 4, 'kalman')[1]
    contacts = np.hstack(ContactForces(AnalyticalModel(FOUR), output_filter=contact_filter).batch(
        offline.bag.joints, offline.bag.stamps_ns))
    unfiltered = np.hstack(ContactForces(AnalyticalModel(FOUR)).batch(offline.bag.joints))
    received = {}
    with NodeProcess(NODE, {'gripper': FOUR.name, 'filter': 'kalman'}) as proc:
        assert proc.wait_for_output(READY), proc.text()
        assert 'filter kalman' in proc.text()
        with Replayer() as replayer:
            replayer.node.create_subscription(
                JointState, names.CONTACT_FORCES,
                lambda m: received.__setitem__(stamp_to_ns(m.header.stamp), contact_arrays(m.name, m.effort, 4)),
                10)
            assert replayer.wait_for_estimator()
            result = replayer.replay(joint_state_messages(bag), speed=0.0)
            while len(received) < len(result.wrenches):
                replayer.spin_for(0.05)
        assert proc.stop() == 0, proc.text()
    stamps = offline.bag.stamps_ns
    assert sorted(result.wrenches) == sorted(stamps.tolist())
    online = np.array([result.wrenches[s][:3] for s in stamps])
    np.testing.assert_allclose(online, offline.wrench, rtol=1e-12, atol=1e-12)
    online_contacts = np.array([np.concatenate(received[s]) for s in stamps])
    np.testing.assert_allclose(online_contacts, contacts, rtol=1e-12, atol=1e-12)
    assert np.abs(online_contacts - unfiltered).max() > 0.01       # filtered, not the raw forces


def _sample(stamp_ns, positions, joint_names=names.joint_names(4)):
    msg = JointState()
    msg.header.stamp = ns_to_stamp(stamp_ns)
    msg.name = list(joint_names)
    msg.position = [float(p) for p in positions]
    return msg


GRASP = [0.45, 1.15, 0.80, 0.47, 1.28, 0.69, 0.53, 1.09, 1.26, 0.48, 1.04, 1.25]


def test_bad_samples_are_dropped_counted_and_logged_once():
    diagnostics = []
    with NodeProcess(NODE, {'gripper': 'taislab_4f_compliant', 'diagnostics_period': 0.05}) as estimator, \
            Replayer() as replayer:
        assert estimator.wait_for_output(READY), estimator.text()
        replayer.node.create_subscription(DiagnosticArray, names.DIAGNOSTICS, diagnostics.append, 10)
        assert replayer.wait_for_estimator()

        def report(received: int) -> dict | None:
            for array in diagnostics:
                for status in array.status:
                    values = {kv.key: kv.value for kv in status.values}
                    if values.get('samples_received') == str(received):
                        return values
            return None

        def send(sent: int, data) -> dict:
            """One message, then its report: the estimator judged it before the next comes
            (one right behind it would be skipped: the estimator works on the newest)."""
            replayer.publisher.publish(data)
            for _ in range(100):
                replayer.spin_for(0.02)
                if report(sent):
                    return report(sent)
            raise AssertionError(f'no report of {sent} samples received:\n{estimator.text()}')
        nan = list(GRASP)
        nan[4] = math.nan
        inf = list(GRASP)
        inf[0] = math.inf
        huge, wrapped = list(GRASP), list(GRASP)
        huge[7], wrapped[2] = 1e308, -2147.48      # a corrupt value, an INT32 of µrad: finite, impossible
        stream = [_sample(1, GRASP), _sample(2, nan), _sample(3, inf),
                  _sample(4, GRASP[:-1], names.joint_names(4)[:-1]), _sample(5, GRASP),
                  _sample(6, huge), _sample(7, wrapped), _sample(8, GRASP),
                  serialize_message(_sample(9, GRASP))[:40],      # bytes that are no JointState
                  _sample(10, GRASP)]
        for sent, data in enumerate(stream, 1):
            values = send(sent, data)
        replayer.spin_for(0.1)
        assert sorted(replayer.wrenches) == [1, 5, 8, 10]
        assert values['dropped_undecodable'] == '1'
        assert values['dropped_non_finite'] == '2'
        assert values['dropped_missing_joint'] == '1'
        assert values['dropped_out_of_range'] == '2'
        assert values['wrenches_published'] == '4' and values['samples_skipped_behind'] == '0'
        assert estimator.stop() == 0, estimator.text()
    assert estimator.text().count('dropping samples (undecodable)') == 1
    assert estimator.text().count('dropping samples (non_finite)') == 1
    assert estimator.text().count('dropping samples (missing_joint)') == 1
    assert estimator.text().count('dropping samples (out_of_range)') == 1


def test_tare_takes_the_present_grasp_as_zero(estimator):
    with Replayer() as replayer:
        client = replayer.node.create_client(Trigger, 'force_estimator/tare')
        assert client.wait_for_service(timeout_sec=10)

        def call():
            future = client.call_async(Trigger.Request())
            while not future.done():
                replayer.executor.spin_once(timeout_sec=0.1)
            return future.result()
        assert call().success is False                    # nothing estimated yet
        assert replayer.wait_for_estimator()
        held = [(i, _sample(10 + i, GRASP)) for i in range(10)]
        before = replayer.replay(held, speed=0.0)
        assert max(abs(before.wrenches[10][0]), abs(before.wrenches[10][1])) > 0.5
        response = call()
        assert response.success and 'tared' in response.message
        after = replayer.replay([(0, _sample(100, GRASP))], speed=0.0)
    # Ten identical samples: their mean is the sample's own wrench, so it now reads zero.
    np.testing.assert_allclose(after.wrenches[100][:3], 0.0, atol=1e-12)


def test_parameters_are_declared_with_descriptions(estimator):
    with Replayer() as replayer:
        client = replayer.node.create_client(DescribeParameters, 'force_estimator/describe_parameters')
        assert client.wait_for_service(timeout_sec=10)
        wanted = ['gripper', 'method', 'model_path', 'frame_id', 'tare_window', 'filter', 'filter_window']
        future = client.call_async(DescribeParameters.Request(names=wanted))
        while not future.done():
            replayer.executor.spin_once(timeout_sec=0.1)
        descriptors = future.result().descriptors
    assert [d.name for d in descriptors] == wanted
    assert all(d.description for d in descriptors)


@pytest.mark.parametrize('params, message', [
    ({'method': 'learned'}, "method 'learned' needs model_path"),
    ({'method': 'hybrid', 'model_path': '/nonexistent/model.npz'}, 'no such model file'),
    ({'method': 'telepathy'}, "unknown method 'telepathy'"),
    ({'gripper': 'no_such_gripper'}, "unknown gripper 'no_such_gripper'"),
    ({'gripper': 'uma_2f_rigid'}, 'the analytical model needs one'),
    ({'filter': 'median'}, "unknown filter 'median'"),
    ({'filter': 'kalman', 'gripper': 'uma_2f_rigid'}, "no Kalman noises fitted for gripper 'uma_2f_rigid'"),
])
def test_a_configuration_it_cannot_run_is_a_clear_startup_error(params, message):
    proc = NodeProcess(NODE, params)
    proc.proc.wait(timeout=30)
    assert proc.stop() == 1
    assert 'cannot start' in proc.text() and message in proc.text()
    assert 'Traceback' not in proc.text()
