"""Compliance controller latency: per wrench, in the core and across processes.

1. Core: `Supervisor.on_wrench` (safety checks + law) per sample, the work the node does
   for each interaction_wrench.
2. Across processes: this process publishes interaction_wrench at 100 Hz (the estimator's
   rate) to a compliance_controller node in its own process (enabled, default gains) and
   receives its twist_cmd; latency = twist received - the same-stamped wrench published.
3. The stale stop: from the last wrench published to the explicit zero twist received
   (the stale timeout, 100 ms by default, plus the reaction).
4. The arm-person loop of test_controller_closed_loop over topics: the measured settling
   time against the bound derived from the gains.
Seed 003's lesson is the yardstick: a person reacts in about 70 ms; 750 ms was too slow.
"""
import os
import subprocess
import sys
import threading
import time

import numpy as np

from compliance_controller.law import ComplianceParams
from compliance_controller.safety import SafetyLimits, Supervisor
from test.support.closed_loop import ArmPersonLoop, PersonAxis, settling_time

from .common import REPO, write_results

SAMPLES = 3000     # 30 s at 100 Hz
PERIOD = 0.01


def core_step_times(n=20000) -> np.ndarray:
    supervisor = Supervisor()
    supervisor.set_enabled(True)
    wrenches = np.random.default_rng(0).uniform(-1, 1, (n, 3)) * [20.0, 20.0, 1.5]
    times = np.empty(n)
    for i, wrench in enumerate(wrenches):
        start = time.perf_counter()
        supervisor.on_wrench(wrench, i * 10_000_000, i * PERIOD)
        times[i] = time.perf_counter() - start
    return times


def start_controller() -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(REPO), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    env.setdefault('ROS_DOMAIN_ID', str(150 + os.getpid() % 50))
    os.environ.update({k: env[k] for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE')})
    return subprocess.Popen([sys.executable, '-m', 'compliance_controller.node', '--ros-args',
                             '-r', '__ns:=/gripper'], cwd=REPO, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def over_topics():
    import rclpy
    from geometry_msgs.msg import TwistStamped, WrenchStamped
    from rclpy.executors import SingleThreadedExecutor
    from std_srvs.srv import SetBool

    from compliance_controller.node import twist_vector
    from msg_conventions import names
    from msg_conventions.ros import contract_qos, ns_to_stamp, stamp_to_ns, wrench_msg

    proc = start_controller()
    rclpy.init()
    node = rclpy.create_node('controller_bench', namespace='/gripper')
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    threading.Thread(target=executor.spin, daemon=True).start()
    received = {}          # stamp -> receipt perf_counter
    zero_twists = []       # receipt perf_counter of twists with stamps we did not send
    sent = {}
    latest_twist = [np.zeros(6)]

    def on_twist(msg):
        now = time.perf_counter()
        stamp = stamp_to_ns(msg.header.stamp)
        latest_twist[0] = twist_vector(msg)
        if stamp in sent:
            received[stamp] = now
        else:
            zero_twists.append(now)
    publisher = node.create_publisher(WrenchStamped, names.INTERACTION_WRENCH, contract_qos())
    node.create_subscription(TwistStamped, names.TWIST_CMD, on_twist, contract_qos())
    try:
        client = node.create_client(SetBool, 'compliance_controller/enable')
        if not client.wait_for_service(timeout_sec=30.0):
            raise RuntimeError('compliance_controller did not come up')
        future = client.call_async(SetBool.Request(data=True))
        while not future.done():
            time.sleep(0.01)
        while publisher.get_subscription_count() == 0:
            time.sleep(0.01)

        # 2. per-wrench latency across processes, 100 Hz stream of varied wrenches.
        rng = np.random.default_rng(1)
        next_tick = time.perf_counter()
        for _ in range(SAMPLES):
            stamp = time.time_ns()
            wrench = rng.uniform(-1, 1, 3) * [8.0, 8.0, 0.8]
            sent[stamp] = time.perf_counter()
            publisher.publish(wrench_msg(ns_to_stamp(stamp), names.DEFAULT_FRAME, *wrench))
            next_tick += PERIOD
            time.sleep(max(0.0, next_tick - time.perf_counter()))
        deadline = time.perf_counter() + 5.0
        while len(received) < len(sent) and time.perf_counter() < deadline:
            time.sleep(0.01)
        latencies = np.array([received[s] - sent[s] for s in received])

        # 3. stale stop: after the last wrench, the zero twist.
        last_sent = max(sent.values())
        deadline = time.perf_counter() + 5.0
        while not zero_twists and time.perf_counter() < deadline:
            time.sleep(0.005)
        stale_after = zero_twists[0] - last_sent if zero_twists else float('nan')

        # 4. closed loop (as in test_controller_closed_loop).
        settle = closed_loop(node, publisher, latest_twist, names, ns_to_stamp, wrench_msg)
        return latencies, len(sent), stale_after, settle
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
        proc.terminate()
        proc.wait(10)


def closed_loop(node, publisher, latest_twist, names, ns_to_stamp, wrench_msg):
    params = ComplianceParams()
    lateral = PersonAxis(200.0, 10.0, 0.04)
    loop = ArmPersonLoop(lateral, PersonAxis(4.0, 0.2, 0.2))
    # The first wrench after the stale stop re-arms from rest, as in the test's fresh start.
    bound = settling_time(params.gain[0], params.deadband[0], params.deadband_release, lateral,
                          lateral.target, params.max_linear_speed, params.max_linear_accel,
                          params.lowpass_cutoff_hz, cos2_min=np.cos(0.2) ** 2)
    start = last = time.perf_counter()
    settled_at = None
    while time.perf_counter() - start < bound + 2.0:
        now = time.perf_counter()
        loop.step(latest_twist[0], now - last)
        last = now
        wrench = loop.wrench()
        publisher.publish(wrench_msg(ns_to_stamp(time.time_ns()), names.DEFAULT_FRAME, *wrench))
        inside = abs(wrench[0]) <= params.deadband[0]
        settled_at = (settled_at or now - start) if inside else None
        time.sleep(PERIOD)
    return settled_at, bound


def main():
    core = core_step_times()
    latencies, sent, stale_after, (settled_at, bound) = over_topics()
    p = lambda values, q: np.percentile(values, q) * 1e3  # noqa: E731  [ms]
    limits = SafetyLimits()
    write_results('controller', 'Compliance controller latency', [
        f'Core: `Supervisor.on_wrench` (safety checks + law), {len(core)} random wrenches.',
        f'Across processes: {sent} wrenches at 100 Hz from this process to the node (its own '
        'process, enabled, default gains); latency = twist_cmd received - wrench published.', '',
        '| path | p50 | p99 | max |', '|---|---|---|---|',
        f'| core step per wrench | {p(core, 50) * 1e3:.1f} µs | {p(core, 99) * 1e3:.1f} µs | '
        f'{core.max() * 1e6:.0f} µs |',
        f'| wrench published -> twist received (other process) | {p(latencies, 50):.2f} ms | '
        f'{p(latencies, 99):.2f} ms | {latencies.max() * 1e3:.1f} ms |', '',
        f'Twists received: {len(latencies)} of {sent} wrenches.  ',
        f'Stale stop: the zero twist arrived {stale_after * 1e3:.1f} ms after the last wrench '
        f'was published (stale timeout {limits.stale_timeout * 1e3:.0f} ms + 10 ms check period).  ',
        f'Arm-person loop over topics (lateral, 8 N start): force inside the deadband for good '
        f'after {settled_at:.2f} s; bound derived from the gains {bound:.2f} s.', '',
        'For comparison (Wettels et al. 2009): a person adjusts grasp in ~70 ms; 750 ms was too slow.',
    ])


if __name__ == '__main__':
    main()
