"""What the estimator does for the controller's safety: nothing is estimated from a frozen
grasp, and ~/tare cannot move the zero under a push, in motion or with the hand open. The
core offline, then the node over real topics and services."""
import numpy as np
import pytest
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from force_estimator.estimator import TARE_MAX_OFFSET, EstimatorError, WrenchEstimator, make_model
from gripper_model.description import load_description
from msg_conventions import names
from msg_conventions.frozen import FROZEN_AFTER
from msg_conventions.ros import ns_to_stamp
from phri_live.replay import Replayer
from test.estimator.test_force_estimator_node import GRASP, READY
from test.support.rosutil import NodeProcess

FOUR = load_description('taislab_4f_compliant')
GRASP_JOINTS = np.array(GRASP).reshape(4, 3)
OPEN = np.zeros((4, 3))


def estimator(window=10):
    return WrenchEstimator(make_model(FOUR, 'analytical'), window, contact_threshold=FOUR.contact_threshold)


def test_tare_is_refused_with_the_hand_open_in_motion_under_a_push_and_before_the_window_fills():
    est = estimator()
    est.estimate_one(GRASP_JOINTS)
    with pytest.raises(EstimatorError, match='1 of the 10 samples'):
        est.tare(est.grasping(GRASP_JOINTS))
    for _ in range(10):
        est.estimate_one(OPEN)
    with pytest.raises(EstimatorError, match='the hand is open'):
        est.tare(est.grasping(OPEN))
    rng = np.random.default_rng(0)
    for _ in range(10):   # a grasp that moves: the proximal angle wanders by 0.05 rad
        est.estimate_one(GRASP_JOINTS + np.array([0.0, 1.0, 0.0]) * rng.uniform(-0.05, 0.05, (4, 1)))
    with pytest.raises(EstimatorError, match='not still'):
        est.tare(True)
    pushed = estimator()   # a still grasp under a push: an offset beyond the bound
    pushed.offset = np.zeros(3)
    pushed.stream = type('Pushed', (), {'step': staticmethod(lambda *a: np.array([40.0, 0.0, 0.0]))})()
    for _ in range(10):
        pushed.estimate_one(GRASP_JOINTS)
    with pytest.raises(EstimatorError, match='exceeds 10 N'):
        pushed.tare(True)
    assert np.all(pushed.offset == 0.0)                  # refused: the zero did not move


def test_tare_of_a_still_grasp_within_the_bound_is_taken():
    est = estimator()
    for _ in range(10):
        raw = est.estimate_one(GRASP_JOINTS)
    assert np.all(np.abs(raw) <= TARE_MAX_OFFSET)         # this grasp reads (-3.7, 5.3, -0.11)
    offset = est.tare(est.grasping(GRASP_JOINTS))
    np.testing.assert_allclose(est.estimate_one(GRASP_JOINTS), 0.0, atol=1e-12)
    np.testing.assert_allclose(offset, raw)


def _sample(stamp_ns, joints):
    msg = JointState()
    msg.header.stamp = ns_to_stamp(stamp_ns)
    msg.name = list(names.joint_names(4))
    msg.position = [float(p) for p in np.asarray(joints).reshape(-1)]
    return msg


@pytest.fixture
def node():
    with NodeProcess('force_estimator.node', {'gripper': 'taislab_4f_compliant'}) as proc:
        assert proc.wait_for_output(READY), proc.text()
        yield proc
        assert proc.stop() == 0, proc.text()


def test_a_frozen_grasp_gives_no_wrench_an_open_hand_still_reads_zero(node):
    period = 10_000_000
    held_for = int((FROZEN_AFTER + 0.5) / 0.01)           # one second of bit-identical samples
    grasp = [(i, _sample(10**12 + i * period, GRASP_JOINTS)) for i in range(held_for)]
    open_hand = [(i, _sample(2 * 10**12 + i * period, OPEN)) for i in range(held_for)]
    answered = int(FROZEN_AFTER / 0.01) + 1               # the grasp until frozen, then the open hand
    with Replayer() as replayer:
        assert replayer.wait_for_estimator()
        result = replayer.replay(grasp + open_hand, speed=1.0,
                                 expected=lambda i: i < answered or i >= held_for)
    published = sorted(result.wrenches)
    frozen_from = 10**12 + int(FROZEN_AFTER * 1e9)
    grasped = [s for s in published if s < 2 * 10**12]
    assert grasped and max(grasped) <= frozen_from        # nothing after the threshold
    # the grasp was estimated while it could still be a live one (the first 0.4 s: all)
    assert {(s - 10**12) // period for s in grasped} >= set(range(40))
    opened = [s for s in published if s >= 2 * 10**12]
    assert len(opened) == held_for                        # an open hand: zeros, all published
    assert 'frozen_joints' in node.text()


def test_the_tare_service_refuses_with_the_reason(node):
    with Replayer() as replayer:
        client = replayer.node.create_client(Trigger, 'force_estimator/tare')
        assert client.wait_for_service(timeout_sec=10)

        def call():
            future = client.call_async(Trigger.Request())
            while not future.done():
                replayer.executor.spin_once(timeout_sec=0.1)
            return future.result()
        assert replayer.wait_for_estimator()
        # the node's tare window is its tare_window parameter (10 by default): 3 are not enough
        replayer.replay([(i, _sample(5 * 10**8 + i, GRASP_JOINTS)) for i in range(3)], speed=0.0)
        refused = call()
        assert not refused.success and '3 of the 10 samples of the tare window' in refused.message
        replayer.replay([(i, _sample(10**9 + i, OPEN)) for i in range(10)], speed=0.0)
        refused = call()
        assert not refused.success and 'the hand is open' in refused.message
        replayer.replay([(i, _sample(2 * 10**9 + i, GRASP_JOINTS)) for i in range(10)], speed=0.0)
        assert call().success
