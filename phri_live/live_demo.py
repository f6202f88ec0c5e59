"""`phri demo` (live): the whole chain on DDS, closed through a simulated person and arm.

A simulated gripper (the grasp simulator, `gripper_driver.sim`) holds a simulated person's
forearm and speaks the taislab_v8 firmware's protocol on a pseudo-terminal, as the real
gripper does on its USB port. `gripper_driver` reads it, `force_estimator` runs the shipped
hybrid model, `compliance_controller` turns the wrench into twist commands: three node
processes (or `--pipeline`: the one `gripper_pipeline` process), started as a user would,
the controller enabled through its ~/enable service. A simulated arm integrates every twist
it receives into the gripper's pose, which moves the forearm, so the person's force answers
the arm: a closed loop, live, at the firmware's 100 Hz.

The person (a spring-damper arm of their own, as in the closed-loop test): holds still,
pushes the forearm sideways (a target 4 cm away), twists it (a target 0.3 rad away), then
lets go (stops pulling) and releases the enabling device (`EnablingDevice`, held from the
enable on): the arm ramps to a stop and no law command follows. The summary gives the
estimate against the simulator's truth, the arm's travel, and the latency from each line
written on the port to the twist it gave, received here; its last line starts with
`chain:`. The plot shows true and estimated force and torque, the twist commands (with the
time the enabling device was held) and the arm's displacement.
"""
import math
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from msg_conventions import names
from msg_conventions.share import share_path
from msg_conventions.stamps import stamp_to_ns
from phri_tools.latency import match_lines, wire_ns

from .emulators import EnablingDevice, PtyPort, v8_degrees, v8_line

RATE_HZ = 100.0                      # the taislab_v8 firmware's
V8_BAUD = 500000
GRIPPER = 'taislab_4f_compliant'
MODEL = f'{GRIPPER}_hybrid.npz'
# The person's arm (the closed-loop test's): lateral spring-damper [N/m, N·s/m], yaw [N·m/rad, N·m·s/rad].
LATERAL_STIFFNESS, LATERAL_DAMPING = 200.0, 10.0
YAW_STIFFNESS, YAW_DAMPING = 1.0, 0.2
# (start [s], phase, lateral target [m], yaw target [rad]); None: where the arm is (let go)
SCRIPT = ((0.0, 'hold', 0.0, 0.0), (1.0, 'push', 0.04, 0.0), (4.0, 'twist', 0.04, 0.3),
          (10.0, 'let go', None, None))
DURATION = 12.0
RELEASE_AT = SCRIPT[-1][0]           # [s] the person lets go and releases the enabling device


class PersonAndArm:
    """The arm's planar pose (x [m], yaw [rad]) from the twists, and the person's targets.

    The person's springs live in the simulator (`hold_stiffness`), pulling the forearm
    toward the target, that is toward -offset of the gripper from it; their dampers act on
    the arm's motion, which the forearm follows."""

    def __init__(self):
        self.x = self.yaw = self.vx = self.wz = 0.0
        self.target = np.zeros(2)
        self.phase = SCRIPT[0][1]

    def follow_script(self, t: float):
        start, phase, x_t, yaw_t = [row for row in SCRIPT if row[0] <= t][-1]
        if phase != self.phase:
            self.phase = phase
            self.target = (np.array([self.x, self.yaw]) if x_t is None else np.array([x_t, yaw_t]))

    def offset(self) -> np.ndarray:
        return np.array([self.x - self.target[0], 0.0, self.yaw - self.target[1]])

    def damping_wrench(self) -> np.ndarray:
        if self.phase == 'let go':
            return np.zeros(3)
        return np.array([-LATERAL_DAMPING * self.vx * math.cos(self.yaw), 0.0, -YAW_DAMPING * self.wz])

    def hold(self, twist, dt: float):
        """The arm holds twist [vx, vy, vz, wx, wy, wz] (gripper frame) for dt seconds."""
        self.vx = math.cos(self.yaw) * twist[0] - math.sin(self.yaw) * twist[1]
        self.wz = twist[5]
        self.x += self.vx * dt
        self.yaw += self.wz * dt


class SimulatedGripper:
    """The grasp simulator behind a taislab_v8 serial port, stepped in real time with the arm.

    Line k goes out at k / RATE_HZ after the start; its write time (CLOCK_REALTIME, the
    clock of the stamps) is kept to measure the latency. Commands from the driver close or
    open the simulated grasp; all-zero PWM (the driver's relax) opens it."""

    def __init__(self, port: PtyPort, latest_twist, release_device=lambda: None):
        from gripper_driver.sim import GraspSimulator, Realism
        from gripper_model.description import load_description
        self.port = port
        self.latest_twist = latest_twist
        self.sim = GraspSimulator(load_description(GRIPPER), 'hold', seed=3, realism=Realism.full(),
                                  rate_hz=RATE_HZ,
                                  hold_stiffness=(LATERAL_STIFFNESS, LATERAL_STIFFNESS, YAW_STIFFNESS))
        self.arm = PersonAndArm()
        # t, write ns, line bytes, true Fx Fz Tz, x, yaw, vx, wz, in the script; from begin() on
        self.rows: list[tuple] = []
        self.script_start: int | None = None   # the step the person's script starts at (begin())
        self.commands: list[bytes] = []
        self.failures = 0
        self.released_at = math.inf          # [s] of the script: the enabling device released
        self.release_device = release_device
        self._step = 0
        self.recording = False
        self._pending = b''
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name='simulated gripper', daemon=True)

    def start(self):
        self._thread.start()

    def begin(self):
        """The person's script starts now; the lines from here on are the demo's."""
        self.script_start = self._step
        self.recording = True

    def finish(self):
        """The script is over: the lines from here on are not the demo's."""
        self.recording = False

    def stop(self):
        self._stop.set()
        self._thread.join(timeout=5)

    def _run(self):
        from gripper_driver.sim import SimulationError
        period = 1.0 / RATE_HZ
        start = time.monotonic()
        k = self._step = 0
        while not self._stop.is_set():
            t = k * period
            arm = self.arm
            arm.hold(self.latest_twist(), period)
            begun = self.script_start is not None
            if begun:
                arm.follow_script(t - self.script_start * period)
                if t - self.script_start * period >= RELEASE_AT and self.released_at == math.inf:
                    self.released_at = t - self.script_start * period    # by the script's clock
                    self.release_device()
            try:
                s = self.sim.step(t, human_wrench=arm.damping_wrench(), gripper_pose_offset=arm.offset())
            except SimulationError:
                self.failures += 1
            else:
                line = v8_line(v8_degrees(s.joints[None])[0])
                sent = time.time_ns()
                if self.port.write(line) and begun:
                    self.rows.append((t - self.script_start * period, sent, len(line), *s.true_wrench,
                                      arm.x, arm.yaw, arm.vx, arm.wz, self.recording))
            self._read_commands()
            k = self._step = k + 1
            delay = start + k * period - time.monotonic()
            if delay > 0:
                self._stop.wait(delay)

    def _read_commands(self):
        self._pending += self.port.read()
        while b'\n' in self._pending:
            line, _, self._pending = self._pending.partition(b'\n')
            self.commands.append(line + b'\n')
            try:
                pwm = [int(v) for v in line.split(b',')]
            except ValueError:
                continue
            if any(pwm):
                self.sim.grip(sum(pwm) > 0)
            else:
                self.sim.grip(False)          # relaxed servos: the grasp lets the forearm go


def _node_commands(port: str, pipeline: bool) -> list[list[str]]:
    model = str(share_path('models', MODEL))
    ros = ['--ros-args', '-r', f'__ns:={names.NAMESPACE}', '--log-level', 'warn']
    driver = ['-p', 'protocol:=taislab_v8', '-p', f'port:={port}', '-p', f'gripper:={GRIPPER}']
    estimator = ['-p', 'method:=hybrid', '-p', f'model_path:={model}', '-p', f'gripper:={GRIPPER}']
    if pipeline:
        return [[sys.executable, '-m', 'phri_live.pipeline', *ros, *driver, *estimator]]
    return [[sys.executable, '-m', 'gripper_driver.node', *ros, *driver],
            [sys.executable, '-m', 'force_estimator.node', *ros, *estimator],
            [sys.executable, '-m', 'compliance_controller.node', *ros]]


class Operator:
    """This process's ROS side: the twists and wrenches it receives, the services it calls."""

    def __init__(self):
        import rclpy
        from geometry_msgs.msg import TwistStamped, WrenchStamped
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions

        from msg_conventions.ros import contract_qos
        self.context = rclpy.Context()
        # Ctrl-C stays Python's KeyboardInterrupt: the demo then stops the chain and ends
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node('phri_demo', namespace=names.NAMESPACE, context=self.context)
        qos = contract_qos()
        qos.depth = 1000
        self.twists: list[tuple] = []        # arrival ns, stamp ns, vx, wz
        self.wrenches: list[tuple] = []      # stamp ns, Fx, Fz, Tz
        self._latest = np.zeros(6)
        self.subscriptions = [
            self.node.create_subscription(TwistStamped, names.TWIST_CMD, self.on_twist, qos),
            self.node.create_subscription(WrenchStamped, names.INTERACTION_WRENCH, self.on_wrench, qos)]
        self.device = EnablingDevice(self.node)       # the person's, by the gripper
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._spinner = threading.Thread(target=self._spin, daemon=True)
        self._spinner.start()

    def _spin(self):
        try:
            self.executor.spin()
        except Exception:      # the context shut down under it at close()
            pass

    def on_twist(self, msg):
        now = time.time_ns()
        t = msg.twist
        self._latest = np.array([t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z])
        self.twists.append((now, stamp_to_ns(msg.header.stamp), t.linear.x, t.angular.z))

    def on_wrench(self, msg):
        w = msg.wrench
        self.wrenches.append((stamp_to_ns(msg.header.stamp),
                              w.force.x, w.force.z, w.torque.z))

    def latest_twist(self) -> np.ndarray:
        return self._latest

    def wait_for_wrenches(self, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while not self.wrenches and time.monotonic() < deadline:
            time.sleep(0.05)
        return bool(self.wrenches)

    def call_until(self, srv_type, name: str, request, timeout: float):
        """Call a service until it succeeds (a tare needs a still grasp, an enable a clean
        input inside the deadbands: docs/safety.md); the last response either way."""
        deadline = time.monotonic() + timeout
        response = self.call(srv_type, name, request)
        while not response.success and time.monotonic() < deadline:
            time.sleep(0.2)
            response = self.call(srv_type, name, request)
        return response

    def wait_for_chain(self, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if all(s.get_publisher_count() > 0 for s in self.subscriptions):
                return True
            time.sleep(0.05)
        return False

    def call(self, srv_type, service: str, request, timeout: float = 20.0):
        client = self.node.create_client(srv_type, service)
        if not client.wait_for_service(timeout_sec=timeout):
            raise RuntimeError(f'{service} did not come up within {timeout:g} s')
        future = client.call_async(request)
        deadline = time.monotonic() + timeout
        while not future.done() and time.monotonic() < deadline:
            time.sleep(0.01)
        if not future.done():
            raise RuntimeError(f'{service} did not answer')
        return future.result()

    def close(self):
        import rclpy
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
        self._spinner.join(timeout=5)


def _stop(procs, interrupted: bool) -> list[int]:
    """Ctrl-C every node. After a Ctrl-C in the terminal they have had theirs already: a
    second one would cut their clean-up short, so they get time to end on their own first."""
    if interrupted:
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline and any(p.poll() is None for p in procs):
            time.sleep(0.05)
    for proc in procs:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
    codes = []
    for proc in procs:
        try:
            codes.append(proc.wait(15))
        except subprocess.TimeoutExpired:
            proc.kill()
            codes.append(proc.wait())
    return codes


def run_live(args) -> int:
    from std_srvs.srv import SetBool, Trigger
    deployment = 'gripper_pipeline (one process)' if args.pipeline else 'three processes'
    print(f'demo: the live chain, {deployment}: simulated taislab_v8 gripper at {RATE_HZ:g} Hz -> '
          f'gripper_driver -> force_estimator (hybrid, {MODEL}) -> compliance_controller -> simulated arm; '
          f'ROS_DOMAIN_ID={os.environ.get("ROS_DOMAIN_ID", "0")}', flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        port = PtyPort(Path(tmp) / 'ttyGripper')
        procs = [subprocess.Popen(cmd) for cmd in _node_commands(str(port.path), args.pipeline)]
        operator = Operator()
        gripper = SimulatedGripper(port, operator.latest_twist, operator.device.release)
        interrupted, failure = False, ''
        try:
            if not operator.wait_for_chain(30):
                raise RuntimeError('the chain did not come up within 30 s')
            gripper.start()
            if not operator.wait_for_wrenches(30):
                raise RuntimeError('no interaction wrench came within 30 s of the first line')
            # as a user would: close the grasp, zero the estimate with the forearm at rest, enable
            grip = operator.call(SetBool, 'gripper_driver/grip', SetBool.Request(data=True))
            time.sleep(0.5)
            tare = operator.call_until(Trigger, 'force_estimator/tare', Trigger.Request(), 10)
            operator.device.press()
            enable = operator.call_until(SetBool, 'compliance_controller/enable', SetBool.Request(data=True), 10)
            print(f'~/grip true: {grip.message}; ~/tare: {tare.message}; ~/enable true: {enable.message}',
                  flush=True)
            gripper.begin()
            started = time.monotonic()
            while time.monotonic() - started < args.seconds:
                time.sleep(0.1)
            gripper.finish()
            time.sleep(0.5)          # the last lines' twists arrive
        except KeyboardInterrupt:
            interrupted = True
        except RuntimeError as exc:
            failure = str(exc)
        finally:
            codes = _stop(procs, interrupted)
            time.sleep(0.2)              # the driver's last command (relax) reaches the device
            gripper.stop()
            operator.close()
            port.close()
    relaxed = bool(gripper.commands) and gripper.commands[-1] == b'0,0,0,0\n'
    print(f'nodes exited with {",".join(map(str, codes))}; servos relaxed at the end: '
          f'{"yes" if relaxed else "no"}', flush=True)
    if failure:
        print(f'demo: {failure}', file=sys.stderr)
        return 1
    if interrupted:
        print('interrupted')
        return 0
    return _report(args, gripper, operator, codes, relaxed)


def _report(args, gripper, operator, codes, relaxed) -> int:
    from phri_tools.metrics import format_table, wrench_metrics
    # every line written since the script began takes part in the matching (a twist of a
    # line after the script's end must not be given to the last line of the script)
    sent = np.array([r[1] for r in gripper.rows], dtype=np.int64)
    wire = wire_ns([r[2] for r in gripper.rows], V8_BAUD)
    in_script = np.array([r[10] for r in gripper.rows], dtype=bool)
    rows = np.array(gripper.rows, dtype=float)[in_script]
    t, truth, pose = rows[:, 0], rows[:, 3:6], rows[:, 6:8]
    twists = np.array(sorted(operator.twists, key=lambda r: r[1]), dtype=float).reshape(-1, 4)
    tw_index = match_lines(sent, wire, twists[:, 1].astype(np.int64))
    ok = (tw_index >= 0) & (tw_index < len(rows))
    latency = (twists[ok, 0] - sent[tw_index[ok]]) / 1e6
    wrenches = np.array(sorted(operator.wrenches), dtype=float).reshape(-1, 4)
    w_index = match_lines(sent, wire, wrenches[:, 0].astype(np.int64))
    w_ok = (w_index >= 0) & (w_index < len(rows))
    estimate = np.full((len(rows), 3), np.nan)
    estimate[w_index[w_ok]] = wrenches[w_ok, 1:]
    command = np.full((len(rows), 2), np.nan)
    command[tw_index[ok]] = twists[ok, 2:]
    enabled = t >= SCRIPT[1][0]          # the person starts pushing: the loop is closed by then
    held = t < gripper.released_at
    print(f'{len(rows)} lines written in {t[-1]:.1f} s, {int(np.isfinite(estimate[:, 0]).sum())} wrenches '
          f'and {int(ok.sum())} twists received; simulator steps without equilibrium: {gripper.failures}')
    print('estimate (hybrid, the node) against the simulator\'s truth, from the first push on:')
    print(format_table([('force_estimator node', wrench_metrics(estimate[enabled], truth[enabled]))]))
    travel, turn = np.abs(pose[:, 0]).max(), np.abs(pose[:, 1]).max()
    print(f'arm: {100 * pose[-1, 0]:+.1f} cm and {pose[-1, 1]:+.2f} rad at the end (furthest {100 * travel:.1f} cm, '
          f'{turn:.2f} rad); the person pulled to 4.0 cm and 0.30 rad')
    peak_v, peak_w = np.nanmax(np.abs(command[:, 0])), np.nanmax(np.abs(command[:, 1]))
    print(f'twist commands: peak |vx| {peak_v:.3f} m/s, peak |wz| {peak_w:.3f} rad/s')
    followed_after = int(np.isfinite(command[~held, 0]).sum())
    print(f'enabling device: held from the enable, released at {gripper.released_at:.2f} s; law commands '
          f'after the release: {followed_after}; the last twist: {twists[-1, 2]:+.3f} m/s, '
          f'{twists[-1, 3]:+.3f} rad/s')
    p50, p99 = np.percentile(latency, [50, 99])
    print(f'latency, line written -> twist received: p50 {p50:.2f} ms, p99 {p99:.2f} ms, max {latency.max():.2f} ms')
    plot_live(args.plot, t, truth, estimate, command, pose, gripper.released_at)
    print(f'plot: {Path(args.plot).resolve()}')
    print(f'chain: line -> twist p50 {p50:.2f} ms, p99 {p99:.2f} ms ({int(ok.sum())} twists for {len(rows)} lines); '
          f'arm moved {100 * travel:.1f} cm, turned {turn:.2f} rad; twist peak {peak_v:.3f} m/s, {peak_w:.3f} rad/s')
    # every line came back as a twist while the device was held, none after its release
    good = all(c == 0 for c in codes) and relaxed and ok.sum() >= 0.99 * held.sum() and followed_after == 0
    stopped = not np.any(twists[-1, 2:]) if gripper.released_at < t[-1] else True
    good = good and stopped
    return 0 if good else 1


def plot_live(path, t, truth, estimate, command, pose, released_at=math.inf):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(4, 1, figsize=(10, 9), sharex=True)
    panels = ((axes[0], 'force x [N]', [(truth[:, 0], 'true', 'k'), (estimate[:, 0], 'estimated (hybrid)', 'C1')]),
              (axes[1], 'torque z [N·m]', [(truth[:, 2], 'true', 'k'), (estimate[:, 2], 'estimated (hybrid)', 'C1')]),
              (axes[2], 'twist command', [(command[:, 0], 'vx [m/s]', 'C0'), (command[:, 1], 'wz [rad/s]', 'C3')]),
              (axes[3], 'arm displacement', [(100 * pose[:, 0], 'x [cm]', 'C0'), (pose[:, 1], 'yaw [rad]', 'C3')]))
    for ax, label, lines in panels:
        for values, name, color in lines:
            ax.plot(t, values, color=color, label=name, lw=1.2)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(loc='upper right', fontsize=8)
    axes[2].axvspan(t[0], min(released_at, t[-1]), color='C2', alpha=0.12, lw=0,
                    label='enabling device held')
    axes[2].legend(loc='upper right', fontsize=8)
    for start, phase, *_ in SCRIPT:
        for ax in axes:
            ax.axvline(start, color='0.7', lw=0.8)
        axes[0].annotate(phase, (start, 1.0), xycoords=('data', 'axes fraction'), xytext=(3, -12),
                         textcoords='offset points', fontsize=9)
    axes[-1].set_xlabel('time [s]')
    fig.suptitle('live closed loop: the person pushes, twists and lets go; the arm follows')
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
