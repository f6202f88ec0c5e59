"""The whole chain, end to end: a line written on a pseudo-terminal -> the twist it gives,
received by a plain rclpy subscriber in another process, in both deployments.

    .venv/bin/python -m bench.chain [--seconds 10] [--rates 100,500] [--deployments three,one]

Deployments: `three` runs gripper_driver, force_estimator (analytical) and
compliance_controller as three processes (a robot PC's bringup); `one` runs
`gripper_pipeline` (the same three nodes in one process). The writer is a process of its
own: real joint angles (the grasp of the recording interT1, played forward and back) as
taislab_v8 lines at the rate, each written at its scheduled time, which it records
(CLOCK_REALTIME, the clock of the stamps) just before the write. Two warm-up seconds of lines
come first, not counted: in them the estimator is tared and the controller enabled through
their services, as a user would (it arms only on clean input flowing); they flow on into the
measured lines without a gap. This process subscribes twist_cmd (RELIABLE, KEEP_LAST 1000)
with an rclpy SingleThreadedExecutor spinning in a thread, and records each twist's arrival.
Which line a twist comes from: `phri_tools.latency`.

CPU: utime + stime of the node processes (/proc/PID/stat) over the writing window, per line
and as a share of one core.

Per-stage breakdown: the same run once more with every node process under
`bench.chain_trace`, which takes CLOCK_REALTIME stamps in the driver's read, around each
publish and at each subscription callback's entry, keyed by the sample's stamp. Those hooks
cost a few µs each, so a breakdown run's total is a little above the plain run's.

Conditions (`--conditions`): `quiet` as above; `load` with one core held by a busy process
(`python -c 'while True: pass'`, started before the nodes, ended after), as a robot PC's
other work would; `stall` the same load, and the estimator (the pipeline, in one process)
stopped with SIGSTOP for `--stall` seconds (0.3) in the middle of the measured lines, then
let go on with SIGCONT: a long pause or a starved core. A stall row counts the controller's
own stop twists (stamped within the stall) as no line's twist, and gives the time from
SIGCONT to the controller following again (its report of `running`, stamped by its clock).
Every row reads the nodes' last /diagnostics: the controller's stops and resumes, the
samples the estimator and the wrenches the controller skipped for a newer one (over the
whole stream, warm-up included).

Baseline: the three processes once more, each spinning a SingleThreadedExecutor with
spin_once(timeout_sec=0.1), as the nodes did before the events executor. Floor: three bare
rclpy nodes (`bench.chain_bare`) passing the same topics with no computation, `rclpy.spin`
each: what a naive rclpy chain costs on this machine before any work is done.

With `--view`: every run also with `gripper_view` beside the chain (its own process, its
Foxglove server on a free port), once with nobody watching and once with a Foxglove client
(a process of its own) subscribed to what the shipped layout shows, in turn with the runs without
it; rows in bench/results/chain_view.md. The view's
own CPU is not in the chain's CPU columns: its column is separate.

Writes bench/results/chain.md (chain_view.md with --view).
"""
import argparse
import json
import math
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

from msg_conventions.stamps import stamp_to_ns
from phri_tools.latency import match_lines, wire_ns

from .common import REPO, write_timed_results

BAUD = 500000                  # taislab_v8's
NODE_MODULES = ('gripper_driver.node', 'force_estimator.node', 'compliance_controller.node')
PIPELINE_MODULE = 'phri_live.pipeline'
WARMUP_S = 2.0
RECORDING_RATE = 100.0         # interT1's joint_states [Hz]
BUSY = [sys.executable, '-c', 'while True: pass']      # one core held
LABELS = {'three': 'three processes', 'one': 'one process (gripper_pipeline)',
          'three+view': 'three processes + gripper_view, a Foxglove client with the layout watching',
          'three+idle': 'three processes + gripper_view, nobody watching',
          'three+lean': 'three processes + gripper_view limb_pose:=false, a Foxglove client with the layout watching',
          'one+idle': 'one process + gripper_view, nobody watching',
          'one+view': 'one process + gripper_view, a Foxglove client watching',
          'baseline': 'three processes, SingleThreadedExecutor spin_once (before)',
          'bare': 'floor: three bare rclpy nodes, no computation (bench.chain_bare)'}
EVENTS = {
    'write': 'line written', 'read': 'driver read returned',
    'js_pub0': 'joint_states publish called', 'js_pub1': 'joint_states publish returned',
    'est_cb': 'estimator callback entered', 'w_pub0': 'interaction_wrench publish called',
    'w_pub1': 'interaction_wrench publish returned', 'ctl_cb': 'controller callback entered',
    't_pub0': 'twist_cmd publish called', 't_pub1': 'twist_cmd publish returned',
    'probe': 'twist received by the subscriber'}


# -- the writer (a process of its own) --------------------------------------------------------

def lines_for(count: int, rate: float = RECORDING_RATE) -> list[bytes]:
    """The recording's grasp, played forward and back (no jump), at its own pace whatever the
    rate: above its 100 Hz a line is the recording interpolated between two of its samples,
    as a faster sensor would sample the same motion (played faster, the forearm's reversals
    would come at a rate the controller rightly takes for its loop ringing). Its first rows
    are one identical line (the open hand), which the frozen-sensor check rightly rejects
    after 0.5 s: they are left out."""
    from phri_live.emulators import v8_degrees_from_bag, v8_line
    degrees = v8_degrees_from_bag(REPO / 'bags' / 'real' / 'interT1')
    lines = [v8_line(row) for row in degrees]
    grasp = degrees[next(i for i, line in enumerate(lines) if line != lines[0]):]
    cycle = np.concatenate([grasp, grasp[-2:0:-1]])
    at = np.arange(count) * (RECORDING_RATE / rate)
    low = np.floor(at).astype(int)
    frac = (at - low)[:, None]
    rows = cycle[low % len(cycle)] * (1.0 - frac) + cycle[(low + 1) % len(cycle)] * frac
    return [v8_line(row) for row in rows]


def writer(master_fd: int, rate: float, count: int, out: str):
    """Line i at start + i / rate; its CLOCK_REALTIME just before the write saved to `out`."""
    lines = lines_for(count, rate)
    sent = np.zeros(count, dtype=np.int64)
    period = 1e9 / rate
    start = time.monotonic_ns() + 20_000_000
    print('writing', flush=True)       # its start-up (a bag read) can take seconds on a loaded machine
    for i, line in enumerate(lines):
        deadline = start + int(i * period)
        while (delay := deadline - time.monotonic_ns()) > 0:
            time.sleep(delay / 1e9 if delay > 300_000 else 0)
        sent[i] = time.time_ns()
        os.write(master_fd, line)
    np.save(out, sent)


def start_writer(master_fd: int, rate: float, count: int, out: Path) -> subprocess.Popen:
    writer = subprocess.Popen([sys.executable, '-m', 'bench.chain', '--writer', str(master_fd), '--rate', str(rate),
                               '--count', str(count), '--out', str(out)], pass_fds=[master_fd], cwd=REPO,
                              stdout=subprocess.PIPE, text=True)
    writer.stdout.readline()            # the first line is 20 ms away
    return writer


# -- the deployments --------------------------------------------------------------------------

def cpu_seconds(pid: int) -> float:
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def node_commands(deployment: str, port: str, traced: Path | None) -> list[list[str]]:
    driver = ['-p', 'protocol:=taislab_v8', '-p', f'port:={port}']
    estimator = ['-p', 'method:=analytical']
    controller = ['-p', 'require_enabling_device:=false']    # the chain's latency, not the device

    def command(module, extra):
        if traced or deployment == 'baseline':
            prefix = [sys.executable, '-m', 'bench.chain_trace', str(traced / module) if traced else '',
                      'single' if deployment == 'baseline' else 'events', module]
        else:
            prefix = [sys.executable, '-m', module]
        return prefix + ['--ros-args', '-r', '__ns:=/gripper', '--log-level', 'warn', *extra]
    if deployment == 'one':
        return [command(PIPELINE_MODULE, driver + estimator + controller)]
    if deployment == 'bare':
        return [[sys.executable, '-m', 'bench.chain_bare', role, *([port] if role == 'reader' else []),
                 '--ros-args', '-r', '__ns:=/gripper'] for role in ('reader', 'relay', 'controller')]
    return [command(m, extra) for m, extra in zip(NODE_MODULES, (driver, estimator, controller))]


class Viewer:
    """gripper_view beside the chain, and a Foxglove WebSocket client (a process of its own, as
    a viewer would be) subscribed to what the shipped layout shows, reading every message."""

    def __init__(self, env: dict, tmp: Path, watch: bool = True, limb_pose: bool = True):
        import socket
        with socket.socket() as s:
            s.bind(('127.0.0.1', 0))
            port = self.port = s.getsockname()[1]
        self.count_file = tmp / 'watched'
        self.proc = subprocess.Popen([sys.executable, '-m', 'gripper_view.node', '--ros-args', '-r', '__ns:=/gripper',
                                      '--log-level', 'warn', '-p', f'foxglove_port:={port}',
                                      '-p', f'limb_pose:={str(limb_pose).lower()}'],
                                     cwd=REPO, env=env, stdout=subprocess.DEVNULL)
        # the client stands for the Foxglove app, on another computer as a rule: here it yields the CPU
        self.client = subprocess.Popen(['nice', '-n', '19', sys.executable, '-m', 'bench.chain', '--watch', str(port),
                                        '--out', str(self.count_file)], cwd=REPO, env=env) if watch else None

    def wait_watching(self, timeout: float) -> bool:
        """The client got its first message; without a client, the view's server is up."""
        deadline = time.monotonic() + timeout
        if self.client is None:
            import socket
            while time.monotonic() < deadline:
                try:
                    socket.create_connection(('127.0.0.1', self.port), timeout=1).close()
                    return True
                except OSError:
                    time.sleep(0.05)
            return False
        while time.monotonic() < deadline:
            if self.count_file.exists():
                return True
            time.sleep(0.05)
        return False

    def received(self) -> int:
        return int(self.count_file.read_text() or 0) if self.count_file.exists() else 0

    def close(self) -> int:
        procs = [p for p in (self.client, self.proc) if p is not None]
        for proc in procs:
            proc.send_signal(signal.SIGINT)
        for proc in procs:
            try:
                proc.wait(15)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        return self.proc.returncode


def layout_topics() -> set[str]:
    """The topics the shipped Foxglove layout shows (what the app subscribes to with it)."""
    found = set()

    def walk(node):
        if isinstance(node, dict):
            for value in node.values():
                walk(value)
            found.update(k for k in node if k.startswith('/'))
        elif isinstance(node, list):
            for value in node:
                walk(value)
        elif isinstance(node, str) and node.startswith('/'):
            found.add(node.split('.')[0])
    walk(json.loads((REPO / 'config' / 'foxglove' / 'phri_gripper.json').read_text()))
    return found | {'/gripper/view/transforms'}      # the URDF layer's links are placed by these


def watch(port: int, out: str):
    """The client: subscribe to the channels of the shipped layout's topics, count the
    messages until Ctrl-C; `out` appears at the first message and holds the count at the end."""
    from websockets.sync.client import connect
    received, deadline, shown = 0, time.monotonic() + 30, layout_topics()
    try:
        while True:
            try:
                with connect(f'ws://127.0.0.1:{port}', subprotocols=['foxglove.sdk.v1'], proxy=None) as ws:
                    subscribed = set()
                    for frame in ws:
                        if isinstance(frame, bytes):
                            received += 1
                            if received == 1:
                                Path(out).write_text('1')
                            continue
                        message = json.loads(frame)
                        if message.get('op') == 'advertise':
                            new = [c['id'] for c in message['channels']
                                   if c['id'] not in subscribed and c['topic'] in shown]
                            subscribed.update(new)
                            ws.send(json.dumps({'op': 'subscribe',
                                                'subscriptions': [{'id': c, 'channelId': c} for c in new]}))
            except OSError:            # the server is not up yet
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.2)
    except KeyboardInterrupt:
        Path(out).write_text(str(received))


class Chain:
    """The node processes of one deployment, and the subscriber here."""

    def __init__(self, deployment: str, port: str, traced: Path | None = None):
        import rclpy
        deployment, _, view = deployment.partition('+')
        self.view = bool(view)
        self.armed = deployment != 'bare'    # the bare floor has no services and no rules
        from geometry_msgs.msg import TwistStamped
        from rclpy.executors import SingleThreadedExecutor

        from msg_conventions.ros import contract_qos
        env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get('PYTHONPATH', '')]))
        self.procs = [subprocess.Popen(cmd, cwd=REPO, env=env, stdout=subprocess.DEVNULL)
                      for cmd in node_commands(deployment, port, traced)]
        self.viewer = Viewer(env, Path(port).parent, watch=view != 'idle', limb_pose=view != 'lean') \
            if self.view else None
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('chain_bench', namespace='/gripper', context=self.context)
        self.arrivals: list[tuple[int, int]] = []      # (arrival ns, stamp ns)
        qos = contract_qos()
        qos.depth = 1000
        self.twist_sub = self.node.create_subscription(TwistStamped, 'twist_cmd', self.on_twist, qos)
        from diagnostic_msgs.msg import DiagnosticArray
        self.reports: list[tuple[int, int, str, dict]] = []    # (receipt ns, stamp ns, task, values)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self.on_diagnostics, 10)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.spinner = threading.Thread(target=self._spin, daemon=True)
        self.spinner.start()

    def _spin(self):
        try:
            self.executor.spin()
        except Exception:     # the context shut down under it at close()
            pass

    def on_twist(self, msg):
        now = time.time_ns()
        self.arrivals.append((now, stamp_to_ns(msg.header.stamp)))

    def on_diagnostics(self, array):
        stamp = stamp_to_ns(array.header.stamp)
        for status in array.status:
            task = status.name.rsplit(': ', 1)[-1]
            self.reports.append((time.time_ns(), stamp, task, {kv.key: kv.value for kv in status.values}))

    def reports_before(self, end_ns: int) -> dict[str, dict]:
        """Each node's last report received before `end_ns` (CLOCK_REALTIME). The controller reports
        every change of state at once, so its stops and resumes up to `end` are all in it;
        the skipped counts are as of its last periodic report (1 s)."""
        return {task: values for t, _, task, values in list(self.reports) if t < end_ns}

    def running_again(self, after_ns: int) -> int | None:
        """The controller's clock when it reported running first after `after_ns` (it reports
        every change of state at once)."""
        stamps = [stamp for _, stamp, task, values in list(self.reports)
                  if task == 'compliance' and stamp > after_ns and values.get('state') == 'running']
        return min(stamps, default=None)

    def wait_ready(self, timeout: float = 30.0):
        """Discovery done: the controller's services are up and its twist_cmd is matched here
        (and the view's client gets messages: the view's start-up is over)."""
        if self.viewer and not self.viewer.wait_watching(timeout):
            raise RuntimeError('the Foxglove client got no message from gripper_view')
        from std_srvs.srv import SetBool, Trigger
        self.enable_client = self.node.create_client(SetBool, 'compliance_controller/enable')
        self.tare_client = self.node.create_client(Trigger, 'force_estimator/tare')
        for client in (self.enable_client, self.tare_client) if self.armed else ():
            if not client.wait_for_service(timeout_sec=timeout):
                raise RuntimeError(f'{client.srv_name} did not come up')
        deadline = time.monotonic() + timeout
        while self.twist_sub.get_publisher_count() == 0:
            if time.monotonic() > deadline:
                raise RuntimeError('twist_cmd was not discovered')
            time.sleep(0.01)

    def call_until_accepted(self, client, request, timeout: float) -> str:
        """Call until the answer is success (~/tare needs a still grasp, ~/enable clean input
        inside the deadbands, docs/safety.md); the last refusal if it never is."""
        deadline = time.monotonic() + timeout
        reason = 'no answer'
        while time.monotonic() < deadline:
            future = client.call_async(request)
            while not future.done() and time.monotonic() < deadline:
                time.sleep(0.002)
            if future.done() and future.result().success:
                return ''
            reason = future.result().message if future.done() else 'no answer'
            time.sleep(0.02)
        return reason

    def arm(self, timeout: float) -> int:
        """Tare on a still moment of the grasp, then enable, as a user would; the
        CLOCK_REALTIME when the controller was enabled."""
        from std_srvs.srv import SetBool, Trigger
        if not self.armed:
            return time.time_ns()
        deadline = time.monotonic() + timeout
        steps = ((self.tare_client, Trigger.Request()), (self.enable_client, SetBool.Request(data=True)))
        for client, request in steps:
            refused = self.call_until_accepted(client, request, deadline - time.monotonic())
            if refused:
                raise RuntimeError(f'{client.srv_name}: {refused}')
        return time.time_ns()

    def cpu(self) -> list[float]:
        return [cpu_seconds(p.pid) for p in self.procs]

    def view_cpu(self) -> float:
        return cpu_seconds(self.viewer.proc.pid) if self.viewer else 0.0

    def close(self) -> list[int]:
        import rclpy
        if self.viewer:
            self.viewer.close()
            self.watched = self.viewer.received()
        for proc in self.procs:
            proc.send_signal(signal.SIGINT)
        codes = []
        for proc in self.procs:
            try:
                codes.append(proc.wait(15))
            except subprocess.TimeoutExpired:
                proc.kill()
                codes.append(proc.wait())
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
        self.spinner.join(timeout=5)
        return codes


def one_run(deployment: str, rate: float, seconds: float, traced: Path | None = None,
            condition: str = 'quiet', stall: float = 0.3) -> dict:
    """One writer streams warm-up and measured lines without a gap (a gap of more than the
    controller's max_input_age would stop it); the controller is enabled during the warm-up."""
    from phri_live.emulators import PtyPort
    count, warm = int(rate * seconds), int(rate * WARMUP_S)
    busy = subprocess.Popen(BUSY) if condition in ('load', 'stall') else None
    stalled = (0, 0)
    with tempfile.TemporaryDirectory() as tmp:
        port = PtyPort(Path(tmp) / 'ttyChain')
        os.set_blocking(port.master, True)
        chain, lines = Chain(deployment, str(port.path), traced), None
        try:
            chain.wait_ready()
            out = Path(tmp) / 'sent.npy'
            lines = start_writer(port.master, rate, warm + count, out)
            started = time.monotonic()
            enabled_ns = chain.arm(timeout=WARMUP_S)
            cpu0, wall0, view0 = chain.cpu(), time.monotonic(), chain.view_cpu()
            if condition == 'stall':
                time.sleep(max(0.0, started + WARMUP_S + seconds / 2 - time.monotonic()))
                stalled = stall_process(chain.procs[1 if deployment != 'one' else 0], stall)
            if lines.wait() != 0:
                raise RuntimeError('the writer failed')
            wall1, sent_all = time.monotonic(), np.load(out)
            if enabled_ns > sent_all[warm]:
                raise RuntimeError('the controller was enabled after the measured lines began')
            end = time.monotonic() + 2.0
            while time.monotonic() < end and (not chain.arrivals or
                                              chain.arrivals[-1][1] < sent_all[-1] - 50_000_000):
                time.sleep(0.05)
            time.sleep(0.2)
            cpu1, view1 = chain.cpu(), chain.view_cpu()
            arrivals = np.array(sorted(chain.arrivals, key=lambda a: a[1]), dtype=np.int64).reshape(-1, 2)
            # before the stop the stream's end brings: max_input_age (0.1 s) after the last line
            reports = chain.reports_before(int(sent_all[-1]) + 90_000_000)
            resumed_ns = chain.running_again(stalled[0]) if condition == 'stall' else None
        finally:
            if lines is not None and lines.poll() is None:     # a failed run: the writer would block
                lines.kill()
                lines.wait()
            codes = chain.close()
            watched = getattr(chain, 'watched', 0)
            port.close()
            if busy is not None:
                busy.kill()
                busy.wait()
    sent = sent_all[warm:]
    wire = wire_ns([len(line) for line in lines_for(warm + count, rate)[warm:]], BAUD)
    # the one explicit stop of a stale input is stamped when sent, well after the last sample
    arrivals = arrivals[arrivals[:, 1] <= sent[-1] + 20_000_000]
    resume_ms = math.nan if resumed_ns is None else (resumed_ns - stalled[1]) / 1e6
    if condition == 'stall':
        # the controller's stop ramp, stamped by its clock within the stall: no line's twist
        arrivals = arrivals[(arrivals[:, 1] <= stalled[0]) | (arrivals[:, 1] >= stalled[1])]
    index = match_lines(sent, wire, arrivals[:, 1])
    ok = index >= 0
    gave = np.zeros(count, bool)
    gave[index[ok]] = True
    cpu = np.subtract(cpu1, cpu0)
    return dict(deployment=deployment, rate=rate, lines=count, twists=int(ok.sum()),
                lines_with_twist=int(gave.sum()), latency_ms=(arrivals[ok, 0] - sent[index[ok]]) / 1e6,
                achieved_rate=(count - 1) / ((sent[-1] - sent[0]) / 1e9),
                cpu_s=float(cpu.sum()), cpu_by_process=cpu.tolist(), wall_s=wall1 - wall0,
                cpu_lines=rate * (wall1 - wall0), view_cpu_s=view1 - view0, watched=watched,
                exit_codes=codes, sent=sent, stamps=arrivals[ok, 1], arrival_ns=arrivals[ok, 0],
                line_index=index[ok], condition=condition, stall=stall, resume_ms=resume_ms,
                **diagnosed(reports))


def stall_process(proc: subprocess.Popen, seconds: float) -> tuple[int, int]:
    """SIGSTOP `proc` for `seconds`, then SIGCONT; CLOCK_REALTIME of the two."""
    proc.send_signal(signal.SIGSTOP)
    stopped = time.time_ns()
    time.sleep(seconds)
    proc.send_signal(signal.SIGCONT)
    return stopped, time.time_ns()


def diagnosed(reports: dict) -> dict:
    """The controller's stops and resumes, what the estimator and the controller skipped."""
    ctl, est = reports.get('compliance', {}), reports.get('estimation', {})
    total = lambda values, prefix: sum(int(v) for k, v in values.items() if k.startswith(prefix))  # noqa: E731
    stops = {k[len('stops_'):]: int(v) for k, v in ctl.items() if k.startswith('stops_') and int(v)}
    return dict(stops=stops, resumed=total(ctl, 'resumed_'), state=ctl.get('state', '?'),
                skipped=(int(est.get('samples_skipped_behind', 0)), int(ctl.get('wrenches_skipped_behind', 0))))


# -- per-stage breakdown ----------------------------------------------------------------------

def stage_table(run: dict, trace_dir: Path) -> list[str]:
    """Consecutive stages between the events every sample went through, in time order."""
    events: dict[str, dict[int, int]] = {}
    for path in trace_dir.glob('*.json'):
        for name, pairs in json.loads(path.read_text()).items():
            events.setdefault(name, {}).update({int(k): int(v) for k, v in pairs})
    stamps = run['stamps'].tolist()
    events['write'] = dict(zip(stamps, run['sent'][run['line_index']].tolist()))
    events['probe'] = dict(zip(stamps, run['arrival_ns'].tolist()))
    common = sorted(set.intersection(*(set(e) for e in events.values())))
    if not common:
        return ['(no sample went through every traced event)']
    times = {name: np.array([e[s] for s in common], dtype=np.int64) for name, e in events.items()}
    order = sorted(times, key=lambda name: np.median(times[name] - times['write']))
    rows = []
    for a, b in zip(order, order[1:]):
        d = (times[b] - times[a]) / 1e3
        rows.append(f'| {EVENTS.get(a, a)} -> {EVENTS.get(b, b)} | {np.percentile(d, 50):.0f} | '
                    f'{np.percentile(d, 99):.0f} | {d.max():.0f} | {d.mean():.0f} |')
    total = (times['probe'] - times['write']) / 1e3
    rows.append(f'| total (these {len(common)} samples) | {np.percentile(total, 50):.0f} | '
                f'{np.percentile(total, 99):.0f} | {total.max():.0f} | {total.mean():.0f} |')
    return ['| stage | p50 µs | p99 µs | max µs | mean µs |', '|---|---|---|---|---|', *rows]


def run_or_failure(deployment: str, rate: float, seconds: float, **kwargs) -> dict:
    """one_run, or what stopped it (on a loaded machine the controller may refuse to arm:
    its input arrives stale): a row that says so instead of the end of the benchmark."""
    try:
        return one_run(deployment, rate, seconds, **kwargs)
    except RuntimeError as exc:
        return dict(deployment=deployment, rate=rate, condition=kwargs.get('condition', 'quiet'),
                    stall=kwargs.get('stall', 0.0), failed=str(exc))


def traced_run(deployment: str, rate: float, seconds: float) -> tuple[dict, list[str]]:
    with tempfile.TemporaryDirectory() as tmp:
        run = run_or_failure(deployment, rate, seconds, traced=Path(tmp))
        return run, ['(the run failed)'] if 'failed' in run else stage_table(run, Path(tmp))


# -- report -----------------------------------------------------------------------------------

HEADER = ['| deployment | condition | rate (achieved) | p50 ms | p99 ms | max ms | lines that gave a twist | '
          'CPU per line | CPU, share of one core | stops (resumed) | skipped: estimator / controller | '
          'following again after the stall | exit codes |',
          '|---|---|---|---|---|---|---|---|---|---|---|---|---|']


def condition_label(run: dict) -> str:
    return {'quiet': 'quiet', 'load': 'one core busy',
            'stall': f'one core busy, estimator stopped {run["stall"]:g} s'}[run['condition']]


def summary_row(run: dict) -> str:
    if 'failed' in run:
        return (f'| {LABELS[run["deployment"]]} | {condition_label(run)} | {run["rate"]:g} Hz | '
                f'failed: {run["failed"]} |' + ' |' * 9)
    lat = run['latency_ms']
    if not len(lat):      # no twist came (e.g. the controller stopped on a stale wrench)
        lat = np.array([np.nan])
    share = 100.0 * run['lines_with_twist'] / run['lines']
    per_line = run['cpu_s'] / run['cpu_lines'] * 1e6
    split = ''
    if len(run['cpu_by_process']) > 1:
        split = ' (' + ' + '.join(f'{c / run["cpu_lines"] * 1e6:.0f}' for c in run['cpu_by_process']) + ')'
    if run['deployment'] == 'bare':
        stops = skipped = '—'
    else:
        causes = ', '.join(f'{n} {cause}' for cause, n in run['stops'].items())
        stops = f'{sum(run["stops"].values())} ({run["resumed"]}){": " + causes if causes else ""}; {run["state"]}'
        skipped = ' / '.join(map(str, run['skipped']))
    resume = '—' if run['condition'] != 'stall' else f'{run["resume_ms"]:.0f} ms'
    return (f'| {LABELS[run["deployment"]]} | {condition_label(run)} | {run["rate"]:g} Hz '
            f'({run["achieved_rate"]:.0f}) | '
            f'{np.percentile(lat, 50):.2f} | {np.percentile(lat, 99):.2f} | {lat.max():.2f} | '
            f'{run["lines_with_twist"]}/{run["lines"]} ({share:.2f} %) | {per_line:.0f} µs{split} | '
            f'{100 * run["cpu_s"] / run["wall_s"]:.0f} % | {stops} | {skipped} | {resume} | '
            f'{",".join(map(str, run["exit_codes"]))} |')


VIEW_HEADER = [HEADER[0] + ' gripper_view CPU, share of one core | messages the client got |',
               HEADER[1] + '---|---|']


def view_row(run: dict) -> str:
    share = 100 * run['view_cpu_s'] / run['wall_s']
    if '+' not in run['deployment']:
        return summary_row(run) + ' – | – |'
    watched = '–' if run['deployment'].endswith('+idle') else run['watched']
    return summary_row(run) + f' {share:.0f} % | {watched} |'


def view_comparison(args, rates: list[float], deployments: list[str]) -> int:
    """Each run without the view, with it idle and with a client watching, in turn, `--repeats`
    times: chain_view.md."""
    started, load_before = time.monotonic(), os.getloadavg()
    runs, again, failed = [], 0, []
    for _ in range(args.repeats):
        for d in deployments:
            for r in rates:
                for variant in (d, f'{d}+idle', f'{d}+view', f'{d}+lean'):
                    for attempt in range(3):       # a run that could not arm in its warm-up is run again
                        try:
                            runs.append(one_run(variant, r, args.seconds))
                            break
                        except RuntimeError as exc:
                            again += 1
                            print(f'{variant} {r:g} Hz: {exc}; again', flush=True)
                    else:
                        failed.append(f'{LABELS[variant]}, {r:g} Hz')
                        continue
                    print(view_row(runs[-1]), flush=True)
    runs.sort(key=lambda run: (run['deployment'].partition('+')[0], run['rate'], run['deployment']))
    command = (f'.venv/bin/python -m bench.chain --view --repeats {args.repeats} --warmup {args.warmup:g} '
               f'--seconds {args.seconds:g} '
               f'--rates {args.rates} --deployments {args.deployments}')
    text = [
        'The chain as in chain.md (gripper_driver (serial) -> force_estimator (analytical) -> '
        'compliance_controller, taislab_v8 lines of interT1 on a pseudo-terminal), each run without gripper_view, '
        'with it beside the chain and nobody watching (its Foxglove server on, no client, no markers subscriber), '
        'and with a Foxglove WebSocket client (a process of its own) subscribed to what the shipped layout shows '
        '(markers, robot_description, the transforms, both wrenches, grip_cmd, twist_cmd, /diagnostics), and '
        'the same with the view\'s limb_pose:=false (the estimator then fits no forearm pose), '
        'in turn, so the load of the machine falls on all alike. The chain\'s CPU columns are its node '
        'processes; the view\'s CPU is its own column. '
        f'{args.seconds:g} s per run after {args.warmup:g} warm-up seconds; {again} runs that could not tare and '
        'enable in their warm-up were run again' + (f' (three times in vain, no row: {"; ".join(failed)})'
                                                     if failed else '') + '.', '',
        *VIEW_HEADER, *map(view_row, runs), '']
    write_timed_results('chain_view', 'The chain with and without gripper_view watching it', command,
                        load_before, text, elapsed=time.monotonic() - started)
    return 0


def main(argv=None) -> int:
    global WARMUP_S          # --warmup sets it for the runs (--view only)
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=float, default=10.0)
    parser.add_argument('--rates', default='100,500')
    parser.add_argument('--deployments', default='three,one')
    parser.add_argument('--conditions', default='quiet,load,stall',
                        help='quiet; load: one core held by a busy process; stall: load and the estimator stopped')
    parser.add_argument('--stall', type=float, default=0.3, help='seconds the estimator is stopped (SIGSTOP)')
    parser.add_argument('--no-stages', action='store_true', help='skip the per-stage breakdown runs')
    parser.add_argument('--no-baseline', action='store_true',
                        help='skip the SingleThreadedExecutor runs (the nodes before, and the bare floor)')
    parser.add_argument('--view', action='store_true',
                        help='each run without and with gripper_view and a Foxglove client (chain_view.md)')
    parser.add_argument('--repeats', type=int, default=1, help='--view: how many times each pair runs')
    parser.add_argument('--warmup', type=float, default=WARMUP_S,
                        help='--view: warm-up seconds to tare and enable in (a loaded machine needs more)')
    parser.add_argument('--writer', type=int, help=argparse.SUPPRESS)
    parser.add_argument('--watch', type=int, help=argparse.SUPPRESS)
    parser.add_argument('--rate', type=float, help=argparse.SUPPRESS)
    parser.add_argument('--count', type=int, help=argparse.SUPPRESS)
    parser.add_argument('--out', help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.watch is not None:
        watch(args.watch, args.out)
        return 0
    if args.writer is not None:
        writer(args.writer, args.rate, args.count, args.out)
        return 0
    os.environ.setdefault('ROS_DOMAIN_ID', str(random.Random(os.getpid()).randint(201, 230)))
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    started, load_before = time.monotonic(), os.getloadavg()
    rates = [float(r) for r in args.rates.split(',')]
    deployments = args.deployments.split(',')
    if args.view:
        WARMUP_S = args.warmup
        return view_comparison(args, rates, deployments)
    conditions = args.conditions.split(',')
    runs = [run_or_failure(d, r, args.seconds, condition=c, stall=args.stall)
            for c in conditions for d in deployments for r in rates]
    for run in runs:
        print(summary_row(run), flush=True)
    baseline = [] if args.no_baseline else [run_or_failure(d, r, args.seconds)
                                            for d in ('baseline', 'bare') for r in rates]
    stages = [] if args.no_stages else [traced_run(d, r, args.seconds) for d in deployments for r in rates]
    command = f'.venv/bin/python -m bench.chain --seconds {args.seconds:g} --rates {args.rates} ' \
              f'--deployments {args.deployments} --conditions {args.conditions} --stall {args.stall:g}' + \
              (' --no-stages' if args.no_stages else '') + (' --no-baseline' if args.no_baseline else '')
    text = [
        'taislab_v8 lines (the recording interT1) written on a pseudo-terminal by a writer process at '
        'the rate; gripper_driver (serial) -> force_estimator (analytical) -> compliance_controller '
        '(enabled); a plain rclpy subscriber in the benchmark process stamps each twist_cmd on arrival. '
        f'{args.seconds:g} s per run after two warm-up seconds. Latency = arrival - the write of the line the '
        'twist comes from. CPU per line: node processes only (three processes: driver + estimator + '
        'controller). Conditions: quiet; one core busy (a `while True: pass` process); the same with the '
        f'estimator (in one process: the pipeline) stopped by SIGSTOP for {args.stall:g} s in the middle of the '
        'measured lines, then SIGCONT. Stops (resumed): the controller\'s stops by cause over the whole stream, '
        'how many of them resumed within resume_window, and its state at the end. Skipped: the samples the '
        'estimator and the wrenches the controller passed over for a newer one (whole stream, warm-up '
        'included). Following again: SIGCONT -> the controller reports running again (by its clock).', '',
        *HEADER, *map(summary_row, runs + baseline), '',
    ]
    if stages:
        text += ['## Where the time goes (runs with time stamps taken inside the nodes)', '']
        for run, table in stages:
            text += [f'### {LABELS[run["deployment"]]}, {run["rate"]:g} Hz', '', *HEADER, summary_row(run), '',
                     *table, '']
    write_timed_results('chain', 'The chain end to end: line written on the serial port -> twist received',
                        command, load_before, text, elapsed=time.monotonic() - started)
    return 0


if __name__ == '__main__':
    sys.exit(main())
