"""A short dropout is a stop, not a latch, in the live controller: its wrench source, a real
process, is stalled (SIGSTOP, as a starved core or a long pause would) while the controller
follows it (no enabling device required: it is not the point). Within resume_window the
controller follows again by itself, from rest and under
its acceleration limit; beyond it, it stays latched until ~/enable."""
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TwistStamped
from std_srvs.srv import SetBool

from compliance_controller.law import ComplianceParams
from compliance_controller.node import twist_vector
from compliance_controller.safety import SafetyLimits
from msg_conventions import names
from msg_conventions.ros import contract_qos, stamp_to_ns
from test.support.paths import REPO
from test.support.rosutil import NodeProcess, TestNode

RATE, PUSH = 100.0, 10.0                   # the source: rest while the controller arms, then 10 N
LIMITS, PARAMS = SafetyLimits(), ComplianceParams()
FOLLOWING = PARAMS.gain[0] * PUSH          # the speed the push commands [m/s]


class Loop:
    def __init__(self, tn: TestNode, controller: NodeProcess):
        self.tn, self.controller = tn, controller
        self.twists: list[tuple[int, np.ndarray, int]] = []     # (arrival ns, twist, stamp ns)
        self.reports: list[dict] = []
        self.lock = threading.Lock()
        tn.node.create_subscription(TwistStamped, names.TWIST_CMD, self._on_twist, contract_qos())
        tn.node.create_subscription(DiagnosticArray, names.DIAGNOSTICS, self._on_diagnostics, 10)
        self.enable_client = tn.node.create_client(SetBool, 'compliance_controller/enable')
        self.source = subprocess.Popen([sys.executable, '-m', 'test.support.wrench_source', str(RATE), str(PUSH)],
                                       cwd=REPO, stdout=subprocess.DEVNULL)

    def _on_twist(self, msg):
        with self.lock:
            self.twists.append((time.time_ns(), twist_vector(msg), stamp_to_ns(msg.header.stamp)))

    def _on_diagnostics(self, array):
        for status in array.status:
            if status.name.endswith('compliance'):
                with self.lock:
                    self.reports.append({kv.key: kv.value for kv in status.values})

    def arm(self):
        """Enable on the source's rest (as soon as it flows), then make it push."""
        deadline = time.monotonic() + 20.0
        while time.monotonic() < deadline:
            response = self.tn.call(self.enable_client, SetBool.Request(data=True), attempts=3)
            if response.success:
                self.source.send_signal(signal.SIGUSR1)
                return
            time.sleep(0.05)
        raise AssertionError(f'never armed: {response.message}\n{self.controller.text()}')

    def following(self, since_ns: int) -> list[float]:
        with self.lock:
            return [t[0] for a, t, _ in self.twists if a > since_ns]

    def stall(self, seconds: float) -> tuple[int, int]:
        """SIGSTOP the source for `seconds`; the wall clock when it stopped and went on."""
        self.source.send_signal(signal.SIGSTOP)
        stopped = time.time_ns()
        time.sleep(seconds)
        self.source.send_signal(signal.SIGCONT)
        return stopped, time.time_ns()

    def state(self, timeout=5.0) -> dict:
        """The first report after now."""
        with self.lock:
            start = len(self.reports)
        assert self.tn.wait_until(lambda: len(self.reports) > start, timeout), 'no report'
        return self.reports[start]

    def close(self):
        self.source.send_signal(signal.SIGCONT)
        self.source.send_signal(signal.SIGINT)
        try:
            self.source.wait(10)
        except subprocess.TimeoutExpired:
            self.source.kill()
            self.source.wait()


@pytest.fixture
def loop():
    with NodeProcess('compliance_controller.node', {'diagnostics_period': 0.2,
                                                    'require_enabling_device': False}) as controller:
        assert controller.wait_for_output('compliance controller ready'), controller.text()
        with TestNode('resume_probe') as tn:
            loop = Loop(tn, controller)
            try:
                loop.arm()
                assert tn.wait_until(lambda: any(s > 0.9 * FOLLOWING for s in loop.following(0)), 10), \
                    controller.text()
                yield loop
            finally:
                loop.close()
        assert controller.stop() == 0, controller.text()


def test_a_stall_shorter_than_the_window_stops_the_arm_and_it_follows_again_by_itself(loop):
    stall = 0.3
    assert LIMITS.max_input_age < stall < LIMITS.max_input_age + LIMITS.resume_window
    stopped, went_on = loop.stall(stall)
    assert loop.tn.wait_until(lambda: any(s > 0.9 * FOLLOWING for s in loop.following(went_on)), 5), \
        loop.controller.text()
    with loop.lock:
        during = [t[0] for a, t, _ in loop.twists if stopped < a <= went_on]
        after = [(t[0], stamp, a) for a, t, stamp in loop.twists if a > went_on]
    assert during and during[-1] == 0.0                   # the stop ramp ran down to zero
    assert np.all(np.diff(during) <= 0.0)
    # Following again from rest (the first command after the pause is the law's from rest,
    # over no time), then within the acceleration limit: the law steps by the wrenches'
    # receipt, which lies between a wrench's stamp and its twist's arrival here (one clock),
    # so k wrenches on the speed is at most max_linear_accel * (arrival k - stamp 0).
    speeds = np.array([s for s, _, _ in after])
    stamps = np.array([stamp for _, stamp, _ in after]) * 1e-9
    arrivals = np.array([a for _, _, a in after]) * 1e-9
    assert speeds[0] == 0.0
    assert np.all(speeds <= PARAMS.max_linear_accel * (arrivals - stamps[0]))
    report = loop.state()
    assert report['state'] == 'running' and report['resumed_input_timeout'] == '1', report
    assert report['stops_input_timeout'] == '1'
    assert 'resumed: fresh input after' in loop.controller.text()


def test_a_stall_beyond_the_window_latches_until_enable(loop):
    stall = LIMITS.max_input_age + LIMITS.resume_window + 0.3
    stopped, went_on = loop.stall(stall)
    time.sleep(0.5)                                       # the source streams its push again
    assert loop.following(went_on) == []                  # nothing follows it
    report = loop.state()
    assert report['state'] == 'latched' and report['stop_reason'] == 'input_timeout', report
    assert report['resumed_input_timeout'] == '0'
    assert 'resume_window_over' in loop.controller.text()
