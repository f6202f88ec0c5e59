"""Fault injection into the live nodes: each fault of docs/safety.md, its reaction time.

The compliance_controller runs in its own process on the defaults; this process is the
estimator (interaction_wrench at 100 Hz, stamped now) and the arm (it records twist_cmd).
For each fault: arm the controller as a person would (a quiet stream, ~/enable), push with
for 0.5 s at 0.08 m/s (PUSH), inject the fault, and record, from the moment of injection: the
first stop twist (stamped by the node, not a wrench's), the zero twist, how many law
commands still followed, whether anything came after the zero, and the stop reason the
controller reports. The frozen sensor goes through a force_estimator process: this process
publishes joint_states of a grasp that moves, then stays bit-identical. The clock steps go
to a controller under use_sim_time, whose /clock this process steps (the system clock of a
shared machine is not a test's to step); the system-clock case is the supervisor's, with
exact clocks, in test_controller_safety.

Hand guiding: this process holds the enabling device (pressed from each arming on), and is
the arm: it integrates every twist through a first-order lag of the controller's
arm_tracking_lag (the velocity interface the controller's tolerances assume) and publishes
the gripper's pose on arm_pose at 100 Hz. Its faults: the device released or silent, the
protective stop, a Servo halt and a decelerate, the arm blocked, moving on its own, its pose
gone stale (a controller with require_arm_feedback), and the travel bound reached on the
measured pose. `ARM` is the hook for a physics arm (arm_sim): a class with the same
`step`/`pose` as `LagArm` measures the same rows on it.

    python -m bench.faults      -> bench/results/faults.md
"""
import os
import subprocess
import sys
import threading
import time

import numpy as np

from compliance_controller.law import ComplianceParams
from compliance_controller.safety import ARM_TRACKING_LAG, ENABLE_MIN_ACCEPTED
from msg_conventions.frozen import FROZEN_AFTER
from msg_conventions.stamps import stamp_to_ns

from .common import REPO, write_results

PERIOD = 0.01
GAIN, TORQUE_GAIN = ComplianceParams().gain[0], ComplianceParams().gain[2]
PUSH = 0.08 / GAIN   # [N]: the push that commands 0.08 m/s at the default gain
REPEATS = 3


def start(module, *params):
    env = dict(os.environ, PYTHONPATH=str(REPO), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    args = [sys.executable, '-m', module, '--ros-args', '-r', '__ns:=/gripper']
    for p in params:
        args += ['-p', p]
    return subprocess.Popen(args, cwd=REPO, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


class LagArm:
    """The arm's velocity interface: the commanded (vx, vz, wz) through a first-order lag,
    integrated in the turning gripper frame (base frame = the gripper frame at the start).
    `blocked` holds it still; `drift` [m/s] moves it along x by itself; `scale` of the
    commanded speed."""

    def __init__(self, lag=ARM_TRACKING_LAG):
        self.lag, self.scale = lag, 1.0
        self.position, self.yaw, self.velocity = np.array([0.4, 0.0, 0.5]), 0.0, np.zeros(3)
        self.blocked, self.drift = False, 0.0

    def step(self, command, dt):
        if self.blocked:
            self.velocity = np.zeros(3)
        else:
            self.velocity = self.velocity + (self.scale * command - self.velocity) * (1.0 - np.exp(-dt / self.lag))
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        vx, vz, wz = self.velocity
        self.position = self.position + np.array([c * vx + self.drift, s * vx, vz]) * dt
        self.yaw += wz * dt

    def pose(self):
        return self.position.copy(), (0.0, 0.0, float(np.sin(self.yaw / 2)), float(np.cos(self.yaw / 2)))


ARM = LagArm
ARM_SIM_LAG = 0.01        # [s] arm_sim's own lag behind a step's command (bench.arm_sim)


class Bench:
    def __init__(self, sim_time=False, own_arm=True):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import PoseStamped, TwistStamped, WrenchStamped
        from rclpy.executors import SingleThreadedExecutor
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Bool, Int8
        from std_srvs.srv import SetBool

        from msg_conventions import names
        from msg_conventions.ros import contract_qos
        from phri_live.emulators import EnablingDevice
        self.rclpy, self.names, self.SetBool = rclpy, names, SetBool
        self.WrenchStamped, self.TwistStamped, self.JointState, self.Clock = (
            WrenchStamped, TwistStamped, JointState, Clock)
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('fault_bench', namespace='/gripper', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.twists = []          # (monotonic receipt, msg)
        self.status = {}
        self.lock = threading.Lock()
        qos = contract_qos()
        self.publisher = self.node.create_publisher(WrenchStamped, names.INTERACTION_WRENCH, qos)
        self.joints = self.node.create_publisher(JointState, names.JOINT_STATES, qos)
        self.clock = self.node.create_publisher(Clock, '/clock', 10)
        self.node.create_subscription(TwistStamped, names.TWIST_CMD, self._on_twist, qos)
        self.node.create_subscription(DiagnosticArray, names.DIAGNOSTICS, self._on_diag, 10)
        self.enable_client = self.node.create_client(SetBool, 'compliance_controller/enable')
        self.device = EnablingDevice(self.node)
        self.Bool, self.Int8, self.PoseStamped = Bool, Int8, PoseStamped
        self.protective_stop = self.node.create_publisher(Bool, names.PROTECTIVE_STOP, qos)
        self.servo_status = self.node.create_publisher(Int8, names.SERVO_STATUS, qos)
        self.robot, self.arm_publishing, self.latest = ARM(), True, np.zeros(3)
        self.arm_track = []       # (monotonic, position) of every pose published, or heard
        if own_arm:
            self.arm_pose = self.node.create_publisher(PoseStamped, names.ARM_POSE, qos)
            self.node.create_timer(0.01, self._arm_tick)
        else:                     # another process is the arm (arm_sim): its poses are recorded
            self.node.create_subscription(PoseStamped, names.ARM_POSE, self._on_pose, qos)
        self.sim_ns = 1_000 * 10**9 if sim_time else None
        threading.Thread(target=self.executor.spin, daemon=True).start()

    def _on_twist(self, msg):
        with self.lock:
            self.twists.append((time.monotonic(), msg))
        t = msg.twist
        self.latest = np.array([t.linear.x, t.linear.z, t.angular.z])

    def _on_pose(self, msg):
        p = msg.pose.position
        self.arm_track.append((time.monotonic(), np.array([p.x, p.y, p.z])))

    def _arm_tick(self):
        now = time.monotonic()      # the arm moves in real time, however late the timer runs
        self.robot.step(self.latest, now - getattr(self, '_arm_last', now))
        self._arm_last = now
        if not self.arm_publishing:
            return
        position, q = self.robot.pose()
        msg = self.PoseStamped()
        msg.header.stamp, msg.header.frame_id = self.stamp(time.time_ns()), 'panda_link0'
        p, o = msg.pose.position, msg.pose.orientation
        p.x, p.y, p.z = map(float, position)
        o.x, o.y, o.z, o.w = q
        self.arm_pose.publish(msg)
        self.arm_track.append((time.monotonic(), position))

    def _on_diag(self, msg):
        for s in msg.status:
            if s.name.endswith('compliance'):
                self.status = {kv.key: kv.value for kv in s.values}

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)

    def now_ns(self):
        if self.sim_ns is None:
            return time.time_ns()
        self.sim_ns += int(PERIOD * 1e9)
        self.clock.publish(self.Clock(clock=self.stamp(self.sim_ns)))
        return self.sim_ns

    def stamp(self, ns):
        from msg_conventions.ros import ns_to_stamp
        return ns_to_stamp(ns)

    def wrench(self, stamp_ns, frame='gripper_link', fx=0.0, fy=0.0, tx=0.0, tz=0.0, publisher=None):
        msg = self.WrenchStamped()
        msg.header.stamp, msg.header.frame_id = self.stamp(stamp_ns), frame
        msg.wrench.force.x, msg.wrench.force.y, msg.wrench.torque.x = float(fx), float(fy), float(tx)
        msg.wrench.torque.z = float(tz)
        (publisher or self.publisher).publish(msg)

    def stream(self, n, **components):
        for _ in range(n):
            self.wrench(self.now_ns(), **components)
            time.sleep(PERIOD)

    def wait_ready(self):
        assert self.enable_client.wait_for_service(timeout_sec=30.0), 'the controller did not come up'
        while self.publisher.get_subscription_count() == 0 or self.device.publisher.get_subscription_count() == 0:
            time.sleep(0.01)

    def enable(self, on):
        future = self.enable_client.call_async(self.SetBool.Request(data=on))
        while not future.done():
            time.sleep(0.001)
        return future.result()

    def arm(self):
        self.device.press()
        for _ in range(100):
            self.stream(ENABLE_MIN_ACCEPTED)
            if self.enable(True).success:
                return
        raise RuntimeError('the controller never armed')

    def since(self, mark):
        with self.lock:
            return list(self.twists[mark:])


def reaction(bench, mark, injected, settle=0.6, own_zero=False):
    """(first stop twist, zero twist [ms after injection], law commands after it, twists after
    the zero) from the twists received since `mark`. `own_zero`: only a zero of the node's own
    counts (the law commands zero itself when the arm is commanded still)."""
    from compliance_controller.node import twist_vector
    time.sleep(settle)
    received = bench.since(mark)
    sent_ns = bench.injected_ns
    stops = [(t, m) for t, m in received if stamp_to_ns(m.header.stamp) not in bench.sent]
    zeros = [i for i, (t, m) in enumerate(received) if not np.any(twist_vector(m))
             and not (own_zero and stamp_to_ns(m.header.stamp) in bench.sent)]
    followed = sum(1 for t, m in received if stamp_to_ns(m.header.stamp) in bench.sent
                   and stamp_to_ns(m.header.stamp) >= sent_ns)
    first_stop = (stops[0][0] - injected) * 1e3 if stops else float('nan')
    zero_at = (received[zeros[0]][0] - injected) * 1e3 if zeros else float('nan')
    after_zero = len(received) - zeros[0] - 1 if zeros else -1
    return first_stop, zero_at, followed, after_zero


def run_controller_faults():
    proc = start('compliance_controller.node', 'diagnostics_period:=0.2')
    bench = Bench()
    rows = []
    try:
        bench.wait_ready()
        faults = {
            'input stops (estimator dead)': lambda: None,
            'frame_id some_other_frame': lambda: bench.wrench(time.time_ns(), 'some_other_frame', fx=PUSH),
            'stamp 1 s old': lambda: bench.wrench(time.time_ns() - 10**9, fx=PUSH),
            'stamp 1 s ahead': lambda: bench.wrench(time.time_ns() + 10**9, fx=PUSH),
            'stamp repeated': lambda: bench.wrench(bench.last_ns, fx=PUSH),
            'Fx 10 N with Fy 500 N': lambda: bench.wrench(time.time_ns(), fx=10.0, fy=500.0),
            'Tx 3 N m (law ignores it)': lambda: bench.wrench(time.time_ns(), fx=PUSH, tx=3.0),
            'NaN in Fy': lambda: bench.wrench(time.time_ns(), fx=PUSH, fy=float('nan')),
            'second wrench publisher': lambda: bench.intrude(bench.WrenchStamped, bench.names.INTERACTION_WRENCH),
            'second twist publisher': lambda: bench.intrude(bench.TwistStamped, bench.names.TWIST_CMD),
            '~/enable false': lambda: bench.enable(False),
        }
        for name, inject in faults.items():
            results = []
            for _ in range(REPEATS):
                # the estimator goes on with good wrenches: none may be followed (after stale
                # input they would be, within resume_window: bench.chain measures that)
                keep = name not in ('input stops (estimator dead)', 'stamp 1 s old')
                results.append(push_and_inject(bench, inject, PUSH, keep))
                bench.remove_intruder()
                bench.enable(False)
                time.sleep(0.3)
            rows.append((name, results))
    finally:
        bench.close()
        proc.terminate()
        proc.wait(10)
    return rows


def push_and_inject(bench, inject, push, keep=True):
    """Armed, 0.5 s of `push` [N], the fault, 0.3 s more of it (keep); the reaction."""
    bench.arm()
    bench.sent = set()
    for _ in range(50):
        ns = time.time_ns()
        bench.sent.add(ns)
        bench.last_ns = ns
        bench.wrench(ns, fx=push)
        time.sleep(PERIOD)
    mark = len(bench.twists)
    bench.injected_ns = time.time_ns()
    injected = time.monotonic()
    inject()
    for _ in range(30 if keep else 0):
        ns = time.time_ns()
        bench.sent.add(ns)
        bench.wrench(ns, fx=push)
        time.sleep(PERIOD)
    return reaction(bench, mark, injected, own_zero=push == 0.0) + (bench.status.get('stop_reason', '?'),)


def run_guiding_faults():
    """The hand-guiding inputs, into a controller with require_arm_feedback."""
    proc = start('compliance_controller.node', 'diagnostics_period:=0.2', 'require_arm_feedback:=true')
    bench = Bench()
    b = bench
    rows = []
    faults = {   # name: (inject, undo, push [N])
        'enabling device released': (b.device.release, b.device.press, PUSH),
        'enabling device silent (its publisher stops)': (b.device.timer.cancel, b.device.timer.reset, PUSH),
        'protective_stop true': (lambda: b.protective_stop.publish(b.Bool(data=True)),
                                 lambda: b.protective_stop.publish(b.Bool(data=False)), PUSH),
        'Servo halt (5, collision)': (lambda: b.servo_status.publish(b.Int8(data=5)),
                                      lambda: b.servo_status.publish(b.Int8(data=0)), PUSH),
        'arm blocked': (lambda: setattr(b.robot, 'blocked', True), lambda: setattr(b.robot, 'blocked', False),
                        PUSH),
        'arm moving on its own (2 cm/s, commanded still)': (lambda: setattr(b.robot, 'drift', 0.02),
                                                             lambda: setattr(b.robot, 'drift', 0.0), 0.0),
        'arm pose stale (require_arm_feedback)': (lambda: setattr(b, 'arm_publishing', False),
                                                  lambda: setattr(b, 'arm_publishing', True), PUSH),
    }
    try:
        bench.wait_ready()
        while bench.arm_pose.get_subscription_count() == 0 or bench.device.publisher.get_subscription_count() == 0:
            time.sleep(0.01)
        for name, (inject, undo, push) in faults.items():
            results = []
            for _ in range(REPEATS):
                results.append(push_and_inject(bench, inject, push))
                undo()
                time.sleep(0.2)
                bench.enable(False)
                time.sleep(0.3)
            rows.append((name, results))
        decelerate = [servo_decelerate(bench) for _ in range(REPEATS)]
    finally:
        bench.close()
        proc.terminate()
        proc.wait(10)
    return rows, decelerate


def servo_decelerate(bench):
    """Servo's decelerate code at 0.04 m/s, then the 0.08 m/s push: (speed at the code, the
    highest law command after it [m/s], the highest once the code is 0 again)."""
    from compliance_controller.node import twist_vector
    bench.arm()
    bench.stream(50, fx=0.04 / GAIN)
    bench.servo_status.publish(bench.Int8(data=1))
    bench.stream(10, fx=0.04 / GAIN)
    at_code = twist_vector(bench.twists[-1][1])[0]
    mark = len(bench.twists)
    bench.stream(50, fx=PUSH)
    during = max((twist_vector(m)[0] for _, m in bench.since(mark)), default=float('nan'))
    bench.servo_status.publish(bench.Int8(data=0))
    mark = len(bench.twists)
    bench.stream(50, fx=PUSH)
    after = max((twist_vector(m)[0] for _, m in bench.since(mark)), default=float('nan'))
    if np.isnan(during) or np.isnan(after):
        print(f'servo decelerate: stopped ({bench.status.get("stop_reason")})', flush=True)
    bench.enable(False)
    time.sleep(0.3)
    return at_code, during, after


def run_measured_travel():
    """max_travel 50 mm, an arm 5 % faster than commanded: where it stops on its pose."""
    from compliance_controller.node import twist_vector
    bound = 0.05
    proc = start('compliance_controller.node', 'diagnostics_period:=0.2', 'require_arm_feedback:=true',
                 f'max_travel:={bound}')
    bench = Bench()
    bench.robot.scale = 1.05
    results = []
    try:
        bench.wait_ready()
        while bench.arm_pose.get_subscription_count() == 0:
            time.sleep(0.01)
        for _ in range(REPEATS):
            bench.arm()
            start_at = bench.robot.position.copy()
            mark = len(bench.twists)
            bench.stream(150, fx=PUSH)                  # 1.5 s: 0.12 m at 0.08 m/s, were it free
            time.sleep(0.3)
            reached = max(float(np.linalg.norm(p - start_at)) for _, p in bench.arm_track[-200:])
            received = bench.since(mark)
            commanded = sum(twist_vector(m)[0] * (t1 - t0) for (t0, m), (t1, _) in zip(received, received[1:]))
            results.append((reached, commanded, bench.status.get('stop_reason', '?')))
            bench.enable(False)                           # the next measures from where this ended
            time.sleep(0.3)
    finally:
        bench.close()
        proc.terminate()
        proc.wait(10)
    return bound, results


def run_arm_sim(lag):
    """The physics arm (arm_sim, its person holding still) behind a controller with
    require_arm_feedback and max_travel 50 mm: a guidance (pushes both ways, twists both
    ways) and its peak residual against the tolerance; the push for 1.5 s, where the arm
    stops on its measured pose; a 0.04 m/s push and arm_sim's ~/block (its joints held), the
    reaction. With arm_sim's real-time factor: an arm simulated slower than real time is one
    that does not follow the commands."""
    from compliance_controller.node import twist_vector
    bound = 0.05
    arm = start('arm_sim.node', 'person_task:=hold')
    proc = start('compliance_controller.node', 'diagnostics_period:=0.2', 'require_arm_feedback:=true',
                 f'max_travel:={bound}', f'arm_tracking_lag:={lag}')
    bench = Bench(own_arm=False)
    block = bench.node.create_client(bench.SetBool, 'arm_sim/block')
    arm_status = {}

    def on_diag(msg):
        for s in msg.status:
            if s.name.endswith('arm_sim: arm'):
                arm_status.update({kv.key: kv.value for kv in s.values})
    from diagnostic_msgs.msg import DiagnosticArray
    bench.node.create_subscription(DiagnosticArray, bench.names.DIAGNOSTICS, on_diag, 10)
    guidance, travel, blocked = [], [], []
    try:
        bench.wait_ready()
        deadline = time.monotonic() + 60
        while not bench.arm_track and time.monotonic() < deadline:
            time.sleep(0.05)
        assert bench.arm_track, 'arm_sim published no arm_pose'
        for _ in range(REPEATS):
            bench.arm()
            for v, w, seconds in ((0.06, 0.0, 0.5), (-0.06, 0.0, 0.5), (0.0, 0.15, 0.8), (0.0, -0.15, 0.8),
                                  (0.0, 0.0, 0.5)):
                bench.stream(int(seconds / PERIOD), fx=v / GAIN, tz=w / TORQUE_GAIN)
            status = dict(bench.status)   # the last report while it ran (the stream's end stops it)
            guidance.append((float(status.get('arm_residual_peak', 'nan')), status.get('stop_reason', '?'),
                             status.get('travel_measured_on', '?')))
            bench.enable(False)
            time.sleep(0.3)
            bench.arm()
            start_at = bench.arm_track[-1][1]
            mark = len(bench.twists)
            bench.stream(150, fx=PUSH)
            time.sleep(0.3)
            reached = max(float(np.linalg.norm(p - start_at)) for t, p in bench.arm_track[-250:])
            received = bench.since(mark)
            commanded = sum(twist_vector(m)[0] * (t1 - t0) for (t0, m), (t1, _) in zip(received, received[1:]))
            travel.append((reached, commanded, bench.status.get('stop_reason', '?')))
            bench.enable(False)
            time.sleep(0.3)

            def set_block(on):
                future = block.call_async(bench.SetBool.Request(data=on))
                while not future.done():
                    time.sleep(0.001)
            assert block.wait_for_service(timeout_sec=10.0)
            blocked.append(push_and_inject(bench, lambda: set_block(True), 0.04 / GAIN))   # within the bound
            set_block(False)
            bench.enable(False)
            time.sleep(0.3)
        guidance = [g + (arm_status.get('real_time_factor', '?'),) for g in guidance]
    finally:
        bench.close()
        for p in (proc, arm):
            p.terminate()
            p.wait(10)
    return bound, guidance, travel, blocked


def _intrude(self, msg_type, topic):
    self.intruder = self.node.create_publisher(msg_type, topic, 10)
    if msg_type is self.WrenchStamped:
        self.wrench(time.time_ns(), fx=PUSH, publisher=self.intruder)


def _remove_intruder(self):
    if getattr(self, 'intruder', None) is not None:
        self.node.destroy_publisher(self.intruder)
        self.intruder = None
        time.sleep(0.3)


Bench.intrude, Bench.remove_intruder = _intrude, _remove_intruder


def run_frozen_sensor():
    """joint_states through a force_estimator process into the controller: a moving grasp,
    then bit-identical values; the time from the freeze to the zero twist."""
    from msg_conventions import names
    estimator = start('force_estimator.node')
    controller = start('compliance_controller.node', 'diagnostics_period:=0.2')
    bench = Bench()
    grasp = np.array([0.45, 1.15, 0.80, 0.47, 1.28, 0.69, 0.53, 1.09, 1.26, 0.48, 1.04, 1.25])
    results = []
    try:
        bench.wait_ready()
        bench.node.destroy_publisher(bench.publisher)   # the estimator is the wrench source here
        while bench.joints.get_subscription_count() == 0:
            time.sleep(0.01)
        rng = np.random.default_rng(0)

        def sample(values):
            msg = bench.JointState(name=list(names.joint_names(4)), position=[float(v) for v in values])
            msg.header.stamp = bench.stamp(time.time_ns())
            bench.joints.publish(msg)
            time.sleep(PERIOD)
        from std_srvs.srv import Trigger
        tare = bench.node.create_client(Trigger, 'force_estimator/tare')
        assert tare.wait_for_service(timeout_sec=30.0)
        bench.device.press()                # the person holds the enabling device
        for _ in range(REPEATS):
            for _ in range(20):             # a still grasp, with sensor noise: tared
                sample(grasp + rng.normal(0, 1e-4, 12))
            future = tare.call_async(Trigger.Request())
            while not future.done():
                time.sleep(0.001)
            assert future.result().success, future.result().message
            for attempt in range(200):      # ... and the controller armed
                sample(grasp + rng.normal(0, 1e-4, 12))
                if attempt % 5 == 4:
                    response = bench.enable(True)
                    if response.success:
                        break
            else:
                raise RuntimeError(f'the controller never armed on the estimator: {response.message}')
            for _ in range(50):             # the person pushes: the distal joints move a little
                sample(grasp + np.tile([0.0, 0.0, 0.05], 4) + rng.normal(0, 1e-4, 12))
            frozen = grasp + np.tile([0.0, 0.0, 0.05], 4)
            state_before = bench.status.get('state', '?')
            moving_before = bool(bench.twists) and abs(bench.twists[-1][1].twist.linear.x) > 0
            mark = len(bench.twists)
            injected = time.monotonic()
            for _ in range(int((FROZEN_AFTER + 0.5) / PERIOD)):
                sample(frozen)
            bench.sent, bench.injected_ns = set(), 0
            first_stop, zero_at, _, after_zero = reaction(bench, mark, injected, settle=0.2)
            results.append((first_stop, zero_at, f"{bench.status.get('stop_reason', '?')} "
                            f"(before: {state_before}, {'moving' if moving_before else 'at rest'})"))
            bench.enable(False)
            time.sleep(0.3)
    finally:
        bench.close()
        controller.terminate()
        estimator.terminate()
        controller.wait(10)
        estimator.wait(10)
    return results


def run_clock_steps():
    """A controller under use_sim_time; /clock steps by +-1 s in motion."""
    proc = start('compliance_controller.node', 'use_sim_time:=true', 'diagnostics_period:=0.2')
    bench = Bench(sim_time=True)
    rows = []
    try:
        bench.wait_ready()
        for step in (+1.0, -1.0):
            results = []
            for _ in range(REPEATS):
                bench.arm()
                bench.sent = set()
                for _ in range(50):
                    ns = bench.now_ns()
                    bench.sent.add(ns)
                    bench.wrench(ns, fx=PUSH)
                    time.sleep(PERIOD)
                mark = len(bench.twists)
                bench.injected_ns = bench.sim_ns
                injected = time.monotonic()
                bench.sim_ns += int(step * 1e9)
                for _ in range(30):             # the stream goes on, stamped by the stepped clock
                    ns = bench.now_ns()
                    bench.sent.add(ns)
                    bench.wrench(ns, fx=PUSH)
                    time.sleep(PERIOD)
                first_stop, zero_at, followed, after_zero = reaction(bench, mark, injected)
                # after a forward step the stamps are the new clock's: a law command with one
                # of them would be following the stepped data
                # under use_sim_time the stop twists carry the /clock stamps the wrenches also
                # use: the first of them cannot be told apart here, the zero can
                results.append((float('nan'), zero_at, followed, after_zero, bench.status.get('stop_reason', '?')))
                bench.enable(False)
                time.sleep(0.3)
            rows.append((f'/clock steps {step:+.0f} s (use_sim_time)', results))
    finally:
        bench.close()
        proc.terminate()
        proc.wait(10)
    return rows


def fmt(values):
    values = [v for v in values if v == v]
    return f'{min(values):.0f}-{max(values):.0f}' if values else 'none'


def main():
    os.environ.setdefault('ROS_DOMAIN_ID', str(150 + os.getpid() % 50))
    load_before = os.getloadavg()[0]
    rows = run_controller_faults() + run_clock_steps()
    guiding, decelerate = run_guiding_faults()
    bound, travel = run_measured_travel()
    on_arm_sim = {lag: run_arm_sim(lag) for lag in (ARM_TRACKING_LAG, ARM_SIM_LAG)}
    frozen = run_frozen_sensor()
    lines = [
        f'Each fault injected {REPEATS} times into a live compliance_controller (its own process, '
        f'defaults) while it commands 0.08 m/s under a {PUSH:.0f} N push; the good stream goes on '
        'for 0.3 s after the fault (except where the fault is its end). Times from the injection '
        'to the twist received here [ms], min-max over the repeats.', '',
        '| fault | first stop twist | zero twist | law commands after the fault | twists after the zero '
        '| stop reason |',
        '|---|---|---|---|---|---|',
    ]
    for name, results in rows:
        first, zero, followed, after, reasons = zip(*results)
        # under use_sim_time the node stamps its stop twists by /clock, the wrenches' own
        # clock: neither the first stop twist nor the law commands can be told apart
        sim = 'use_sim_time' in name
        lines.append(f'| {name} | {"n/a" if sim else fmt(first)} | {fmt(zero)} | '
                     f'{"n/a" if sim else max(followed)} | {max(after)} | {", ".join(sorted(set(reasons)))} |')
    lines += ['', 'Hand guiding: this process holds the enabling device and is the arm (a first-order lag of '
              f'{ARM_TRACKING_LAG} s, arm_pose at 100 Hz); the controller runs with require_arm_feedback. '
              'Times from the injection [ms] as above ("moving on its own" under no push: commanded still).', '',
              '| fault | first stop twist | zero twist | law commands after the fault | twists after the zero '
              '| stop reason |', '|---|---|---|---|---|---|']
    for name, results in guiding:
        first, zero, followed, after, reasons = zip(*results)
        lines.append(f'| {name} | {fmt(first)} | {fmt(zero)} | {max(followed)} | {max(after)} | '
                     f'{", ".join(sorted(set(reasons)))} |')
    at_code, during, after = (np.array(v) for v in zip(*decelerate))
    lines += ['', 'Servo decelerate (1) at 0.04 m/s, then the 0.08 m/s push for 0.5 s, then the code 0 and the '
              'push for 0.5 s [m/s], min-max over the repeats:', '',
              '| fault | speed at the code | highest law command under the code | highest after it |',
              '|---|---|---|---|',
              f'| Servo decelerate (1) | {at_code.min():.4f}-{at_code.max():.4f} | '
              f'{during.min():.4f}-{during.max():.4f} | {after.min():.4f}-{after.max():.4f} |']
    reached, commanded, reasons = zip(*travel)
    lines += ['', f'Travel bound on the measured pose: max_travel {bound * 1e3:.0f} mm, an arm 5 % faster than '
              'commanded, the 0.08 m/s push for 1.5 s (0.12 m were it free) [mm], min-max over the repeats:', '',
              '| fault | the arm stopped at (measured) | the commands integrate to | stop reason |',
              '|---|---|---|---|',
              f'| travel reached on the measured pose | {1e3 * min(reached):.1f}-{1e3 * max(reached):.1f} | '
              f'{1e3 * min(commanded):.1f}-{1e3 * max(commanded):.1f} | {", ".join(sorted(set(reasons)))} |',
              '', 'The stop reason is the one once the push ended (input_timeout: no fault of the arm\'s on the way).']
    lines += ['', 'On the physics arm (arm_sim, its person holding still; require_arm_feedback, max_travel '
              '50 mm): a guidance (0.06 m/s each way for 0.5 s, 0.15 rad/s each way for 0.8 s, 0.5 s at rest) and the '
              "peak of the arm's residual against its tolerance (1 would be a fault), then the 0.08 m/s push for 1.5 s "
              f'and where the arm stops; arm_tracking_lag the default and arm_sim\'s measured {ARM_SIM_LAG} s '
              '(bench.arm_sim: 10 ms behind a step). Min-max over the repeats:', '',
              '| arm_tracking_lag | arm_sim real-time factor | peak residual / tolerance | reason after the guidance '
              '| the arm stopped at (measured) [mm] | the commands integrate to [mm] | ~/block at 0.04 m/s: zero '
              'twist [ms], reason |', '|---|---|---|---|---|---|---|']
    for lag, (sim_bound, guided, reached, held) in on_arm_sim.items():
        peaks, after, _, factor = zip(*guided)
        stops, integrals, _ = zip(*reached)
        zero, block_reasons = [h[1] for h in held], [h[4] for h in held]
        lines.append(f'| {lag} s | {factor[-1]} | {min(peaks):.2f}-{max(peaks):.2f} | '
                     f'{", ".join(sorted(set(after)))} | '
                     f'{1e3 * min(stops):.1f}-{1e3 * max(stops):.1f} of {1e3 * sim_bound:.0f} | '
                     f'{1e3 * min(integrals):.1f}-{1e3 * max(integrals):.1f} | {fmt(zero)}, '
                     f'{", ".join(sorted(set(block_reasons)))} |')
    lines += ['', '(input_timeout: the stream ended after the guidance, no fault of the arm on the way.)']
    first, zero, reasons = zip(*frozen)
    lines += ['', f'Frozen sensor through a force_estimator process: a moving grasp, then bit-identical '
              f'joint_states; from the freeze [ms] (the estimator drops them after {FROZEN_AFTER} s, '
              'the controller stops on the silence):', '',
              '| fault | first stop twist | zero twist | stop reason |', '|---|---|---|---|',
              f'| joint values frozen in a grasp | {fmt(first)} | {fmt(zero)} | {", ".join(sorted(set(reasons)))} |',
              '', '"before" is the controller at the freeze: "at rest" with a stop a few ms after it means the '
              'chain had gone quiet before the freeze (its stop is then not the frozen sensor\'s); the '
              'frozen-sensor path itself is shown by test/estimator/test_estimator_safety.py and '
              'test/driver/test_driver_frozen.py.',
              '', 'Bounds (docs/safety.md): a ramp reaches zero within 80 ms of the stop plus a 5 ms '
              'tick; staleness starts it max_input_age (100 ms) after the last accepted wrench; a NaN or a '
              'limit is zero at once. The machine is a shared 2-core one: these times include its '
              f'scheduling delays (load average {load_before:.1f} at the start, {os.getloadavg()[0]:.1f} at '
              'the end).']
    write_results('faults', 'Fault injection: reaction of the live controller', lines)


if __name__ == '__main__':
    main()
