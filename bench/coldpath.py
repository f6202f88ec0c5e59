"""The same work, warm and cold: what one line costs the chain's nodes when lines come back
to back, and when the core idles between them as it does at the chain's rates.

    .venv/bin/python -m bench.coldpath

The gripper_pipeline's three nodes are built in this process (taislab_v8 on a
pseudo-terminal nobody writes to, the analytical estimator, the controller tared and
enabled through its service callbacks), and lines of the recording interT1 are handed to
the driver's link as one read each (`SerialLink._received`, what the reader thread runs
after each read): parse, joint_states, the estimate, contact forces and intent, the twist,
every topic published. CPU per line is the calling thread's CPU time (CLOCK_THREAD_CPUTIME)
spent in those calls only, the median of blocks of lines.

Between lines the thread either sleeps (as the reader does in select at 100 or 500 Hz: the
virtual CPU halts) or spins on the clock (the core kept busy, the same gap). A control row
does the same with work that is not this project's: 100 small numpy operations.

Writes bench/results/coldpath.md.
"""
import argparse
import os
import random
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from .common import write_timed_results

GAPS_MS = (0.0, 2.0, 10.0)
BLOCK = 250


def idle(gap_s: float, spin: bool):
    if not gap_s:
        return
    if spin:
        end = time.perf_counter() + gap_s
        while time.perf_counter() < end:
            pass
    else:
        time.sleep(gap_s)


def cpu_per_call(call, count: int, gap_s: float, spin: bool) -> tuple[float, float]:
    """(median, lowest) over blocks of BLOCK calls of the thread CPU per call [µs]."""
    blocks = []
    for _ in range(max(count // BLOCK, 1)):
        spent = 0
        for _ in range(BLOCK):
            start = time.thread_time_ns()
            call()
            spent += time.thread_time_ns() - start
            idle(gap_s, spin)
        blocks.append(spent / BLOCK / 1e3)
    return float(np.median(blocks)), float(min(blocks))


class PipelineInProcess:
    """The pipeline's nodes, armed; `line()` hands the next line to the driver's link."""

    def __init__(self, tmp: Path):
        import rclpy
        from std_srvs.srv import SetBool, Trigger

        from bench.chain import lines_for
        from compliance_controller.node import ComplianceControllerNode
        from force_estimator.node import ForceEstimatorNode
        from gripper_driver.node import GripperDriverNode
        from phri_live.emulators import PtyPort
        from phri_live.pipeline import connect_in_process

        self.port = PtyPort(tmp / 'ttyCold')
        rclpy.init(args=['--ros-args', '-r', '__ns:=/gripper', '--log-level', 'error',
                         '-p', 'protocol:=taislab_v8', '-p', f'port:={self.port.path}',
                         '-p', 'method:=analytical'])
        self.nodes = [ComplianceControllerNode(), ForceEstimatorNode(), GripperDriverNode()]
        connect_in_process(self.nodes)
        self.controller, estimator, driver = self.nodes
        self.link = driver.backend.link
        self.lines, self.next = lines_for(20000), 0
        for _ in range(300):
            self.line()
        tared = estimator.on_tare(Trigger.Request(), Trigger.Response())
        for _ in range(20):
            self.line()
        enabled = self.controller.on_enable(SetBool.Request(data=True), SetBool.Response())
        if not (tared.success and enabled.success):
            raise RuntimeError(f'could not arm the chain: {tared.message}; {enabled.message}')

    def line(self):
        self.link._received(self.lines[self.next % len(self.lines)], time.time_ns())
        self.next += 1

    def close(self):
        import rclpy
        for node in reversed(self.nodes):
            node.destroy_node()
        rclpy.shutdown()
        self.port.close()


def numpy_control():
    """100 small numpy operations: work of the same grain, none of it this project's."""
    a = np.arange(12.0).reshape(4, 3)
    for _ in range(25):
        b = np.where(a > 3.0, a, 0.0)
        a = np.sqrt(b * b + 1.0)
        a = a / np.linalg.norm(a, axis=-1, keepdims=True)
        a = np.concatenate([a[:2], a[2:]])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--lines', type=int, default=1000, help='lines per row')
    args = parser.parse_args(argv)
    os.environ.setdefault('ROS_DOMAIN_ID', str(random.Random(os.getpid()).randint(201, 230)))
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    started, load_before = time.monotonic(), os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        pipeline = PipelineInProcess(Path(tmp))
        try:
            published, handed = pipeline.controller.published, pipeline.next
            rows = []
            for name, call in (('the pipeline: one line, driver -> estimator -> controller', pipeline.line),
                               ('control: 100 small numpy operations', numpy_control)):
                for gap in GAPS_MS:
                    for spin in ((False,) if not gap else (False, True)):
                        median, low = cpu_per_call(call, args.lines, gap / 1e3, spin)
                        between = 'none (back to back)' if not gap else \
                            f'{gap:g} ms, {"spinning" if spin else "sleeping"}'
                        rows.append(f'| {name} | {between} | {median:.0f} | {low:.0f} |')
                        print(rows[-1], flush=True)
            twists, lines = pipeline.controller.published - published, pipeline.next - handed
        finally:
            pipeline.close()
    text = [
        __doc__.split('\n\n', 2)[2].rsplit('\n\nWrites', 1)[0], '',
        f'{twists} twists came from the {lines} lines handed to the pipeline (one per line).', '',
        '| work | between calls | CPU per call, median µs | lowest block µs |',
        '|---|---|---|---|', *rows, '',
    ]
    write_timed_results('coldpath', 'The same work, warm and cold', f'.venv/bin/python -m bench.coldpath '
                        f'--lines {args.lines}', load_before, text, elapsed=time.monotonic() - started)
    return 0


if __name__ == '__main__':
    sys.exit(main())
