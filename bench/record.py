"""`phri record` and `phri play` at 500 Hz: is anything lost, and how true is the replay's timing.

    .venv/bin/python -m bench.record [--rate 500] [--seconds 20] [--play-messages 100000]

Writes bench/results/record.md. Three processes: a publisher (this module with
`--publisher`: joint_states, actuator_current and actuator_pwm at RATE, the contract's QoS,
sequence numbers in the stamps; it ends only when every subscriber has acknowledged every
message), `phri record` with its default topics, and this process, another subscriber that
counts what it sees. Then `phri play` of that bag into this process: the arrival times
against the recorded log times. Then a user's session: `phri record OUT joint_states`
started first, the driver (simulated gripper) after it: how much of what the driver
published is in the bag. Last, `phri play` of a bag of PLAY_MESSAGES messages: how soon
the first one arrives, and how long the whole play takes against the bag's span.
"""
import argparse
import os
import random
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
        self.reset()
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.subs = [self.node.create_subscription(
            JointState, t, lambda m, t=t: self._on(t), qos, raw=True)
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

    def _on(self, topic):
        self.arrivals[topic].append(time.monotonic())
        self.wall[topic].append(time.time())

    def reset(self):
        self.arrivals = {t: [] for t in TOPICS}
        self.wall = {t: [] for t in TOPICS}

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


class DriverReports:
    """The driver's `samples_published` from its /diagnostics, with the wall time received."""

    def __init__(self, counter: Counter):
        from diagnostic_msgs.msg import DiagnosticArray
        self.last = None          # (wall time ns, samples published)
        counter.node.create_subscription(DiagnosticArray, '/diagnostics', self._on, 100)

    def _on(self, array):
        for status in array.status:
            values = {kv.key: kv.value for kv in status.values}
            if 'samples_published' in values:
                self.last = (time.time_ns(), int(values['samples_published']))


def late_driver_run(seconds: float, bag: Path, counter: Counter) -> dict:
    """`phri record OUT joint_states` first, then the driver (sim backend, 100 Hz): of what
    the driver had published at its last report, how much the bag holds by then."""
    from rosbags.rosbag2 import Reader
    reports = DriverReports(counter)
    counter.reset()
    recorder = subprocess.Popen(phri('record', str(bag), 'joint_states'), cwd=REPO, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True)
    time.sleep(3.0)           # the recorder up and waiting, as a user starts it before the driver
    driver = subprocess.Popen([sys.executable, '-m', 'gripper_driver.node', '--ros-args', '-r', '__ns:=/gripper',
                               '-p', 'diagnostics_period:=0.1'], cwd=REPO, stdout=subprocess.DEVNULL,
                              stderr=subprocess.STDOUT)
    time.sleep(seconds)
    driver.send_signal(signal.SIGINT)
    driver.wait(30)
    recorder.send_signal(signal.SIGINT)
    output = recorder.communicate(timeout=60)[0]
    report_ns, published = reports.last
    with Reader(bag) as reader:
        log = [t for _, t, _ in reader.messages()]
    return {'published': published, 'in_bag': sum(t <= report_ns for t in log),
            'seen': sum(t * 1e9 <= report_ns for t in counter.wall['joint_states']),
            'output': output}


def play_start(messages: int, tmp: Path, counter: Counter) -> dict:
    """A bag of `messages` JointStates on one topic of its own, 12 s long, played by `phri
    play`: the seconds from the command's start to the first message here, and to its end."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosbags.rosbag2 import StoragePlugin, Writer
    from sensor_msgs.msg import JointState

    from phri_tools.bagio import TYPESTORE
    from phri_tools.synth import _joint_state
    topic = f'/gripper/play_start_{messages}'
    bag = tmp / f'play_start_{messages}'
    span_ns = 12 * 10**9
    raw = _joint_state(10**18, 'gripper_link', JOINTS, [0.1] * len(JOINTS))
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection(topic, 'sensor_msgs/msg/JointState', typestore=TYPESTORE)
        for i in range(messages):
            writer.write(conn, 10**18 + i * span_ns // messages, raw)
    from phri_live.play import open_bag
    t = time.perf_counter()
    opened = open_bag(bag)
    next(iter(opened.messages({topic})))
    to_first = time.perf_counter() - t             # what the player reads before its first message
    t = time.perf_counter()
    whole = sum(1 for _ in open_bag(bag).messages({topic}))
    to_all = time.perf_counter() - t               # what it read before, the whole bag
    assert whole == messages
    arrivals = []
    sub = counter.node.create_subscription(JointState, topic, lambda m: arrivals.append(time.monotonic()),
                                           QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE), raw=True)
    start = time.monotonic()
    subprocess.run(phri('play', str(bag)), cwd=REPO, check=True, capture_output=True)
    ended = time.monotonic() - start
    counter.node.destroy_subscription(sub)
    return {'span': span_ns * 1e-9 * (messages - 1) / messages, 'first': arrivals[0] - start,
            'ended': ended, 'received': len(arrivals), 'to_first': to_first, 'to_all': to_all}


def _load() -> str:
    return ' '.join(f'{x:.1f}' for x in os.getloadavg())


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--rate', type=float, default=500.0)
    parser.add_argument('--seconds', type=float, default=20.0)
    parser.add_argument('--play-messages', type=int, default=100_000)
    parser.add_argument('--publisher', action='store_true', help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.publisher:
        return publish(args.rate, args.seconds, subscribers=2)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    os.environ.setdefault('ROS_DOMAIN_ID', str(random.Random(os.getpid()).randint(201, 230)))
    load_before = _load()
    counter = Counter()
    try:
        with tempfile.TemporaryDirectory() as tmp:
            bag = Path(tmp) / 'bench_record'
            published, rc, output, cpu = record_run(args.rate, args.seconds, bag, counter)
            seen = {t: len(a) for t, a in counter.arrivals.items()}
            counts = bag_counts(bag)
            played, received, error = play_timing(bag, counter)
            late = late_driver_run(10.0, Path(tmp) / 'late_driver', counter)
            start = play_start(args.play_messages, Path(tmp), counter)
            small = play_start(100, Path(tmp), counter)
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
              '', 'recorder output:', '', '```', *output.strip().splitlines()[-8:], '```',
              '', '`phri record OUT joint_states` started 3 s before the driver (simulated gripper, 100 Hz), '
              f'the driver run 10 s: of the {late["published"]} joint_states it had published at its last '
              f'report, {late["in_bag"]} are in the bag ({100 * late["in_bag"] / late["published"]:.1f} %); '
              f'a subscriber of this process, started before both, had {late["seen"]}.',
              '', f'`phri play` of a bag of {args.play_messages} messages (one JointState topic, '
              f'{start["span"]:.1f} s): the first message here {start["first"]:.2f} s after the command started, '
              f'the command done after {start["ended"]:.1f} s, {start["received"]} messages received; '
              f'a bag of 100 messages: the first {small["first"]:.2f} s after the command started. '
              f'What the player reads before its first message: the bag opened and its first message, '
              f'{start["to_first"] * 1e3:.0f} ms (the 100-message bag: {small["to_first"] * 1e3:.0f} ms); '
              f'reading the whole bag once first, as it did until 2026-12-22, took {start["to_all"]:.2f} s '
              f'({small["to_all"] * 1e3:.0f} ms). Load average before and after: {load_before} / {_load()}.']
    write_results('record', 'phri record / phri play at 500 Hz', lines)
    return 0


if __name__ == '__main__':
    sys.exit(main())
