"""The person-and-arm side of the closed-loop test: a simulated arm and a simulated person.

The arm is an ideal velocity-controlled end effector: it integrates each `twist_cmd`
(command frame = gripper frame here) into the gripper's planar pose (x, y, yaw) and z,
holding the latest twist until the next. The person holds their forearm, grasped by the
gripper, with a spring-damper arm of their own toward a target: laterally (world X)

    F = k (x_t - x) - b dx/dt                      [N]
    T = k_r (psi_t - psi) - b_r dpsi/dt            [N m]

and is compliant along their forearm (gripper Y, which the gripper cannot observe). In the
gripper frame, rotated by the yaw psi, the lateral force is f_x = F cos(psi); f_z = 0.

With a grasp of its own (`PersonAxis.grasp`, N/m or N m/rad, docs/stability.md) the fingers
hold the forearm with that spring, in series with the person: the (massless) forearm sits
at y where the grasp's pull k_g (y - x) balances the person's k (x_t - y) - b dy/dt (an
exact exponential step for b > 0), and the gripper feels F = k_g (y - x). Without one
(math.inf) the forearm moves with the gripper, y = x, as in the derivation below.

Why the loop settles, and how fast (derivation of the test's bounds)
--------------------------------------------------------------------
With the law's admittance v = K f (virtual mass 0) and the lateral error e = x_t - x: the
arm moves the forearm at dx/dt = cos(psi) v, the gripper measures f = cos(psi) (k e - b dx/dt),
so dx/dt = K cos^2(psi) (k e - b dx/dt), that is

    de/dt = -lambda e,   lambda = K k c / (1 + K b c),   c = cos^2(psi) in [cos^2(psi_max), 1]

a first-order loop; lambda grows with c, so its time constant is
tau = 1/lambda <= (1 + K b) / (K k cos^2(psi_max)). For b = 0 and psi = 0 this is the
1/(K k) of a pure spring. The same holds for the yaw with K_r, k_r, b_r and c = 1.

The force the gripper measures never exceeds the spring's k e (damping and cos(psi) only
lower it while the arm moves toward the target), so it falls below the law's release
threshold r d (r = deadband_release) once k e0 exp(-lambda t) < r d, after at most

    t_decay = tau ln(k e0 / (r d)).

The loop is not exactly first order: the low-pass adds a lag T_f = 1 / (2 pi f_c), the
acceleration limit a delays the start by at most v0 / a (v0 = K k e0, the first velocity the
law asks for, below v_max: the bound is for an unsaturated law), and the wrench-to-arm path a
transport delay L (the twist's age when it arrives plus up to one step of the arm before it
acts; the over-topics test measures it). Each lag postpones the decay by at most its own
length, so the force is below the release threshold by

    T_settle = t_decay + T_f + v0 / a + L          (settling_time())

These lags also keep the loop non-oscillatory: the loop gain lambda times the total lag
(T_f + L) is about 0.26 for the test's person, the defaults and L = 0.05 s, below the ~0.5 at
which a first-order loop with lag starts to ring (damping ratio
1/(2 sqrt(lambda (T_f + L))) > 0.7).

Where the arm stops, and that it stays stopped: the law stops the axis when the filtered
force falls below r d. At that moment the force is f_s < r d and the arm moves at about K f_s
(then decelerates, which only brings it closer to the target). At rest the person's damping
no longer subtracts b cos^2(psi) dx/dt, so the force comes back up to at most

    f_rest <= f_s (1 + K b) < r d (1 + K b),

which is inside the deadband d, so the arm does not restart, when K b < 1/r - 1 (K b < 1
for r = 0.5; the test's person has K b = 0.1 and K_r b_r = 0.02). At rest the measured force
is the spring's, k e cos(psi), so the final tracking error is

    |e_final| < r d (1 + K b) / (k cos(psi_max))    (tracking_error_bound())

and the arm does not overshoot the target (it stops while the person still pulls toward
it, and its deceleration distance (K r d)^2 / (2 a) is far below r d / k).

The simulator of the grasp (gripper_driver/sim/) will replace `wrench()` by the estimator's
output: the forearm pose relative to the gripper -> simulated joint states -> the
force_estimator node -> interaction_wrench.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PersonAxis:
    """One axis of the person's arm: spring [N/m or N m/rad], damper [N s/m or N m s/rad],
    the target they pull the forearm to [m or rad]."""

    stiffness: float
    damping: float
    target: float
    grasp: float = math.inf

    def forearm(self, arm: float, forearm: float, target: float, dt: float) -> float:
        """Where the forearm is after dt with the arm at `arm` (the grasp in series)."""
        if math.isinf(self.grasp):
            return arm
        rest = (self.stiffness * target + self.grasp * arm) / (self.stiffness + self.grasp)
        if self.damping <= 0.0:
            return rest
        return rest + (forearm - rest) * math.exp(-(self.stiffness + self.grasp) * dt / self.damping)


@dataclass
class ArmPersonLoop:
    """The simulated arm holding the person's forearm. World frame = the gripper's frame at
    the start; pose (x, y, z, yaw)."""

    lateral: PersonAxis
    twist_axis: PersonAxis

    def __post_init__(self):
        self.pose = np.zeros(4)          # x, y, z [m], yaw [rad]
        self.rate = np.zeros(4)          # their time derivatives
        self.forearm = np.zeros(2)       # the forearm's lateral position and yaw in the grasp's series
        self.forearm_rate = np.zeros(2)
        self.targets = np.array([self.lateral.target, self.twist_axis.target])

    def step(self, twist, dt: float):
        """Hold the twist [vx, vy, vz, wx, wy, wz] (gripper frame) for dt seconds."""
        twist = np.asarray(twist, dtype=float)
        c, s = math.cos(self.pose[3]), math.sin(self.pose[3])
        vx, vy, vz = twist[:3]
        self.rate = np.array([c * vx - s * vy, s * vx + c * vy, vz, twist[5]])
        self.pose = self.pose + self.rate * dt
        before = self.forearm.copy()
        self.forearm = np.array([
            person.forearm(arm, forearm, target, dt) for person, arm, forearm, target in
            zip((self.lateral, self.twist_axis), self.pose[[0, 3]], before, self.targets)])
        self.forearm_rate = (self.forearm - before) / dt if dt > 0 else np.zeros(2)

    def _axis_force(self, i: int, person: PersonAxis) -> float:
        arm = self.pose[(0, 3)[i]]
        if math.isinf(person.grasp):
            return person.stiffness * (self.targets[i] - arm) - person.damping * self.rate[(0, 3)[i]]
        return person.grasp * (self.forearm[i] - arm)

    def world_force(self) -> float:
        return self._axis_force(0, self.lateral)

    def torque(self) -> float:
        return self._axis_force(1, self.twist_axis)

    def wrench(self) -> np.ndarray:
        """The person's wrench on the gripper, gripper frame [Fx, Fz, Tz]."""
        return np.array([self.world_force() * math.cos(self.pose[3]), 0.0, self.torque()])

    def errors(self) -> np.ndarray:
        """Tracking errors [m, rad]: target minus pose, lateral and yaw."""
        return self.targets - self.pose[[0, 3]]


def time_constant(gain: float, person: PersonAxis, cos2_min: float = 1.0) -> float:
    """Upper bound of the loop's time constant (1 + K b) / (K k cos^2 psi_max) [s]."""
    return (1.0 + gain * person.damping) / (gain * person.stiffness * cos2_min)


def settling_time(gain: float, deadband: float, release: float, person: PersonAxis,
                  start_error: float, max_speed: float, max_accel: float, cutoff_hz: float,
                  transport_delay: float = 0.05, cos2_min: float = 1.0) -> float:
    """T_settle = tau ln(k e0 / (r d)) + T_f + v0 / a + L (module docstring) [s]."""
    if gain * person.damping >= 1.0 / release - 1.0:
        raise ValueError(f'K b = {gain * person.damping:.2f} >= 1/r - 1: the arm may restart '
                         'after it stops; the bound does not hold')
    start_force = person.stiffness * abs(start_error)
    if start_force <= deadband:
        return 0.0
    tau = time_constant(gain, person, cos2_min)
    first_speed = gain * start_force
    if first_speed > max_speed:
        raise ValueError(f'the bound holds for an unsaturated law: K k e0 = {first_speed:.3f} '
                         f'exceeds the speed limit {max_speed}')
    return (tau * math.log(start_force / (release * deadband)) + 1.0 / (2.0 * math.pi * cutoff_hz)
            + first_speed / max_accel + transport_delay)


def tracking_error_bound(gain: float, deadband: float, release: float, person: PersonAxis,
                         cos_min: float = 1.0) -> float:
    """|e_final| < r d (1 + K b) / (k cos psi_max) [m or rad]."""
    return release * deadband * (1.0 + gain * person.damping) / (person.stiffness * cos_min)


EPOCH_NS = 1_765_000_000 * 10**9


@dataclass
class LoopRun:
    """A run's history, one row per wrench sample."""

    times: np.ndarray        # [s] from the first sample
    wrenches: np.ndarray     # (n, 3) Fx, Fz, Tz the gripper measured
    errors: np.ndarray       # (n, 2) lateral, yaw
    twists: np.ndarray       # (n, 6) the command the arm was acting on at the sample
    states: list             # the supervisor's state after the sample
    gain_scales: np.ndarray


def run_supervised(supervisor, loop: ArmPersonLoop, duration: float, delay: float,
                   period: float = 0.01, tick: float = 0.005, after_step=None, person=None) -> LoopRun:
    """The supervisor (and its law) in the loop with the arm and person, in simulated time:
    a wrench sample every `period`, the supervisor's tick every `tick`, and the arm acting on
    each twist `delay` after it was sent (the transport delay; a multiple of `tick`), holding
    it until the next. The supervisor is armed first, as a person would: five samples at
    rest, then ~/enable, the enabling device held throughout. Exact and repeatable: both
    clocks are the simulation's. `after_step(loop, ros_ns, mono)`, if given, runs with every
    arming sample and after every step of the arm: what the arm reports back
    (test.support.arm_loop: its pose, Servo's status) goes to the supervisor there, and the
    command it returns (a stop), if any, goes to the arm as the supervisor's others do.
    `person(loop, t)`, if given, runs before each tick's step (t from the enable [s]): it may
    move the targets (`loop.targets`) or change the person (`loop.lateral`, `loop.twist_axis`)."""
    from compliance_controller.safety import ENABLE_MIN_ACCEPTED, RUNNING
    mono = 0.0
    for _ in range(ENABLE_MIN_ACCEPTED):
        mono += period
        supervisor.on_enabling_device(True, b'device', mono)
        supervisor.on_wrench((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), supervisor.wrench_frame,
                             EPOCH_NS + int(round(mono * 1e9)), b'person', EPOCH_NS + int(round(mono * 1e9)),
                             mono)
        if after_step is not None:          # the arm, at rest, reports from the start
            after_step(loop, EPOCH_NS + int(round(mono * 1e9)), mono)
    ok, message, _ = supervisor.set_enabled(True, mono)
    assert ok and supervisor.state == RUNNING, message
    start = mono
    per_sample = int(round(period / tick))
    lag = int(round(delay / tick))
    queue = [np.zeros(6)] * (lag + 1)          # twists in flight, oldest first
    latest = np.zeros(6)
    rows, states, scales = [], [], []
    for k in range(int(round(duration / tick))):
        mono = start + (k + 1) * tick
        ros_ns = EPOCH_NS + int(round(mono * 1e9))
        acting = queue.pop(0)
        if person is not None:
            person(loop, k * tick)
        loop.step(acting, tick)
        command = after_step(loop, ros_ns, mono) if after_step is not None else None
        if k % per_sample == 0:
            wrench = loop.wrench()
            sampled = supervisor.on_wrench((wrench[0], 0.0, wrench[1]), (0.0, 0.0, wrench[2]),
                                           supervisor.wrench_frame, ros_ns, b'person', ros_ns, mono)
            command = sampled if sampled is not None else command
            rows.append((mono - start, *wrench, *loop.errors(), *acting))
            states.append(supervisor.state)
            scales.append(supervisor.law.gain_scale)
        supervisor.on_enabling_device(True, b'device', mono)
        ticked = supervisor.on_tick(ros_ns, mono)
        command = ticked if ticked is not None else command
        if command is not None:
            latest = command.twist
        queue.append(latest)
    h = np.array(rows)
    return LoopRun(h[:, 0], h[:, 1:4], h[:, 4:6], h[:, 6:12], states, np.array(scales))
