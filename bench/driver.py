"""Driver benchmark: parser throughput, and latency from a line written on a pseudo-terminal
to joint_states received by another process, at 500 Hz (five times the real firmware).

    .venv/bin/python -m bench.driver [--rate 500] [--seconds 10]

Writes bench/results/driver.md. The writer is its own process (it writes line i with
θ2 of finger 1 = i / 100 degrees and records the CLOCK_MONOTONIC time just before the
write); the driver node is another; this process subscribes and records the receive time.
"""
import argparse
import os
import platform
import random
import subprocess
import sys
import tempfile
import threading
import time
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from gripper_driver.protocols import make_protocol
from gripper_driver.protocols.framed import FINGER, RawSample, encode_sample
from phri_live.emulators import PtyPort, v8_degrees_from_bag, v8_line

from .common import REPO
from .common import RESULTS as RESULTS_DIR

RESULTS = RESULTS_DIR / 'driver.md'


def throughput(data: bytes, protocol: str, chunk: int = 4096, repeat: int = 3):
    best = None
    for _ in range(repeat):
        parser = make_protocol(protocol, 4).parser()
        n = 0
        start = time.perf_counter()
        for i in range(0, len(data), chunk):
            n += len(parser.feed(data[i:i + chunk]))
        elapsed = time.perf_counter() - start
        best = elapsed if best is None else min(best, elapsed)
    return n / best, len(data) / best / 1e6


def parser_figures():
    lines = [v8_line(row) for row in v8_degrees_from_bag(REPO / 'bags/real/interT2')]
    v8_rate, v8_mb = throughput(b''.join(lines), 'taislab_v8')
    rng = np.random.default_rng(0)
    frames = []
    for seq in range(20000):
        fingers = np.zeros(4, dtype=FINGER)
        for name in FINGER.names:
            fingers[name] = rng.integers(-30000, 30000, size=4)
        frames.append(encode_sample(RawSample(seq % 65536, 2, 0, seq * 2000, fingers)))
    frame_rate, frame_mb = throughput(b''.join(frames), 'phri_frame_v1')
    return [('taislab_v8 lines (real recording interT2)', len(lines), v8_rate, v8_mb),
            ('phri_frame_v1 SAMPLE frames, 4 fingers', len(frames), frame_rate, frame_mb)]


def driver_cost(n: int = 5000):
    """CPU time the driver spends per sample, in one process: parse one V8 line, build and
    publish joint_states (no subscriber, so no DDS delivery): µs per sample."""
    import rclpy

    from gripper_driver.backend import Sample
    from gripper_driver.node import GripperDriverNode
    rclpy.init(args=['bench', '--ros-args', '-p', 'port:=/nonexistent/bench', '--log-level', 'fatal'])
    node = GripperDriverNode()
    parser = make_protocol('taislab_v8', 4).parser()
    parser.feed(b'\n')
    lines = [v8_line(row) for row in v8_degrees_from_bag(REPO / 'bags/real/interT2')[:n]]
    costs = np.zeros(len(lines))
    try:
        for i, line in enumerate(lines):
            start = time.perf_counter_ns()
            (decoded,) = parser.feed(line)
            node.on_sample(Sample(time.time_ns(), decoded.joints, None, None, decoded.device_time))
            costs[i] = (time.perf_counter_ns() - start) / 1e3
    finally:
        node.destroy_node()          # stops the backend first
        rclpy.try_shutdown()
    return costs


def writer(master_fd: int, rate: float, count: int, out: str):
    """Child process: line i every 1/rate s, its send time saved to `out`."""
    base = np.full(12, 20.0)
    sent = np.zeros((count, 2), dtype=np.int64)     # CLOCK_MONOTONIC, CLOCK_REALTIME
    period = 1e9 / rate
    start = time.monotonic_ns() + 10_000_000
    for i in range(count):
        deadline = start + int(i * period)
        while (delay := deadline - time.monotonic_ns()) > 0:
            time.sleep(delay / 1e9 if delay > 200_000 else 0)
        base[0] = i / 100.0
        line = v8_line(base)
        sent[i] = time.monotonic_ns(), time.time_ns()
        os.write(master_fd, line)
    np.save(out, sent)


def latency_figures(rate: float, seconds: float, depth: int):
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import JointState

    from msg_conventions.ros import contract_qos, stamp_to_ns
    from test.support.rosutil import NodeProcess

    count = int(rate * seconds)
    with tempfile.TemporaryDirectory() as tmp:
        port = PtyPort(Path(tmp) / 'ttyBench')
        received = {}
        rclpy.init()
        node = rclpy.create_node('driver_bench', namespace='/gripper')

        def on_joint_state(msg):
            now = time.monotonic_ns()
            stamp = stamp_to_ns(msg.header.stamp)
            received.setdefault(int(round(np.degrees(msg.position[2]) * 100)), (now, stamp))

        qos = contract_qos()
        qos.depth = depth
        node.create_subscription(JointState, 'joint_states', on_joint_state, qos)
        published = []     # the driver's own count, to tell its losses from DDS's

        def on_diagnostics(msg):
            for status in msg.status:
                for kv in status.values:
                    if kv.key == 'samples_published':
                        published.append(int(kv.value))

        node.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, 10)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        spinner = threading.Thread(target=executor.spin, daemon=True)
        spinner.start()
        driver = NodeProcess('gripper_driver.node', {'protocol': 'taislab_v8', 'port': str(port.path)})
        try:
            if not driver.wait_for_output('opened', 20):
                raise RuntimeError(f'driver did not open the port:\n{driver.text()}')
            time.sleep(1.0)     # discovery between the driver and this subscriber
            out = Path(tmp) / 'sent.npy'
            os.set_blocking(port.master, True)
            child = subprocess.run(
                [sys.executable, '-m', 'bench.driver', '--writer', str(port.master), '--rate', str(rate),
                 '--count', str(count), '--out', str(out)], pass_fds=[port.master], cwd=REPO, check=True)
            del child
            time.sleep(1.5)      # the driver's next diagnostics report
            sent = np.load(out)
        finally:
            driver.stop()
            executor.shutdown()
            node.destroy_node()
            rclpy.try_shutdown()
            port.close()
    # line 0 may be the partial first line the driver discards at start: count from line 1
    indices = np.arange(1, count)
    got = np.array([i in received for i in indices])
    ok = indices[got]
    latency = np.array([received[i][0] - sent[i, 0] for i in ok]) / 1e3   # µs
    # The driver stamps a sample with its read time minus the line's wire time at 500000
    # baud (10 bits a byte); adding that back splits the latency at the driver's read.
    wire_ns = np.array([len(v8_line(np.r_[i / 100.0, np.full(11, 20.0)])) * 20_000 for i in ok])
    to_read = (np.array([received[i][1] for i in ok]) + wire_ns - sent[ok, 1]) / 1e3
    achieved = (count - 1) / ((sent[-1, 0] - sent[1, 0]) / 1e9)
    return dict(sent=len(indices), received=int(got.sum()), lost=int((~got).sum()),
                published=published[-1] if published else -1,
                achieved_rate=achieved, total=latency, to_read=to_read, after_read=latency - to_read)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--rate', type=float, default=500.0)
    parser.add_argument('--seconds', type=float, default=10.0)
    parser.add_argument('--depths', default='10,1000',
                        help='subscriber KEEP_LAST depths to measure with (the contract publishes with 10)')
    parser.add_argument('--writer', type=int, help=argparse.SUPPRESS)
    parser.add_argument('--count', type=int, help=argparse.SUPPRESS)
    parser.add_argument('--out', help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.writer is not None:
        writer(args.writer, args.rate, args.count, args.out)
        return 0
    # a DDS domain of its own, on this machine only, so no other node's joint_states mix in
    os.environ.setdefault('ROS_DOMAIN_ID', str(random.Random(os.getpid()).randint(201, 230)))
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    parsers = parser_figures()
    costs = driver_cost()
    runs = [(int(d), latency_figures(args.rate, args.seconds, int(d))) for d in args.depths.split(',')]
    command = (f'.venv/bin/python -m bench.driver --rate {args.rate:g} --seconds {args.seconds:g} '
               f'--depths {args.depths}')
    text = [
        '# gripper_driver benchmark', '',
        f'Command: `{command}`  ',
        f'Machine: {platform.node()}, {os.cpu_count()} cores, {platform.processor() or platform.machine()}, '
        f'Python {platform.python_version()}  ',
        f'Date: {datetime.now(timezone.utc):%Y-%m-%d %H:%M UTC}', '',
        '## Parser throughput (one core, 4 KiB chunks, best of 3)', '',
        '| input | samples | samples/s | MB/s |', '|---|---|---|---|',
        *[f'| {name} | {n} | {r:,.0f} | {mb:.1f} |' for name, n, r, mb in parsers], '',
        '## Driver CPU per sample (parse a V8 line, build and publish joint_states, one process)', '',
        '| samples | p50 | p99 | max |', '|---|---|---|---|',
        f'| {len(costs)} | {np.percentile(costs, 50):.0f} µs | {np.percentile(costs, 99):.0f} µs | '
        f'{costs.max():.0f} µs |', '',
        '## Latency: line written on the pty -> joint_states received in another process', '',
        f'taislab_v8 lines at {args.rate:g} Hz for {args.seconds:g} s; writer, driver node and subscriber '
        'are three processes; the driver publishes RELIABLE KEEP_LAST 10 (the contract), Fast DDS; '
        'the subscriber (rclpy SingleThreadedExecutor) uses the depth given.', '',
    ]
    for depth, lat in runs:
        text += [
            f'### Subscriber KEEP_LAST {depth}', '',
            f'Lines {lat["sent"]} (after the first; achieved {lat["achieved_rate"]:.0f} Hz), received '
            f'{lat["received"]}, lost {lat["lost"]}; the driver published {lat["published"]} '
            '(its own count, from /diagnostics).', '',
            '| stage | p50 | p99 | max | mean |', '|---|---|---|---|---|',
            *[f'| {name} | {np.percentile(v, 50):.0f} µs | {np.percentile(v, 99):.0f} µs | {v.max():.0f} µs | '
              f'{v.mean():.0f} µs |' for name, v in (
                  ('write -> subscriber callback (total)', lat['total']),
                  ('write -> driver read (pty, reader thread)', lat['to_read']),
                  ('driver read -> subscriber callback (parse, publish, DDS, executor)', lat['after_read']))],
            '']
    text += [
        f'Load average at the end: {" ".join(f"{x:.2f}" for x in os.getloadavg())} '
        '(other work shares the machine).', '',
    ]
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text('\n'.join(text))
    print('\n'.join(text))
    return 0


if __name__ == '__main__':
    sys.exit(main())
