"""The grasp simulator as the driver's backend (`backend:=sim`, the default with no port).

Runs `gripper_driver.sim.GraspSimulator` live at `sim_rate` in its own thread and delivers
exactly what the serial backend delivers (joint angles, servo current and PWM, one
`Sample` per step, stamped when it is taken), plus the simulator's true wrench, which the
node publishes on `ground_truth/wrench`. The person's profile repeats every
`sim_profile_period` seconds; `~/grip` closes and opens the simulated grasp, and stopping
opens it (the simulated servos relax). The forearm's pose in the grasp goes with each
sample (`ground_truth/limb_pose`). A grip command (goal PWM duty per finger) sets the
simulated servos' torque limit: duty × SIM_TORQUE_PER_DUTY.

`sim_profile:=topic`: no built-in profile; the person's wrench [Fx, Fz, Tz] comes from
outside (the node's `person/wrench` subscription, e.g. from `arm_sim`), the latest one that
is at most `sim_wrench_timeout` old; without one the person applies none (counted).
"""
import threading
import time

import numpy as np

from .backend import ERROR, OK, WARN, BackendError, GraspCommand, Sample
from .sim import PROFILES, GraspSimulator, Profile, Realism, SimulationError
from .sim.simulator import GRIPPER_SETUP
from .stamps import StampGuard

# The simulator's servo calibration: its closed grasp, 0.18 N·m (the torque the recordings'
# actuator angles imply, docs/simulator.md), is what the driver's default grasp commands
# (its close_pwm).
SIM_TORQUE_PER_DUTY = GRIPPER_SETUP['compliant']['servo']['torque_limit'] / GraspCommand().close_pwm   # N·m/duty

TOPIC = 'topic'          # sim_profile: the person's wrench from the person/wrench topic


class SimBackend:

    def __init__(self, description, profile: str, seed: int, realism: str, rate_hz: float,
                 profile_period: float, now_ns, logger=None, wrench_timeout: float = 0.1):
        if profile not in PROFILES and profile != TOPIC:
            raise BackendError(f'sim_profile {profile!r} is not one of {[*PROFILES, TOPIC]}')
        if not 1.0 <= rate_hz <= 1000.0:
            raise BackendError(f'sim_rate must be in [1, 1000] Hz, got {rate_hz}')
        if profile_period < 2.0:
            raise BackendError(f'sim_profile_period must be at least 2 s, got {profile_period}')
        try:
            self.realism = Realism.parse(realism)
        except ValueError as exc:
            raise BackendError(f'sim_realism: {exc}') from exc
        self.external = profile == TOPIC
        self.profile = Profile('hold' if self.external else profile, profile_period, seed)
        self.sim = GraspSimulator(description, self.profile, seed, self.realism,
                                  duration=profile_period, rate_hz=rate_hz)
        self.period = 1.0 / rate_hz
        self.now_ns, self.logger = now_ns, logger
        self.lock = threading.Lock()
        self.stopping = threading.Event()
        self.thread = None
        self.steps = 0
        self.late_steps = 0
        self.failures = 0
        self.last_error = ''
        self.stamps = StampGuard()
        self._went_back_reported = 0
        self.wrench_timeout_ns = int(wrench_timeout * 1e9)
        self._person = None              # (stamp ns, [Fx, Fz, Tz]) from outside, the latest
        self.person_wrenches = 0
        self.person_missing = 0          # steps without a fresh one (none applied)

    def start(self, on_sample):
        self.thread = threading.Thread(target=self._run, args=(on_sample,), daemon=True,
                                       name='sim_backend')
        self.thread.start()

    def _run(self, on_sample):
        next_time = time.monotonic()
        while not self.stopping.is_set():
            t = self.steps * self.period
            try:
                with self.lock:
                    s = self.sim.step(t, human_wrench=self._human_wrench(t))
            except SimulationError as exc:
                self.failures += 1
                self.last_error = f'no equilibrium at t = {t:.2f} s: {exc}'
                if self.failures == 1 and self.logger:
                    self.logger.error(f'simulated grasp lost: {exc}')
            else:
                now = self.now_ns()
                stamp = self.stamps.stamp(now, now)
                if stamp is not None:        # None: the clock went back (stamps.py)
                    on_sample(Sample(stamp, s.joints, s.current, s.pwm, device_time=t,
                                     true_wrench=s.true_wrench, true_limb_pose=s.limb_displacement))
            self.steps += 1
            next_time += self.period
            delay = next_time - time.monotonic()
            if delay > 0:
                self.stopping.wait(delay)
            elif delay < -1.0:               # far behind (a stalled machine): do not race
                self.late_steps += 1
                next_time = time.monotonic()

    def _human_wrench(self, t: float):
        if not self.external:
            return self.profile.sample(t % self.profile.duration)
        person = self._person
        if person is None or self.now_ns() - person[0] > self.wrench_timeout_ns:
            self.person_missing += 1
            return np.zeros(3)
        return person[1]

    def set_person_wrench(self, stamp_ns: int, wrench) -> None:
        """The person's wrench [Fx, Fz, Tz] on the grasp (gripper frame), taken at stamp_ns
        (sim_profile topic). ValueError unless it is three finite numbers."""
        wrench = np.asarray(wrench, dtype=float)
        if wrench.shape != (3,) or not np.isfinite(wrench).all():
            raise ValueError(f"the person's wrench must be 3 finite numbers [Fx, Fz, Tz], got {wrench.tolist()}")
        self._person = (int(stamp_ns), wrench)
        self.person_wrenches += 1

    def stop(self):
        self.stopping.set()
        if self.thread is not None:
            self.thread.join(timeout=2.0)
        with self.lock:
            self.sim.grip(False)

    def relax(self):
        with self.lock:
            self.sim.grip(False)        # the simulated servos relax by opening

    def grip(self, close: bool) -> str:
        with self.lock:
            self.sim.grip(bool(close))
            self.sim.set_grip_torque(self.sim.config.servo.torque_limit)   # the fixed grasp again
        return 'simulated grasp ' + ('closing' if close else 'opening')

    def set_grip(self, duty) -> str:
        """A grip command: goal PWM duty per finger -> the simulated servos' torque limit."""
        with self.lock:
            self.sim.set_grip_torque(SIM_TORQUE_PER_DUTY * duty)
        return 'simulated grip set'

    def diagnostics(self):
        level = ERROR if self.failures else (WARN if self.late_steps else OK)
        summary = (f'simulating {TOPIC + " (person/wrench)" if self.external else self.profile.name} '
                   f'({self.realism.label()}) at '
                   f'{1 / self.period:.0f} Hz' + (f'; {self.last_error}' if self.failures else ''))
        went_back, self._went_back_reported = (self.stamps.clock_went_back - self._went_back_reported,
                                               self.stamps.clock_went_back)
        if went_back:
            level, summary = ERROR, (f'{summary}; the clock went back: {went_back} samples not '
                                     'published since the last report')
        return level, summary, {
            'sim_profile': TOPIC if self.external else self.profile.name, 'sim_realism': self.realism.label(),
            'sim_time': f'{self.steps * self.period:.2f}', 'sim_grasp_closed': str(self.sim.closed),
            'sim_torque_limit': ' '.join(f'{v:.3f}' for v in self.sim.torque_limit),
            'sim_late_resyncs': str(self.late_steps), 'sim_failures': str(self.failures),
            'dropped_clock_went_back': str(self.stamps.clock_went_back),
            **({'person_wrenches_received': str(self.person_wrenches),
                'steps_without_a_fresh_person_wrench': str(self.person_missing)} if self.external else {}),
        }


def sim_backend(description, param: dict, grasp, logger, now_ns) -> SimBackend:
    """The simulator backend from the node's parameter values (`grasp` is the hardware's:
    the simulated servos close by their own model)."""
    return SimBackend(description, param['sim_profile'], param['sim_seed'], param['sim_realism'],
                      float(param['sim_rate']), float(param['sim_profile_period']),
                      now_ns=now_ns, logger=logger, wrench_timeout=float(param['sim_wrench_timeout']))
