"""The compliance_controller node under use_sim_time: stamps judged by the ROS clock (/clock),
time steps and staleness by the monotonic one. A module of its own: no other controller
may be on the domain (it would be a second twist publisher)."""
import time

from rosgraph_msgs.msg import Clock

from compliance_controller.safety import ENABLE_MIN_ACCEPTED
from msg_conventions.ros import ns_to_stamp
from test.controller.test_controller_node import PERIOD, Probe, vector, wrench
from test.support.rosutil import NodeProcess, TestNode


def test_sim_time_judges_stamps_by_the_ros_clock_and_times_by_receipt():
    with NodeProcess('compliance_controller.node', {'use_sim_time': True}) as proc:
        assert proc.wait_for_output('compliance controller ready'), proc.text()
        with TestNode('sim_probe') as tn:
            clock = tn.node.create_publisher(Clock, '/clock', 10)
            probe = Probe(tn, proc)
            probe.device.press()                                   # held in real time throughout
            assert tn.wait_matched(clock)
            sim_ns = 1_000 * 10**9                                 # a bag's time, far from now

            def play(n, **components):
                nonlocal sim_ns
                stamps = []
                for _ in range(n):
                    sim_ns += int(4 * PERIOD * 1e9)                 # played at 4x
                    clock.publish(Clock(clock=ns_to_stamp(sim_ns)))
                    probe.publisher.publish(wrench(sim_ns, **components))
                    stamps.append(sim_ns)
                    time.sleep(PERIOD)
                return stamps
            for _ in range(50):
                play(ENABLE_MIN_ACCEPTED)
                response = probe.enable(True)
                if response.success:
                    break
            assert response.success, response.message
            replies = probe.replies(play(40, fx=10.0))
            assert vector(replies[-1])[0] > 0.0                     # accepted: stamps fresh by /clock
            start = probe.count()                                   # the player pauses: /clock too
            probe.wait_zero(start)                                  # the monotonic staleness stops it
            assert tn.wait_until(lambda: probe.latest_report()['stop_reason'] == 'input_timeout')
            for _ in range(50):
                play(ENABLE_MIN_ACCEPTED)
                if probe.enable(True).success:
                    break
            probe.replies(play(20, fx=10.0))
            start = probe.count()
            sim_ns -= 10**9                                         # the bag loops back
            play(3, fx=10.0)
            probe.wait_zero(start)
            # Reported at once on the change of state (the periodic report runs on /clock).
            assert tn.wait_until(lambda: probe.latest_report()['state'] == 'latched')
            assert probe.latest_report()['stop_reason'] in ('clock_jump', 'stamp_not_advancing')
        assert proc.stop() == 0


