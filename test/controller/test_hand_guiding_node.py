"""Hand guiding through the live node: the enabling device, the protective stop, Servo's
status and the arm's pose arrive over real topics from another process."""
import math
import threading
import time

import pytest
from geometry_msgs.msg import PoseStamped
from std_msgs.msg import Bool, Int8

from msg_conventions import names
from msg_conventions.ros import contract_qos, ns_to_stamp
from test.controller.test_controller_node import ERROR, PARAMS, Probe, check_stop_ramp, vector
from test.support.rosutil import NodeProcess, TestNode

WARN = b'\x01'


@pytest.fixture(scope='module')
def controller():
    with NodeProcess('compliance_controller.node', {'diagnostics_period': 0.2}) as proc:
        assert proc.wait_for_output('compliance controller ready'), proc.text()
        with TestNode('guiding_probe') as tn:
            probe = Probe(tn, proc)
            probe.stop = tn.node.create_publisher(Bool, names.PROTECTIVE_STOP, contract_qos())
            probe.status = tn.node.create_publisher(Int8, names.SERVO_STATUS, contract_qos())
            probe.pose = tn.node.create_publisher(PoseStamped, names.ARM_POSE, contract_qos())
            assert tn.wait_matched(probe.stop, probe.status, probe.pose)
            yield probe
        assert proc.stop() == 0, proc.text()


@pytest.fixture
def probe(controller):
    controller.arm()
    yield controller
    controller.enable(False)
    controller.device.press()


def test_enable_is_refused_while_the_device_is_released(controller):
    controller.device.release()
    controller.stream(20)
    refused = controller.enable(True)
    assert not refused.success and 'the enabling device is not held' in refused.message
    controller.arm()
    controller.enable(False)


def test_a_release_ramps_to_a_pause_and_a_press_follows_again(probe):
    probe.replies(probe.stream(40, fx=40.0))
    start = probe.count()
    probe.device.release()
    ramp = probe.wait_zero(start)
    check_stop_ramp(ramp)
    probe.stream(30, fx=40.0)                                    # released: nothing follows
    assert len(probe.since(start)) == len(ramp)
    values = probe.report(lambda v: v['state'] == 'paused')
    assert values['stop_reason'] == 'device_released' and values['_level'] == WARN
    assert values['enabling_device'] == 'not held' and int(values['pauses_device_released']) >= 1
    probe.device.press()
    replies = probe.replies(probe.stream(40, fx=40.0))           # held again: one twist per wrench
    speeds = [vector(m)[0] for m in replies]
    assert speeds[0] < 0.02 and speeds[-1] > 0.07                # from rest up to the push's 0.08 m/s


def test_the_protective_stop_zeroes_at_once_and_latches_until_released_and_enabled(probe):
    probe.replies(probe.stream(40, fx=40.0))
    start = probe.count()
    probe.stop.publish(Bool(data=True))
    assert len(probe.wait_zero(start)) == 1                      # no ramp: zero at once
    values = probe.report(lambda v: v['state'] == 'latched')
    assert values['stop_reason'] == 'protective_stop' and values['_level'] == ERROR
    probe.stream(10)
    refused = probe.enable(True)
    assert not refused.success and 'protective stop is engaged' in refused.message
    probe.stop.publish(Bool(data=False))
    probe.report(lambda v: v['protective_stop'] == 'released')
    assert probe.report()['state'] == 'latched'
    probe.arm()


def test_a_servo_halt_zeroes_at_once_named_and_an_unknown_code_is_counted(probe):
    before = int(probe.latest_report()['rejected_servo_status_out_of_range'])
    probe.status.publish(Int8(data=9))
    values = probe.report(lambda v: int(v['rejected_servo_status_out_of_range']) == before + 1)
    assert values['servo_status'] == '0 no warning' and int(values['stops_servo_halt']) == 0   # not taken
    probe.arm()                                                  # (the input may have gone quiet meanwhile)
    probe.replies(probe.stream(40, fx=40.0))
    start = probe.count()
    probe.status.publish(Int8(data=5))
    assert len(probe.wait_zero(start)) == 1
    values = probe.report(lambda v: v['state'] == 'latched')
    assert values['stop_reason'] == 'servo_halt' and values['servo_status'] == '5 halt for collision'
    probe.status.publish(Int8(data=0))
    probe.report(lambda v: v['servo_status'] == '0 no warning')
    probe.arm()


def test_a_decelerate_code_keeps_the_command_from_rising(probe):
    slow, fast = 0.02 / PARAMS.gain[0], 0.08 / PARAMS.gain[0]     # [N]: 0.02 and 0.08 m/s
    probe.replies(probe.stream(40, fx=slow))
    probe.status.publish(Int8(data=1))
    settled = probe.replies(probe.stream(20, fx=slow))             # the status has arrived by now
    held = vector(settled[-1])[0]
    assert held > 0.0
    stamps = probe.stream(40, fx=fast)
    assert max(vector(m)[0] for m in probe.replies(stamps)) <= held + 1e-12    # pushed harder: no faster
    assert probe.latest_report()['servo_status'].startswith('1 decelerate')
    probe.status.publish(Int8(data=0))
    assert vector(probe.replies(probe.stream(60, fx=fast))[-1])[0] > held


def test_a_second_device_publisher_stops_and_is_an_error(probe):
    with TestNode('second_device') as other:
        probe.arm()                                              # (its start may outlast max_input_age)
        probe.replies(probe.stream(40, fx=8.0))
        start = probe.count()
        done = threading.Event()

        def estimator():                                         # goes on until the stop is seen
            while not done.is_set():
                probe.stream(1, fx=8.0)
        streaming = threading.Thread(target=estimator)
        streaming.start()
        try:
            intruder = other.node.create_publisher(Bool, names.ENABLING_DEVICE, contract_qos())
            intruder.publish(Bool(data=True))
            probe.wait_zero(start, timeout=15.0)
            values = probe.report(lambda v: v['state'] == 'latched' and v['_level'] == ERROR)
            assert values['stop_reason'] == 'multiple_device_publishers' and values['device_publishers'] == '2'
        finally:
            done.set()
            streaming.join()
    probe.report(lambda v: v['device_publishers'] == '1')


@pytest.mark.parametrize('position, frame, cause', [
    ((math.nan, 0.0, 0.0), 'panda_link0', 'invalid_arm_pose'),
    ((0.3, 0.0, 0.5), 'world', 'arm_pose_wrong_frame'),
])
def test_a_bad_arm_pose_is_rejected_and_counted(controller, position, frame, cause):
    before = int(controller.latest_report()[f'rejected_{cause}'])
    msg = PoseStamped()
    msg.header.stamp, msg.header.frame_id = ns_to_stamp(time.time_ns()), frame
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = position
    msg.pose.orientation.w = 1.0
    controller.pose.publish(msg)
    controller.report(lambda v: int(v[f'rejected_{cause}']) == before + 1)
    assert f'{cause}:' in controller.proc.text()
