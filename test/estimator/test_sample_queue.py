"""A consumer on the control path that fell behind works on the newest sample, not through a
backlog of stale ones, and counts what it skipped: the estimator, stopped (SIGSTOP: a
starved core, a long pause) while the samples of 80 ms at 500 Hz are published to it, then
let go on (SIGCONT)."""
import signal

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState

from msg_conventions import names
from msg_conventions.ros import contract_qos, ns_to_stamp, stamp_to_ns
from test.support.rosutil import NodeProcess, TestNode

GRASP = [0.45, 1.15, 0.80, 0.47, 1.28, 0.69, 0.53, 1.09, 1.26, 0.48, 1.04, 1.25]
HELD_UP = 40      # samples published while the estimator cannot run: 80 ms at 500 Hz


def sample(k: int) -> JointState:
    msg = JointState(name=list(names.joint_names(4)), position=[q + 1e-4 * k for q in GRASP])
    msg.header.stamp = ns_to_stamp(1_000_000_000 + 2_000_000 * k)
    return msg


def test_an_estimator_held_up_estimates_the_newest_sample_and_counts_the_ones_it_skipped():
    assert HELD_UP < names.SAMPLE_QUEUE_DEPTH        # every held-up sample reaches its queue
    with TestNode() as tn, NodeProcess('force_estimator.node', {'method': 'analytical',
                                                                'diagnostics_period': 0.2}) as estimator:
        stamps, reports = [], []
        # The publisher's own history holds the burst too (the contract's 10 would not), so
        # that what is tested is the estimator's queue.
        history = QoSProfile(depth=names.SAMPLE_QUEUE_DEPTH, reliability=contract_qos().reliability)
        publisher = tn.node.create_publisher(JointState, names.JOINT_STATES, history)
        wrenches = tn.node.create_subscription(
            WrenchStamped, names.INTERACTION_WRENCH, lambda m: stamps.append(stamp_to_ns(m.header.stamp)),
            QoSProfile(depth=1000, reliability=contract_qos().reliability))
        tn.node.create_subscription(DiagnosticArray, names.DIAGNOSTICS, lambda a: reports.extend(
            {kv.key: kv.value for kv in s.values} for s in a.status if s.name.endswith('estimation')), 10)
        assert tn.wait_matched(publisher, wrenches), estimator.text()
        publisher.publish(sample(0))
        assert tn.wait_until(lambda: stamps, 10), estimator.text()     # estimating
        estimator.proc.send_signal(signal.SIGSTOP)
        try:
            for k in range(1, HELD_UP + 1):
                publisher.publish(sample(k))
        finally:
            estimator.proc.send_signal(signal.SIGCONT)
        newest = stamp_to_ns(sample(HELD_UP).header.stamp)
        assert tn.wait_until(lambda: newest in stamps, 10), f'the newest sample gave no wrench: {stamps}'

        def accounted():       # each held-up sample estimated or counted as skipped
            return next((r for r in reversed(reports) if int(r['samples_skipped_behind']) + len(stamps) - 1
                         == HELD_UP), None)
        assert tn.wait_until(lambda: accounted() is not None, 10), (reports[-1:], len(stamps))
        report = accounted()
        assert stamps == sorted(stamps)                                 # never an older one after a newer
        # Worked through in order, all 40 would be estimated, the newest last; it may take
        # a few before the rest of the burst reaches the queue, but it skips most of them.
        assert int(report['samples_skipped_behind']) > HELD_UP // 2, (report, len(stamps))
        assert estimator.stop() == 0, estimator.text()
