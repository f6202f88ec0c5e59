"""`phri record` and `phri play` at 500 Hz: is anything lost, and how true is the replay's timing.

    .venv/bin/python -m bench.record [--rate 500] [--seconds 20]

Writes bench/results/record.md. Three processes: a publisher (this module with
`--publisher`: joint_states, actuator_current and actuator_pwm at RATE, the contract's QoS,
sequence numbers in the stamps; it ends only when every subscriber has acknowledged every
message), `phri record` with its default topics, and this process, another subscriber that
counts what it sees. Then `phri play` of that bag into this process: the arrival times
against the recorded log times.
"""
import argparse
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from .common import REPO, write_results

TOPICS = ('joint_states', 'actuator_current', 'actuator_pwm')
JOINTS = [f'finger{f}_{r}_joint' for f in range(1, 5) for r in ('actuator', 'proximal', 'distal')]


def publish(rate: float, seconds: float, subscribers: int) -> int:
    """The publisher process: every topic RATE times a second, until acknowledged."""
    import rclpy
    from rclpy.duration import Duration
    from sensor_msgs.msg import JointState

    from msg_conventions.ros import contract_qos
    rclpy.init()
    node = rclpy.create_node('bench_publisher', namespace='/gripper')
    pubs = [node.create_publisher(JointState, t, contract_qos()) for t in TOPICS]
    deadline = time.monotonic() + 30
    while any(p.get_subscription_count() < subscribers for p in pubs):
        if time.monotonic() > deadline:
            print('subscribers did not match', flush=True)
            return 1
        time.sleep(0.01)
    time.sleep(0.5)     # the subscribers' side of the match
    msg = JointState(name=JOINTS, position=[0.1] * len(JOINTS))
    n = int(rate * seconds)
    start = time.monotonic()
    for i in range(n):
        due = start + i / rate
        while (wait := due - time.monotonic()) > 0:
            time.sleep(min(wait, 0.0005))
        msg.header.stamp.sec, msg.header.stamp.nanosec = i // 1000, i % 1000
        for p in pubs:
            p.publish(msg)
    late = time.monotonic() - (start + (n - 1) / rate)
    acked = all(p.wait_for_all_acked(Duration(seconds=30)) for p in pubs)
    print(f'published {n} per topic, finished {late * 1e3:.1f} ms behind schedule, '
          f'all acknowledged: {acked}', flush=True)
    node.destroy_node()
    rclpy.shutdown()
    return 0


class Counter:
    """This process's subscriber: receive times of every message, per topic."""

    def __init__(self):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('bench_counter', namespace='/gripper', context=self.context)
        self.arrivals = {t: [] for t in TOPICS}
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.subs = [self.node.create_subscription(
            JointState, t, lambda m, t=t: self.arrivals[t].append(time.monotonic()), qos, raw=True)
            for t in TOPICS]
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self):
        try:
            self.executor.spin()
        except Exception:
            pass

    def reset(self):
        self.arrivals = {t: [] for t in TOPICS}

    def close(self):
        import rclpy
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
        self.thread.join(timeout=5)


def phri(*args):
    return [sys.executable, '-m', 'phri_live.cli', *args]


def record_run(rate: float, seconds: float, bag: Path, counter: Counter):
    recorder = subprocess.Popen(phri('record', str(bag)), cwd=REPO, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True)
    publisher = subprocess.run([sys.executable, '-m', 'bench.record', '--publisher', '--rate', str(rate),
                                '--seconds', str(seconds)], cwd=REPO, capture_output=True, text=True,
                               timeout=seconds + 120)
    recorder.send_signal(signal.SIGINT)
    _, status, usage = os.wait4(recorder.pid, 0)
    output = recorder.stdout.read()
    recorder.returncode = os.waitstatus_to_exitcode(status)
    return publisher.stdout.strip(), recorder.returncode, output, usage.ru_utime + usage.ru_stime


def bag_counts(bag: Path) -> dict:
    from rosbags.rosbag2 import Reader
    with Reader(bag) as reader:
        return {c.topic: c.msgcount for c in reader.connections}


def play_timing(bag: Path, counter: Counter):
    from rosbags.rosbag2 import Reader
    counter.reset()
    subprocess.run(phri('play', str(bag)), cwd=REPO, check=True, capture_output=True)
    topic = '/gripper/joint_states'
    with Reader(bag) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        log = np.array([t for _, t, _ in reader.messages(connections=conns)], dtype=float) * 1e-9
    arrivals = np.array(counter.arrivals['joint_states'])
    n = min(len(log), len(arrivals))
    error = (arrivals[:n] - arrivals[0]) - (log[:n] - log[0])
    error -= np.median(error)
    return len(log), len(arrivals), np.abs(error)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--rate', type=float, default=500.0)
    parser.add_argument('--seconds', type=float, default=20.0)
    parser.add_argument('--publisher', action='store_true', help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.publisher:
        return publish(args.rate, args.seconds, subscribers=2)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    counter = Counter()
    try:
        with tempfile.TemporaryDirectory() as tmp:
            bag = Path(tmp) / 'bench_record'
            published, rc, output, cpu = record_run(args.rate, args.seconds, bag, counter)
            seen = {t: len(a) for t, a in counter.arrivals.items()}
            counts = bag_counts(bag)
            played, received, error = play_timing(bag, counter)
    finally:
        counter.close()
    n = int(args.rate * args.seconds)
    lines = [f'{len(TOPICS)} JointState topics (12 joints) at {args.rate:g} Hz for {args.seconds:g} s: '
             f'{n} messages each; publisher: {published}', '',
             '| topic | published | seen by another subscriber | in the bag | lost by the recorder |',
             '|---|---|---|---|---|']
    for t in TOPICS:
        in_bag = counts.get(f'/gripper/{t}', 0)
        lines.append(f'| /gripper/{t} | {n} | {seen[t]} | {in_bag} | {n - in_bag} |')
    lines += ['', f'`phri record` exit code {rc}; its CPU time {cpu:.1f} s for {args.seconds:g} s of '
              f'recording ({100 * cpu / args.seconds:.0f} % of one core, discovery and shutdown included).',
              '', f'`phri play` of that bag at rate 1: {received} of {played} joint_states received; '
              'arrival time against the recorded log time (offset removed): '
              f'p50 {np.percentile(error, 50) * 1e3:.2f} ms, p99 {np.percentile(error, 99) * 1e3:.2f} ms, '
              f'max {error.max() * 1e3:.2f} ms.',
              '', 'recorder output:', '', '```', *output.strip().splitlines()[-8:], '```']
    write_results('record', 'phri record / phri play at 500 Hz', lines)
    return 0


if __name__ == '__main__':
    sys.exit(main())
