"""`ArmSim`: the MuJoCo Panda behind the Servo-like twist interface, holding the person's
forearm. No rclpy; its own clock (`time`, s), stepped by `advance`.

Per physics step (1 ms) the simulated joint controllers (a joint impedance as stiff as
libfranka's default, MuJoCo's actuators: gravity compensated, the sum within the joint torque
limits) track the joint reference, which integrates the Servo's joint velocity command; the
person's wrench acts on the arm at gripper_link (updated every PERSON_PERIOD). Per Servo
period the latest twist (if it is no older than the timeout, by this clock) becomes the
next joint velocity command (servo.py).
"""
from dataclasses import dataclass

import mujoco
import numpy as np

from .model import BASE_FRAME, DDQ_MAX, DQ_MAX, EE_SITE, JOINTS, Q_MAX, Q_MIN, READY, Pose, panda_mjcf
from .person import Person, PersonParams, wrench_in_gripper
from .servo import Servo, ServoParams

COMMAND_FRAMES = (EE_SITE, BASE_FRAME)
PERSON_PERIOD = 0.002     # s: the person's wrench is updated at 500 Hz, held in between


@dataclass(frozen=True)
class JointGains:
    """The simulated joint controllers. Stiffness: the joint impedance libfranka's examples set
    for the robot's internal controller under a joint velocity or position interface (what
    Servo's joint commands reach); damping: critical, per joint, for the joint-space inertia
    at the start pose (None), or given [N·m·s/rad]."""

    stiffness: tuple = (3000.0, 3000.0, 3000.0, 2500.0, 2500.0, 2000.0, 2000.0)    # N·m/rad
    damping: tuple | None = None


class ArmSim:
    """The arm, its Servo and the person. `command(twist, frame_id)` when a twist arrives,
    `advance(seconds)` to move time on; `pose()`, `velocity()`, `joints()`, `status` read it."""

    def __init__(self, flange_z: float, palm_z: float, start=READY, servo: ServoParams = ServoParams(),
                 person: PersonParams = PersonParams(), task: str = 'hold', gains: JointGains = JointGains()):
        start = np.asarray(start, dtype=float)
        if start.shape != (7,) or not np.isfinite(start).all():
            raise ValueError(f'start must be 7 finite joint angles, got {start.tolist()}')
        if ((start < Q_MIN) | (start > Q_MAX)).any():
            raise ValueError(f'start {np.round(start, 4).tolist()} is outside the joint limits')
        self.model = mujoco.MjModel.from_xml_string(panda_mjcf(flange_z, palm_z))
        self.data = mujoco.MjData(self.model)
        self._scratch = mujoco.MjData(self.model)
        self.site = self.model.site(EE_SITE).id
        self.body = self.model.site_bodyid[self.site]
        self.dt = self.model.opt.timestep
        self.servo_steps = max(1, int(round(servo.period / self.dt)))
        self.servo = Servo(servo, (Q_MIN, Q_MAX, DQ_MAX, DDQ_MAX), self.jacobian_at)
        self.person = Person(person, task)
        self.data.qpos[:] = start
        mujoco.mj_forward(self.model, self.data)
        self.kp = np.array(gains.stiffness, dtype=float)
        self.kd = (self._critical_damping() if gains.damping is None else np.array(gains.damping, dtype=float))
        m = self.model
        m.actuator_gainprm[:7, 0] = self.kp
        m.actuator_biasprm[:7, 1] = -self.kp
        m.actuator_biasprm[:7, 2] = -self.kd
        self.data.act[:] = start
        self.dq_ref = np.zeros(7)
        self.person_steps = max(1, int(round(PERSON_PERIOD / self.dt)))
        self.steps = 0
        self.status = 0
        self.blocked = False
        self.person_wrench = np.zeros(6)        # base frame, the latest
        self.counts = {'commands': 0, 'unknown_frame': 0, 'non_finite': 0, 'stale_stops': 0}
        self._command = None                    # (twist (6,), frame, time received)
        self._stale = True

    def _critical_damping(self) -> np.ndarray:
        """2 sqrt(k_i M_ii): each joint critically damped on its own at the present pose."""
        inertia = np.zeros((7, 7))
        mujoco.mj_fullM(self.model, self.data, inertia)
        return 2.0 * np.sqrt(self.kp * np.diag(inertia))

    @property
    def time(self) -> float:
        return self.steps * self.dt

    # ------------------------------------------------------------------ inputs
    def command(self, twist, frame_id: str) -> str:
        """A twist [vx, vy, vz, wx, wy, wz] in `frame_id` (gripper_link or panda_link0), received
        now. '' when taken; else why it was refused (an unknown frame). A non-finite one is a
        zero twist (taken, and counted)."""
        if frame_id not in COMMAND_FRAMES:
            self.counts['unknown_frame'] += 1
            return f'twist in frame {frame_id!r}: expected one of {list(COMMAND_FRAMES)}'
        twist = np.asarray(twist, dtype=float)
        if twist.shape != (6,) or not np.isfinite(twist).all():
            self.counts['non_finite'] += 1
            twist = np.zeros(6)
        self.counts['commands'] += 1
        self._command = (twist, frame_id, self.time)
        return ''

    def start_task(self, task: str | None = None):
        """The person starts their task now, from where the grasp is."""
        pose = self.pose()
        self.person.start(self.time, pose.position, pose.rotation, task)

    def block(self, blocked: bool):
        """Brakes on (True): the joints hold still whatever is commanded (a blocked arm)."""
        if self.blocked and not blocked:
            self.data.act[:] = self.data.qpos
            self.dq_ref = np.zeros(7)
            self.servo.command = np.zeros(7)
        self.blocked = bool(blocked)

    # ------------------------------------------------------------------ read-out
    def joints(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(positions, velocities, torques) of the seven joints."""
        return self.data.qpos.copy(), self.data.qvel.copy(), self.data.qfrc_actuator.copy()

    def pose(self) -> Pose:
        return Pose(self.data.site_xpos[self.site].copy(), self.data.site_xmat[self.site].reshape(3, 3).copy())

    def velocity(self) -> tuple[np.ndarray, np.ndarray]:
        """gripper_link's (linear, angular) velocity in the base frame."""
        v = np.zeros(6)
        mujoco.mj_objectVelocity(self.model, self.data, mujoco.mjtObj.mjOBJ_SITE, self.site, v, 0)
        return v[3:], v[:3]

    def person_wrench_in_gripper(self) -> np.ndarray:
        """The person's latest wrench on the grasp, in gripper_link [Fx, Fy, Fz, Tx, Ty, Tz]."""
        return wrench_in_gripper(self.person_wrench, self.pose().rotation)

    def jacobian_at(self, q) -> np.ndarray:
        """gripper_link's 6 x 7 Jacobian (linear over angular, base frame) at joint positions q."""
        s = self._scratch
        s.qpos[:] = q
        mujoco.mj_kinematics(self.model, s)
        mujoco.mj_comPos(self.model, s)
        jp, jr = np.zeros((3, 7)), np.zeros((3, 7))
        mujoco.mj_jacSite(self.model, s, jp, jr, self.site)
        return np.vstack([jp, jr])

    # ------------------------------------------------------------------ stepping
    @property
    def q_ref(self) -> np.ndarray:
        """The joint controllers' reference: the integrated joint velocity commands."""
        return self.data.act.copy()

    def advance(self, seconds: float):
        """Move time on by `seconds` (whole physics steps): the Servo every servo period, the
        person every PERSON_PERIOD, the joint controllers and the physics every step (in C)."""
        end = self.steps + int(round(seconds / self.dt))
        while self.steps < end:
            if self.steps % self.servo_steps == 0:
                self._servo_update()
            if self.steps % self.person_steps == 0:
                self._person_update()
            upcoming = min(end, _next(self.steps, self.servo_steps), _next(self.steps, self.person_steps))
            self._physics(upcoming - self.steps)

    def _servo_update(self):
        twist = self._twist_in_base()
        self.dq_ref, self.status = self.servo.update(self.data.qpos, twist)

    def _twist_in_base(self):
        """The latest command in the base frame (rotated by the present pose, as Servo does each
        period), None once it is older than the timeout."""
        if self._command is None:
            return None
        twist, frame, received = self._command
        if self.time - received > self.servo.params.command_timeout:
            if not self._stale:
                self.counts['stale_stops'] += 1
            self._stale = True
            return None
        self._stale = False
        if frame == BASE_FRAME:
            return twist
        r = self.pose().rotation
        return np.concatenate([r @ twist[:3], r @ twist[3:]])

    def _person_update(self):
        """The person's wrench from the grasp's pose and velocity now; it acts until the next."""
        m, d = self.model, self.data
        pose = self.pose()
        linear, angular = self.velocity()
        self.person_wrench = self.person.wrench(self.time, pose.position, pose.rotation, linear, angular)
        d.qfrc_applied[:] = 0.0
        mujoco.mj_applyFT(m, d, self.person_wrench[:3], self.person_wrench[3:], pose.position, self.body,
                          d.qfrc_applied)

    def _physics(self, steps: int):
        m, d = self.model, self.data
        self.steps += steps
        if self.blocked:                 # the brakes: nothing moves, the reference holds
            d.qvel[:] = 0.0
            mujoco.mj_forward(m, d)
            return
        d.ctrl[:7] = self.dq_ref
        d.ctrl[7:] = self.kd * self.dq_ref
        mujoco.mj_step(m, d, steps)


def _next(step: int, every: int) -> int:
    """The next multiple of `every` after `step`."""
    return (step // every + 1) * every

__all__ = ['ArmSim', 'JointGains', 'COMMAND_FRAMES', 'JOINTS']
