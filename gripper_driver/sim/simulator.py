"""`GraspSimulator`: a gripper holding a person's forearm, one sample at a time.

    sim = GraspSimulator(load_description('taislab_4f_compliant'), profile='push_x', seed=3)
    for k in range(1000):
        s = sim.step(k / 100)          # SimSample: what the driver would publish, + truth
    sim.grip(False)                    # opens the simulated grasp; grip(True) closes it

See `gripper_driver.sim` for the whole API and docs/simulator.md for the model.
"""
import math
from dataclasses import dataclass

import numpy as np

from gripper_model.description import GripperDescription
from gripper_model.kinematics import five_bar_theta1

from .devices import AS5048A, POTENTIOMETER_ADC, SERVO_ENCODER, Sensor, servo_model
from .physics import (
    Friction,
    GraspPhysics,
    Limb,
    PhysicsConfig,
    Servo,
    SimulationError,
    SkinFriction,
    StepInputs,
    limb_from_perimeter,
    split_state,
)
from .profiles import Profile

MEDIAN_PERIMETER = 0.177          # m (2020 paper, section 4, after its ref. [34])
PERIMETER_RANGE = (0.162, 0.193)  # m
ASPECT_NOMINAL, ASPECT_RANGE = 1.25, (1.1, 1.4)   # forearm width / thickness (assumed)
STIFFNESS_RANGE = (0.6, 1.6)      # per-person factor on the tissue's contact stiffness


@dataclass(frozen=True)
class Realism:
    """Each effect the analytical model does not know, switchable on its own."""

    servo_dynamics: bool = True    # eq. 5: J_m θ̈a + B_m θ̇a
    friction: bool = True          # Coulomb + hysteresis at θ1, θ2 and the gearbox
    noise: bool = True             # sensor noise
    quantisation: bool = True      # encoder / ADC / current / PWM resolution
    person_variation: bool = True  # forearm perimeter, shape, stiffness drawn per seed
    skin_friction: bool = True     # each pad's friction cone on the skin (the forearm can slide)

    @classmethod
    def ideal(cls):
        return cls(False, False, False, False, False, False)

    @classmethod
    def full(cls):
        return cls()

    @classmethod
    def parse(cls, text: str):
        """'ideal', 'full', or a comma list of the effects to switch on, e.g. 'friction,noise'."""
        text = text.strip()
        if text == 'ideal':
            return cls.ideal()
        if text == 'full':
            return cls.full()
        wanted = {w.strip() for w in text.split(',') if w.strip()}
        known = set(cls.__dataclass_fields__)
        if wanted - known:
            raise ValueError(f'unknown realism effects {sorted(wanted - known)}; known: {sorted(known)}')
        return cls(**{name: name in wanted for name in known})

    def label(self) -> str:
        on = [n for n in self.__dataclass_fields__ if getattr(self, n)]
        return 'ideal' if not on else ('full' if len(on) == len(self.__dataclass_fields__) else ','.join(on))


@dataclass
class SimSample:
    stamp_ns: int                 # when the sample was taken
    joints: np.ndarray            # (F, 3) [θa, θ1, θ2] as the sensors read them [rad]
    current: np.ndarray           # (F,) servo present current [A]
    pwm: np.ndarray               # (F,) servo present PWM duty [-1, 1]
    true_wrench: np.ndarray       # (3,) [Fx, Fz, Tz] the limb exerts on the gripper
    limb_displacement: np.ndarray  # (3,) [x, z, φ] from the rest grasp [m, m, rad]
    true_joints: np.ndarray       # (F, 3) the joints' true angles
    closed: bool                  # the grasp command
    slipping: bool = False        # the forearm slides: a pad at its friction cone, or beyond any hold
    pads_sliding: np.ndarray | None = None   # (F, 2) which pads slide on the skin


# Per-gripper simulator constants (the descriptions hold the gripper's geometry, where the
# fingers sit included; these are the simulator's own choices, documented in docs/simulator.md).
GRIPPER_SETUP = {
    'compliant': dict(
        servo=dict(kp=2.0, torque_limit=0.18, closed_target=2.0, open_target=0.0),
        joint_low=(-0.5, 0.0, 0.0), joint_high=(2.0, 2.5, math.pi / 2),
        initial=(0.35, 1.05, 0.52)),
    'rigid': dict(
        servo=dict(kp=1.0, torque_limit=0.5, closed_target=0.9, open_target=0.0),
        joint_low=(-0.8, 0.0, 0.0), joint_high=(2.5, 2.5, math.pi / 2),
        initial=(0.4, 1.0, 0.2), return_rest_length=0.040),
}
SAMPLE_ITERATIONS = 12          # Newton iterations before a sample's step is split or limited
SLIDE_ITERATIONS = 40           # a sliding sample: no warm Jacobian, the limb moves far
SERVO_INERTIA = 2.5e-3            # kg·m², J_m at the output (rotor ~1e-7 kg·m² × ratio²), assumed
PASSIVE_FRICTION = Friction(torque=0.004, stiffness=2.0)   # N·m, N·m/rad (assumed)
GEARBOX_FRICTION = Friction(torque=0.03, stiffness=20.0)
SKIN_FRICTION = SkinFriction(mu=0.6, stiffness=600.0)
# The person's arm damps the forearm's motion where the grasp lets it slide (N·s/m, N·s/m,
# N·m·s/rad; assumed, the order of the human hand's endpoint viscosity in posture, in the
# ratio of the arm's hold stiffness): a pull the grasp does not hold moves the forearm out
# at (pull − what the pads hold) / ARM_DAMPING.
ARM_DAMPING = (10.0, 10.0, 0.1)


class GraspSimulator:
    """A quasi-static grasp of a soft forearm, driven by a person's wrench profile.

    description: a `GripperDescription`; profile: a name in `profiles.PROFILES` or a
    `Profile`; seed: the seed of everything random (profile, person, sensor noise);
    realism: a `Realism`; duration: the profile's length [s]; rate_hz: the sample rate
    used for the first step's dt; hold_stiffness: the person's arm holding the limb
    around its rest pose (x, z, φ) in N/m, N/m, N·m/rad (raise it for closed-loop tests).
    """

    def __init__(self, description: GripperDescription, profile='hold', seed: int = 0,
                 realism: Realism = Realism(), duration: float = 20.0, rate_hz: float = 100.0,
                 hold_stiffness=(5.0, 5.0, 0.05), closed: bool = True):
        self.description = description
        self.realism = realism
        self.rate_hz = float(rate_hz)
        self.seed = int(seed)
        self.profile = profile if isinstance(profile, Profile) else Profile(profile, duration, seed)
        rng_person = np.random.default_rng([self.seed, 1])
        self.rng_sensor = np.random.default_rng([self.seed, 2])
        self.servo_model = servo_model(description.actuator)
        self.limb = self._person(rng_person)
        setup = GRIPPER_SETUP[description.finger_type]
        servo = Servo(**setup['servo'], inertia=SERVO_INERTIA,
                      damping=self.servo_model.back_emf_damping)
        self.config = PhysicsConfig(
            base_x=description.mount.finger_base_x, base_z=description.mount.finger_base_z,
            limb=self.limb, servo=servo,
            joint_low=setup['joint_low'], joint_high=setup['joint_high'],
            return_rest_length=setup.get('return_rest_length'),
            # the palm sits where a median limb (semi-axis 0.0245 m) resting on it is centred
            palm_z=description.mount.palm_z + (self.limb.semi_z - 0.0245),
            hold_stiffness=tuple(hold_stiffness),
            passive_friction=PASSIVE_FRICTION if realism.friction else Friction(),
            servo_friction=GEARBOX_FRICTION if realism.friction else Friction(),
            skin=SKIN_FRICTION if realism.skin_friction else SkinFriction())
        self.physics = GraspPhysics(description, self.config)
        # Fingers all at one y (the 2-finger gripper) have no lever arm about Z: a twist
        # would turn the limb freely, so the person's Tz is not applied there.
        self.twist_held = bool(np.ptp(self.physics.y) > 0)
        n = description.n_fingers
        self.n = n
        self.sensors = self._sensors()
        q0 = np.tile(np.array(setup['initial']), (n, 1))
        if description.finger_type == 'rigid':   # start on the five-bar's assembly branch
            q0[:, 1] = five_bar_theta1(description.geometry, q0[:, 0], q0[:, 2])
        self.state = np.concatenate([q0.ravel(), np.zeros(3)])
        self.anchors = q0.copy()
        self.theta_a_prev = q0[:, 0].copy()
        self.theta_a_prev2 = q0[:, 0].copy()
        self.closed = closed
        self.torque_limit = np.full(description.n_fingers, self.config.servo.torque_limit)
        self.pad_anchors = None          # skin friction starts once the grasp has settled
        self.slipping = False
        self.lost = None                 # why the grasp was lost, once the forearm left it
        self._previous_wrench = np.zeros(3)
        self._state_before = None
        self._reconfiguring = False
        self.pose_reference = np.zeros(3)
        self.last_t = None
        self.last_evaluation = None
        self.iterations = 0
        # The grasp settles with no human force before the first sample.
        self.state, self.last_evaluation, _ = self.physics.settle(self.state, self._inputs(np.zeros(3), 0.01, False))
        self._update_memory(self.state, 0.01, first=True)
        self._anchor_skin()
        self.rest_pose = self.state[3 * n:].copy()

    # ---------------------------------------------------------------- set-up
    def _person(self, rng) -> Limb:
        if not self.realism.person_variation:
            return limb_from_perimeter(MEDIAN_PERIMETER, ASPECT_NOMINAL)
        perimeter = rng.uniform(*PERIMETER_RANGE)
        aspect = rng.uniform(*ASPECT_RANGE)
        base = Limb().contact_stiffness
        return limb_from_perimeter(perimeter, aspect, contact_stiffness=base * rng.uniform(*STIFFNESS_RANGE))

    def _sensors(self):
        """One Sensor per joint role, plus current; PWM is quantised only."""
        passive = AS5048A if self.description.finger_type == 'compliant' else POTENTIOMETER_ADC
        return dict(actuator=SERVO_ENCODER, passive=passive,
                    current=Sensor(self.servo_model.current_unit, 1.5),
                    pwm=Sensor(self.servo_model.pwm_unit, 0.0))

    # ---------------------------------------------------------------- commands
    def grip(self, closed: bool):
        """Close (True) or open (False) the simulated grasp from the next step on (a new grasp: a
        grasp lost before is forgotten)."""
        self.closed = bool(closed)
        self.lost = None                 # a new grasp
        self._state_before = None
        self._reconfiguring = True
        self.pad_anchors = None          # the pads leave or find the skin: no friction meanwhile

    def set_grip_torque(self, torque_limit):
        """The servos' torque limit τmax [N·m], one for all or one per finger, from the next
        step on: how hard the grasp squeezes (eq. 6 saturates there while it is closed)."""
        limit = np.broadcast_to(np.asarray(torque_limit, dtype=float), (self.n,)).copy()
        if not (np.isfinite(limit).all() and (limit >= 0).all()):
            raise ValueError(f'torque limit must be finite and >= 0 N·m, got {torque_limit!r}')
        self.torque_limit = limit

    def _inputs(self, wrench, dt, dynamics):
        servo = self.config.servo
        return StepInputs(
            wrench=np.asarray(wrench, dtype=float),
            servo_target=servo.closed_target if self.closed else servo.open_target,
            torque_limit=self.torque_limit, dt=dt,
            theta_a_prev=self.theta_a_prev, theta_a_prev2=self.theta_a_prev2,
            anchors=self.anchors, dynamics=dynamics, pad_anchors=self.pad_anchors)

    # ---------------------------------------------------------------- stepping
    def step(self, t: float, human_wrench=None, gripper_pose_offset=None) -> SimSample:
        """Advance to time t [s] and return the sample taken then.

        human_wrench: (3,) [Fx, Fz, Tz] to apply instead of the profile's; ignored (zero)
        while the grasp is open. gripper_pose_offset: (3,) [x, z, φ] displacement of the
        gripper from where the person's arm holds the limb (gripper frame): the arm's
        spring then pulls the limb toward −offset; it holds until another is given.
        Non-finite inputs raise ValueError and leave the simulator as it was.
        """
        t = float(t)
        dt = 1.0 / self.rate_hz if self.last_t is None else t - self.last_t
        if not (math.isfinite(t) and dt > 0):
            raise ValueError(f'time must increase: step({t}) after step({self.last_t})')
        if self.lost:
            raise SimulationError(self.lost)
        wrench = self.profile.sample(t) if human_wrench is None else np.asarray(human_wrench, float)
        if wrench.shape != (3,) or not np.isfinite(wrench).all():
            raise ValueError(f'human_wrench must be 3 finite numbers [Fx, Fz, Tz], got {human_wrench!r}')
        if gripper_pose_offset is not None:
            offset = np.asarray(gripper_pose_offset, dtype=float)
            if offset.shape != (3,) or not np.isfinite(offset).all():
                raise ValueError(f'gripper_pose_offset must be 3 finite numbers [x, z, φ], '
                                 f'got {gripper_pose_offset!r}')
            self.pose_reference = -offset
        if not self.closed:
            wrench = np.zeros(3)
        if not self.twist_held:
            wrench = wrench * (1.0, 1.0, 0.0)
        theta_a_start = self.theta_a_prev.copy()
        reconfiguring = self._reconfiguring
        state, ev = self._solve(wrench, dt)
        self._state_before = None if self.slipping else self.state
        self.state, self.last_evaluation, self.last_t = state, ev, t
        self.theta_a_prev = theta_a_start      # substeps may have moved it: a sample ago is here
        speed = self._update_memory(state, dt)
        if reconfiguring:
            self._anchor_skin()
        return self._sample(t, state, ev, speed)

    def _solve(self, wrench, dt):
        """Newton from the previous sample; on failure, the same step in 2 and 4 substeps of
        the wrench; failing that (a large reconfiguration: the grasp opening, contact lost),
        damped pseudo-time steps to the new static equilibrium (`GraspPhysics.settle`). If there
        is no equilibrium at all, the grasp cannot resist that much: the person's limb
        slides along the force the grasp does not hold (`_slide`, `self.slipping` is set)."""
        dynamics = self.realism.servo_dynamics
        previous = self._previous_wrench
        bias = self._hold_bias(self.pose_reference)
        self.slipping = False
        attempt = self._attempt(previous, wrench, bias, dt, dynamics)
        if attempt is None and self._reconfiguring:
            # A static equilibrium (no servo dynamics: they would lend the settling a
            # damping force that is gone at the next sample).
            try:
                state, ev, it = self.physics.settle(self.state, self._inputs(wrench + bias, dt, False))
                self.iterations += it
                attempt = state, ev
            except SimulationError:
                pass
        if attempt is None:
            self.slipping = True
            attempt = self._slide(previous, wrench, bias, dt, dynamics)
        self._previous_wrench = np.asarray(wrench, dtype=float)
        self._reconfiguring = False
        return attempt

    def _slide(self, previous, wrench, bias, dt, dynamics):
        """(state, evaluation) of a sample whose wrench no equilibrium holds: the limb moves on
        from where it is, along the force the grasp does not hold, against the person's arm
        (its viscous damping ARM_DAMPING: the net force on the limb is its speed times that),
        every sliding pad at its friction cone. A limb that no pad touches any more, out past
        the fingers, has left the grasp: SimulationError, and so is every later step until
        `grip` grasps again."""
        attempt = self._attempt(previous, wrench, bias, dt, dynamics, pieces=(1, 2, 4, 8, 16),
                                arm_damping=ARM_DAMPING)
        if attempt is None:
            out = (self.state[3 * self.n:] - self.rest_pose) * 1e3
            self.lost = (f'{self.description.name}: no equilibrium even with the limb sliding (it is '
                         f'{out[0]:.1f} mm, {out[1]:.1f} mm out): the grasp is lost')
        elif not (attempt[1].pad_force > 0).any() and self._out_of_grasp(attempt[0]):
            self.lost = (f'{self.description.name}: the forearm slid out of the grasp (no pad touches '
                         f'it): the grasp is lost')
        if self.lost:
            # Every later step says so at once, until grip() makes a new grasp.
            self.lost += f' (at t = {self.last_t + dt:.2f} s; grip() grasps again)' if self.last_t is not None else ''
            raise SimulationError(self.lost)
        return attempt

    def _attempt(self, previous, wrench, bias, dt, dynamics, pieces=(1, 2, 4, 8), arm_damping=None):
        """(state, evaluation) for `wrench`, reached from `previous` in so many substeps; None.
        With `arm_damping` (x, z, φ) the limb's balance has the person's arm damping its motion
        over each substep: no static equilibrium, the limb moves."""
        saved = (self.anchors.copy(), self.theta_a_prev.copy(), self.theta_a_prev2.copy(),
                 None if self.pad_anchors is None else self.pad_anchors.copy())
        if self._state_before is not None and arm_damping is None:
            # Predictor: the smooth motion of the last two samples, extrapolated.
            try:
                guess = 2 * self.state - self._state_before
                state, ev, it = self.physics.solve(guess, self._inputs(wrench + bias, dt, dynamics),
                                                   max_iter=SAMPLE_ITERATIONS)
                self.iterations += it
                return state, ev
            except SimulationError:
                pass
        for count in pieces:
            state = self.state
            try:
                for k in range(1, count + 1):
                    w = previous + (wrench - previous) * k / count
                    inputs = self._inputs(w + bias, dt / count if dynamics else dt, dynamics)
                    if arm_damping is None:
                        state, ev, it = self.physics.solve(state, inputs, max_iter=SAMPLE_ITERATIONS)
                    else:
                        relax = self._slide_damping(arm_damping, dynamics) * count / dt
                        state, ev, it = self.physics.solve(state, inputs, max_iter=SLIDE_ITERATIONS, relax=relax)
                    self.iterations += it
                    if k < count:
                        self._update_memory(state, dt / count)
                return state, ev
            except SimulationError:
                self.anchors, self.theta_a_prev, self.theta_a_prev2, self.pad_anchors = (
                    None if a is None else a.copy() for a in saved)
        return None

    def _out_of_grasp(self, state):
        """The forearm has moved further from its rest grasp than its own half-thickness: out
        past the fingers (a forearm the closing fingers have not reached yet is not)."""
        out = state[3 * self.n:3 * self.n + 2] - self.rest_pose[:2]
        return bool(np.hypot(*out) > self.limb.semi_z)

    def _slide_damping(self, arm_damping, dynamics):
        """Per state variable [N·m·s/rad at a joint, N·s/m, N·m·s/rad on the limb]: the arm's on
        the limb; without servo dynamics (eq. 5 off) the servo's back-EMF damping B_m at θa too,
        which a finger snapping open under the slide needs (it has no other speed)."""
        joints = np.zeros((self.n, 3))
        if not dynamics:
            joints[:, 0] = self.config.servo.damping
        return np.concatenate([joints.ravel(), np.asarray(arm_damping, dtype=float)])

    def _hold_bias(self, reference):
        """The arm's spring is −k·pose in physics; a moved reference adds +k·reference."""
        return np.asarray(self.config.hold_stiffness) * (reference + 0.0)

    def _update_memory(self, state, dt, first=False):
        q, _ = split_state(state, self.n)
        speed = (q[:, 0] - self.theta_a_prev) / dt
        self.theta_a_prev2 = q[:, 0].copy() if first else self.theta_a_prev
        self.theta_a_prev = q[:, 0].copy()
        cfg = self.config
        k_f = np.array([cfg.servo_friction.stiffness, cfg.passive_friction.stiffness, cfg.passive_friction.stiffness])
        slip = np.array([cfg.servo_friction.torque, cfg.passive_friction.torque, cfg.passive_friction.torque]) / k_f
        self.anchors = q - np.clip(q - self.anchors, -slip, slip)
        if self.pad_anchors is not None:
            self.pad_anchors = self.physics.stick_slip(state, self.pad_anchors)
        return 0.0 if first else speed

    def _anchor_skin(self):
        """The skin sticks to the pads where they rest now (after the grasp settles)."""
        if self.config.skin.mu > 0:
            self.pad_anchors = self.physics.stick_slip(self.state)

    # ---------------------------------------------------------------- read-out
    def true_wrench(self, ev=None) -> np.ndarray:
        """[Fx, Fz, Tz] the limb exerts on the gripper (fingers and palm), gripper frame."""
        ev = self.last_evaluation if ev is None else ev
        total = ev.limb_terms.sum(-2).copy()
        total[1] += ev.palm_force
        return -total

    def _sample(self, t, state, ev, speed) -> SimSample:
        q, pose = split_state(state, self.n)
        r = self.realism
        rng = self.rng_sensor
        read = dict(quantise=r.quantisation, noisy=r.noise)
        measured = np.empty_like(q)
        measured[:, 0] = self.sensors['actuator'].read(q[:, 0], rng, **read)
        measured[:, 2] = self.sensors['passive'].read(q[:, 2], rng, **read)
        if self.description.finger_type == 'compliant':
            measured[:, 1] = self.sensors['passive'].read(q[:, 1], rng, **read)
        else:  # θ1 is not measured: the driver computes it from the five-bar loop
            measured[:, 1] = five_bar_theta1(self.description.geometry, measured[:, 0], measured[:, 2])
        motor_torque = ev.servo_torque
        sliding = (ev.pad_force > 0) & (np.abs(ev.pad_tangential) >= (1 - 1e-6) * self.config.skin.mu * ev.pad_force) \
            if self.pad_anchors is not None else np.zeros_like(ev.pad_force, dtype=bool)
        current = self.sensors['current'].read(self.servo_model.current(motor_torque), rng, **read)
        pwm = self.sensors['pwm'].read(self.servo_model.pwm(motor_torque, speed), rng, **read)
        return SimSample(
            stamp_ns=int(round(t * 1e9)), joints=measured, current=current, pwm=np.clip(pwm, -1, 1),
            true_wrench=self.true_wrench(ev), limb_displacement=pose - self.rest_pose,
            true_joints=q.copy(), closed=self.closed, slipping=bool(self.slipping or sliding.any()),
            pads_sliding=sliding)
