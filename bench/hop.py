"""The floor under bench.chain: one rclpy hop between two processes, and the serial port alone.

    .venv/bin/python -m bench.hop [--seconds 6] [--rates 100,500]

A hop: a publisher process publishes a 12-joint JointState (the chain's joint_states) at
the rate, stamped with CLOCK_REALTIME just before `publish`; a subscriber process stamps
each on arrival in its callback. Latency = arrival - stamp: the publish call, Fast DDS and
the subscriber's executor, nothing else. Variants: rclpy messages as the nodes use them
(events executor, spin_once as `run_nodes` does), the same with a SingleThreadedExecutor,
and the cheapest rclpy offers: already-serialised bytes published into a `raw=True`
subscription. The chain crosses three such hops (joint_states, interaction_wrench,
twist_cmd), each with its node's computation on top.

The port: a writer process writes lines on a pseudo-terminal at the rate; a reader thread
stamps the return of each select + read (the driver's way of reading).

Writes bench/results/hop.md.
"""
import argparse
import os
import random
import select
import struct
import subprocess
import sys
import tempfile
import threading
import time
import tty
from pathlib import Path

import numpy as np

from .common import REPO, write_timed_results

JOINTS = [f'finger{f}_{j}' for f in range(1, 5) for j in ('a', '1', '2')]
VARIANTS = {'messages': 'rclpy messages, events executor (the nodes\' way)',
            'single': 'rclpy messages, SingleThreadedExecutor',
            'raw': 'serialised bytes into a raw subscription, events executor'}
DISCOVERY_S = 2.0


def _qos():
    from msg_conventions.ros import contract_qos
    return contract_qos()


def _executor(variant: str):
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.experimental import EventsExecutor
    return SingleThreadedExecutor() if variant == 'single' else EventsExecutor()


def publisher(variant: str, rate: float, count: int):
    import rclpy
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    rclpy.init()
    node = rclpy.create_node('hop_publisher')
    pub = node.create_publisher(JointState, 'hop', _qos())
    msg = JointState(name=JOINTS, position=[0.1] * len(JOINTS), velocity=[0.0] * len(JOINTS))
    msg.header.frame_id = 'gripper_link'
    template = bytearray(serialize_message(msg))
    deadline = time.monotonic() + 10.0
    while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        time.sleep(0.01)
    time.sleep(DISCOVERY_S)      # the subscriber's side of the match settles too
    period, start = 1.0 / rate, time.monotonic()
    for i in range(count):
        time.sleep(max(0.0, start + i * period - time.monotonic()))
        sec, nanosec = divmod(time.time_ns(), 1_000_000_000)
        if variant == 'raw':
            struct.pack_into('<iI', template, 4, sec, nanosec)      # the header's stamp
            pub.publish(bytes(template))
        else:
            msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
            pub.publish(msg)
    time.sleep(0.5)
    node.destroy_node()
    rclpy.shutdown()


def subscriber(variant: str, count: int, out: str):
    import rclpy
    from sensor_msgs.msg import JointState

    rclpy.init()
    node = rclpy.create_node('hop_subscriber')
    latencies = []

    def on_message(msg):
        now = time.time_ns()
        if variant == 'raw':
            sec, nanosec = struct.unpack_from('<iI', msg, 4)
        else:
            sec, nanosec = msg.header.stamp.sec, msg.header.stamp.nanosec
        latencies.append(now - (sec * 1_000_000_000 + nanosec))
    node.create_subscription(JointState, 'hop', on_message, _qos(), raw=variant == 'raw')
    executor = _executor(variant)
    executor.add_node(node)
    deadline = time.monotonic() + 30.0 + count / 50
    while len(latencies) < count and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.1)
    np.save(out, np.array(latencies, dtype=np.int64))
    executor.shutdown()
    node.destroy_node()
    rclpy.shutdown()


def hop_run(variant: str, rate: float, seconds: float) -> np.ndarray:
    count = int(rate * seconds)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / 'latency.npy'
        command = [sys.executable, '-m', 'bench.hop', '--role']
        sub = subprocess.Popen(command + ['subscriber', variant, str(rate), str(count), str(out)], cwd=REPO)
        pub = subprocess.Popen(command + ['publisher', variant, str(rate), str(count), ''], cwd=REPO)
        pub.wait(60 + seconds)
        sub.wait(60 + seconds)
        return np.load(out) / 1e3 if out.exists() else np.empty(0)


def port_writer(master_fd: int, rate: float, count: int):
    period, start = 1e9 / rate, time.monotonic_ns() + 20_000_000
    for i in range(count):
        while (delay := start + int(i * period) - time.monotonic_ns()) > 0:
            time.sleep(delay / 1e9)
        os.write(master_fd, b'%d\n' % time.time_ns())


def port_run(rate: float, seconds: float) -> np.ndarray:
    import pty
    count = int(rate * seconds)
    master, slave = pty.openpty()
    tty.setraw(slave)
    latencies = []

    def read():
        pending = b''
        while len(latencies) < count:
            ready, _, _ = select.select((slave,), (), (), 2.0)
            if not ready:
                return
            pending += os.read(slave, 4096)
            now = time.time_ns()
            *lines, pending = pending.split(b'\n')
            latencies.extend(now - int(line) for line in lines)
    reader = threading.Thread(target=read)
    reader.start()
    writer = subprocess.Popen([sys.executable, '-m', 'bench.hop', '--role', 'port', '', str(rate), str(count),
                               str(master)], cwd=REPO, pass_fds=[master])
    writer.wait(30 + seconds)
    reader.join(5)
    os.close(master)
    os.close(slave)
    return np.array(latencies) / 1e3


def row(what: str, rate: float, latencies: np.ndarray, expected: int) -> str:
    if latencies.size == 0:
        return f'| {what} | {rate:g} Hz | - | - | - | 0/{expected} |'
    p50, p99, top = np.percentile(latencies, [50, 99, 100])
    return f'| {what} | {rate:g} Hz | {p50:.0f} | {p99:.0f} | {top:.0f} | {latencies.size}/{expected} |'


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=float, default=6.0)
    parser.add_argument('--rates', default='100,500')
    parser.add_argument('--role', nargs=5, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.role:
        role, variant, rate, count, out = args.role
        if role == 'publisher':
            publisher(variant, float(rate), int(count))
        elif role == 'subscriber':
            subscriber(variant, int(count), out)
        else:
            port_writer(int(out), float(rate), int(count))
        return 0
    os.environ.setdefault('ROS_DOMAIN_ID', str(random.Random(os.getpid()).randint(201, 230)))
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    load_before = os.getloadavg()
    rates = [float(r) for r in args.rates.split(',')]
    rows = []
    for rate in rates:
        expected = int(rate * args.seconds)
        rows.append(row('serial port alone (pty, select + read)', rate, port_run(rate, args.seconds), expected))
        for variant, label in VARIANTS.items():
            rows.append(row(f'one hop: {label}', rate, hop_run(variant, rate, args.seconds), expected))
            print(rows[-1], flush=True)
    write_timed_results(
        'hop', 'The floor under the chain: one rclpy hop, and the serial port alone',
        f'.venv/bin/python -m bench.hop --seconds {args.seconds:g} --rates {args.rates}', load_before, [
            'Hop: stamp just before `publish` in one process -> arrival in the subscription callback of '
            'another (a 12-joint JointState, the contract QoS). Port: the write of a line on a '
            'pseudo-terminal -> the return of the reader\'s read. bench.chain\'s line -> twist crosses the '
            'port and three hops, with the nodes\' work on top.', '',
            '| path | rate | p50 µs | p99 µs | max µs | arrived |', '|---|---|---|---|---|---|', *rows])
    return 0


if __name__ == '__main__':
    sys.exit(main())
