"""The compliance_controller node in its own process, through real topics and services."""
import math
import threading
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TwistStamped, WrenchStamped
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from std_srvs.srv import SetBool

from compliance_controller.law import ComplianceParams
from compliance_controller.node import twist_vector
from compliance_controller.safety import SafetyLimits
from msg_conventions import names
from msg_conventions.ros import contract_qos, ns_to_stamp, stamp_to_ns, wrench_msg
from test.support.rosutil import NodeProcess, TestNode

NODE = 'compliance_controller'
PARAMS = ComplianceParams()   # the node runs on the defaults
LIMITS = SafetyLimits()
PERIOD = 0.01                 # the estimator's 100 Hz


class Probe:
    """Publishes wrenches, records twists, calls ~/enable and set_parameters."""

    def __init__(self, test_node: TestNode):
        self.tn = test_node
        node = test_node.node
        self.publisher = node.create_publisher(WrenchStamped, names.INTERACTION_WRENCH, contract_qos())
        self.twists: list[tuple[float, TwistStamped]] = []   # (receipt monotonic time, msg)
        self.diagnostics: list[DiagnosticArray] = []
        self.lock = threading.Lock()
        self.twist_subscription = node.create_subscription(TwistStamped, names.TWIST_CMD, self._on_twist,
                                                           contract_qos())
        node.create_subscription(DiagnosticArray, names.DIAGNOSTICS, self.diagnostics.append, 10)
        self.enable_client = node.create_client(SetBool, f'{NODE}/enable')
        self.param_client = node.create_client(SetParameters, f'{NODE}/set_parameters')
        self.stamp_ns = time.time_ns()
        self.sent_at: dict[int, int] = {}   # stamp -> wall time [ns] just before publishing

    def _on_twist(self, msg):
        with self.lock:
            self.twists.append((time.monotonic(), msg))

    def call(self, client, request, timeout=10.0):
        assert client.wait_for_service(timeout_sec=timeout), f'{client.srv_name} not available'
        future = client.call_async(request)
        assert self.tn.wait_until(future.done, timeout)
        return future.result()

    def enable(self, on: bool):
        assert self.call(self.enable_client, SetBool.Request(data=on)).success

    def set_parameter(self, name: str, value: float):
        value_msg = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
        request = SetParameters.Request(parameters=[Parameter(name=name, value=value_msg)])
        return self.call(self.param_client, request).results[0]

    def stream(self, wrench, n: int) -> list[int]:
        """N wrenches at about 100 Hz, stamped at 10 ms steps -> their stamps [ns]."""
        stamps = []
        for _ in range(n):
            self.stamp_ns += int(PERIOD * 1e9)
            self.sent_at[self.stamp_ns] = time.time_ns()
            self.publisher.publish(wrench_msg(ns_to_stamp(self.stamp_ns), names.DEFAULT_FRAME, *wrench))
            stamps.append(self.stamp_ns)
            time.sleep(PERIOD)   # pacing of the stream, not a wait for a result
        return stamps

    def connect(self):
        """Match both topics, then send zero wrenches until one is answered: from then on
        the controller's publisher knows our subscription too (matching is per endpoint, so
        our side seeing it says nothing of its side), and no twist is lost to discovery."""
        assert self.tn.wait_matched(self.publisher, self.twist_subscription)
        for _ in range(50):
            stamp = self.stream([0.0, 0.0, 0.0], 1)[0]
            if self.tn.wait_until(lambda: any(stamp_to_ns(m.header.stamp) == stamp  # noqa: B023
                                              for _, m in list(self.twists)), 0.2):
                return
        raise AssertionError('the controller never answered a wrench')

    def replies(self, stamps: list[int], timeout=10.0) -> list[TwistStamped]:
        """The twists that carry these stamps, in order; every one must arrive."""
        wanted = set(stamps)

        def received():
            with self.lock:
                return {stamp_to_ns(m.header.stamp): m for _, m in self.twists
                        if stamp_to_ns(m.header.stamp) in wanted}
        assert self.tn.wait_until(lambda: len(received()) == len(wanted), timeout), \
            f'{len(received())} of {len(wanted)} twists arrived'
        by_stamp = received()
        return [by_stamp[s] for s in stamps]

    def settle(self):
        """Let the input go stale and its zero twist arrive, so tests start from rest."""
        count = len(self.twists)
        self.tn.wait_until(lambda: len(self.twists) > count, 2.0)

    def diagnostic_values(self, timeout=5.0) -> dict:
        """The values of the second compliance report from now: the first may have been sent
        before the node handled the wrenches whose replies we have seen."""
        count = len(self.diagnostics)
        def reports(arrays):
            return [s for a in arrays for s in a.status if s.name.endswith('compliance')]
        assert self.tn.wait_until(lambda: len(reports(self.diagnostics[count:])) >= 2, timeout)
        status = reports(self.diagnostics)[-1]
        values = {kv.key: kv.value for kv in status.values}
        return values | {'_level': status.level, '_message': status.message}


vector = twist_vector


@pytest.fixture(scope='module')
def controller():
    with NodeProcess('compliance_controller.node', {'diagnostics_period': 0.2}) as proc:
        assert proc.wait_for_output('compliance controller ready'), proc.text()
        with TestNode('controller_probe') as tn:
            probe = Probe(tn)
            probe.proc = proc
            probe.connect()
            yield probe
        assert proc.stop() == 0, proc.text()


@pytest.fixture
def probe(controller):
    controller.enable(True)
    yield controller
    controller.enable(False)
    controller.settle()


def test_starts_disabled_one_twist_per_wrench_with_its_stamp_frame_and_rotation():
    # The arm's command frame is `tool0`, in which the gripper frame is yawed +90 degrees:
    # gripper +X is tool0 +Y, gripper Z stays Z.
    params = {'frame_id': 'tool0', 'command_frame_rpy': f'[0.0, 0.0, {math.pi / 2}]'}
    with NodeProcess('compliance_controller.node', params) as proc:
        assert proc.wait_for_output('compliance controller ready'), proc.text()
        with TestNode('fresh_probe') as tn:
            probe = Probe(tn)
            probe.connect()
            stamps = probe.stream([5.0, 0.0, 0.6], 30)
            replies = probe.replies(stamps)
            assert [stamp_to_ns(m.header.stamp) for m in replies] == stamps
            assert all(m.header.frame_id == 'tool0' for m in replies)
            assert all(np.all(vector(m) == 0.0) for m in replies)   # disabled at start
            probe.enable(True)
            final = vector(probe.replies(probe.stream([5.0, 0.0, 0.6], 60))[-1])
            # As in the +X test below: after 60 samples the command is K f, here along Y.
            assert final[:3] == pytest.approx([0.0, PARAMS.gain[0] * 5.0, 0.0], abs=1e-7)
            assert final[3:] == pytest.approx([0.0, 0.0, PARAMS.gain[2] * 0.6], abs=1e-7)
        assert proc.stop() == 0


def test_pushing_plus_x_moves_plus_x_at_gain_times_force(probe):
    fx = 5.0   # K fx = 0.1 m/s: inside the speed limit
    replies = probe.replies(probe.stream([fx, 0.0, 0.0], 60))
    final = vector(replies[-1])
    # 60 samples = 0.6 s = 19 filter time constants (32 ms): the filter is within 1e-8 of fx;
    # the 1 m/s^2 ramp to 0.1 m/s takes 0.1 s. So the command is K fx.
    assert final[0] == pytest.approx(PARAMS.gain[0] * fx, rel=1e-6)
    assert np.all(final[1:] == 0.0)
    assert all(vector(m)[0] >= 0.0 for m in replies)


def test_twisting_plus_z_turns_plus_z(probe):
    tz = 0.6   # K tz = 0.3 rad/s: inside the limit
    replies = probe.replies(probe.stream([0.0, 0.0, tz], 60))
    final = vector(replies[-1])
    assert final[5] == pytest.approx(PARAMS.gain[2] * tz, rel=1e-6)
    assert np.all(final[:5] == 0.0)


def test_nothing_moves_on_an_axis_that_is_off(probe):
    replies = probe.replies(probe.stream([0.0, 40.0, 0.0], 40))   # force_z is off
    assert all(np.all(vector(m) == 0.0) for m in replies)


def test_nothing_moves_inside_the_deadband(probe):
    inside = [0.95 * PARAMS.deadband[0], 0.0, -0.95 * PARAMS.deadband[2]]
    replies = probe.replies(probe.stream(inside, 40))
    assert all(np.all(vector(m) == 0.0) for m in replies)


def test_stale_input_gives_one_zero_twist_at_once_then_silence(probe):
    stamps = probe.stream([5.0, 0.0, 0.0], 30)
    assert vector(probe.replies(stamps)[-1])[0] > 0.0
    with probe.lock:
        count = len(probe.twists)
    assert probe.tn.wait_until(lambda: len(probe.twists) > count, 5.0)
    # Silence after it: wait 5 stale timeouts (0.5 s) for anything else.
    probe.tn.wait_until(lambda: len(probe.twists) > count + 1, 5 * LIMITS.stale_timeout)
    extra = probe.twists[count:]
    assert len(extra) == 1, [stamp_to_ns(m.header.stamp) for _, m in extra]
    _, zero = extra[0]
    assert np.all(vector(zero) == 0.0)
    assert stamp_to_ns(zero.header.stamp) not in stamps
    # Stamped with the time it was sent (the wall clock, which the stream's stamps also use),
    # so a consumer's staleness check (MoveIt Servo's) acts on it.
    assert abs(stamp_to_ns(zero.header.stamp) - time.time_ns()) < 5e9
    # Not early: the node received the last wrench after the probe sent it, and stamps the
    # zero (same machine, same wall clock) no sooner than the stale timeout after that
    # receipt. How soon after is a speed, for bench/.
    assert stamp_to_ns(zero.header.stamp) >= probe.sent_at[stamps[-1]] + LIMITS.stale_timeout * 1e9
    diag = probe.diagnostic_values()
    assert int(diag['stops_stale_input']) >= 1


def test_non_finite_wrench_gives_zero_twist(probe):
    moving = probe.stream([5.0, 0.0, 0.0], 30)
    nan_stamps = probe.stream([math.nan, 0.0, 0.0], 1) + probe.stream([0.0, 0.0, math.inf], 1)
    after = probe.stream([5.0, 0.0, 0.0], 30)
    replies = probe.replies(moving + nan_stamps + after)
    assert vector(replies[len(moving) - 1])[0] > 0.0
    for m in replies[len(moving):len(moving) + 2]:
        assert np.all(vector(m) == 0.0)
    resumed = [vector(m)[0] for m in replies[len(moving) + 2:]]
    assert resumed[0] == 0.0 and resumed[-1] > 0.0   # from rest, then moving again
    diag = probe.diagnostic_values()
    assert int(diag['zero_twists_non_finite_wrench']) >= 2
    assert 'stop (non_finite_wrench)' in probe.proc.text()


def test_over_limit_latches_a_stop_until_re_enabled(probe):
    probe.stream([5.0, 0.0, 0.0], 20)
    over = probe.stream([1.2 * LIMITS.force_limit, 0.0, 0.0], 1)
    normal = probe.stream([5.0, 0.0, 0.0], 40)
    replies = probe.replies(over + normal)
    assert all(np.all(vector(m) == 0.0) for m in replies)
    diag = probe.diagnostic_values()
    assert diag['state'] == 'latched (force_limit)' and diag['_level'] == b'\x02'
    assert 'stop (force_limit)' in probe.proc.text()
    probe.enable(True)
    again = probe.replies(probe.stream([5.0, 0.0, 0.0], 60))   # 60 samples: as in the +X test
    assert vector(again[-1])[0] == pytest.approx(PARAMS.gain[0] * 5.0, rel=1e-6)
    probe.stream([0.0, 0.0, 1.2 * LIMITS.torque_limit], 1)
    latched = probe.replies(probe.stream([0.0, 0.0, 0.6], 20))
    assert all(np.all(vector(m) == 0.0) for m in latched)
    assert probe.diagnostic_values()['state'] == 'latched (torque_limit)'


def test_disable_gives_zero_twist(probe):
    assert vector(probe.replies(probe.stream([5.0, 0.0, 0.0], 30))[-1])[0] > 0.0
    probe.enable(False)
    replies = probe.replies(probe.stream([5.0, 0.0, 0.0], 20))
    assert all(np.all(vector(m) == 0.0) for m in replies)
    assert probe.diagnostic_values()['state'] == 'disabled'


def test_output_respects_the_speed_and_acceleration_limits(probe):
    # 40 N asks for 0.8 m/s and 3 N m... stays under the safety limits (60 N, 2.4 N m) with 2 N m.
    stamps = probe.stream([40.0, 0.0, 2.0], 60)
    twists = np.array([vector(m) for m in probe.replies(stamps)])
    dts = np.diff(np.array(stamps)) * 1e-9
    assert np.linalg.norm(twists[-1, :3]) == pytest.approx(PARAMS.max_linear_speed)
    assert abs(twists[-1, 5]) == pytest.approx(PARAMS.max_angular_speed)
    assert np.all(np.linalg.norm(twists[:, :3], axis=1) <= PARAMS.max_linear_speed * (1 + 1e-9))
    steps = np.linalg.norm(np.diff(twists[:, :3], axis=0), axis=1)
    assert np.all(steps <= PARAMS.max_linear_accel * dts * (1 + 1e-6))
    turns = np.abs(np.diff(twists[:, 5]))
    assert np.all(turns <= PARAMS.max_angular_accel * dts * (1 + 1e-6))


def test_run_time_parameter_changes_only_within_validated_ranges(probe):
    refused = probe.set_parameter('max_linear_speed', 0.5)
    assert not refused.successful and 'max_linear_speed' in refused.reason
    refused = probe.set_parameter('force_x.gain', -0.01)
    assert not refused.successful
    assert probe.set_parameter('max_linear_speed', 0.05).successful
    try:
        replies = probe.replies(probe.stream([5.0, 0.0, 0.0], 40))   # asks 0.1 m/s
        assert vector(replies[-1])[0] == pytest.approx(0.05)
    finally:
        assert probe.set_parameter('max_linear_speed', PARAMS.max_linear_speed).successful


@pytest.mark.parametrize('params, needle', [
    ({'max_linear_speed': 0.5}, 'max_linear_speed'),       # beyond the 0.25 m/s hand-guiding limit
    ({'command_frame_rpy': '[0.0, 1.0]'}, 'command_frame_rpy'),
])
def test_a_start_up_configuration_out_of_range_is_a_clear_fatal_error(params, needle):
    with NodeProcess('compliance_controller.node', params) as proc:
        assert proc.proc.wait(30) == 1
        proc.stop()
        assert 'cannot start' in proc.text() and needle in proc.text(), proc.text()
