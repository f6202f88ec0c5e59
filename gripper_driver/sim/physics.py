"""Quasi-static equilibrium of the fingers and the grasped forearm. Pure numpy.

Bodies and coordinates
----------------------
* Each finger i has three joint coordinates q_i = (θa, θ1, θ2), in the finger-plane frame
  of `gripper_model.kinematics` (origin at the proximal joint O1, complex points).
* The forearm is a rigid cylinder along gripper Y with an elliptical cross-section
  (semi-axes `limb.semi_x`, `limb.semi_z`) and a soft surface; its pose in the grasp is
  (x, z, φ): translation in the fingers' plane and yaw φ about gripper Z (the motion a
  twist produces; the cross-section at a finger's y_i is centred at x − y_i tan φ).
  Its other three motions (along Y, pitch, roll) are held by the person: the forces and
  torques on those axes are reactions the gripper does not observe.

Finger frame -> gripper frame (checked against `AnalyticalModel.wrench`): a finger of
`side` s has its base O1 at (x, z) = (−s·base_x, base_z) and its finger-plane real axis
along −s·X, its imaginary axis along +Z. With that map, the estimator's
Fx = Σ s·Re(f n) is the X force of the limb on the fingers and Tz = −Σ y_i Fx_i its
moment about Z: the human's wrench on the gripper.

Forces (the same physics as `force_estimator/analytical.py`)
-------------------------------------------------------------
* Elastic link S2 (P3-P2): f_S2 = k2 (l2 − c), pushing P2 along (P2 − P3)/c and the
  lever tip P3 the other way. For a rigid-coupler finger the coupler is the same element
  with the stiffness `rigid_coupler_stiffness` and rest length c (a five-bar loop
  closed by a very stiff link).
* Return spring S1 (O1-P2), compliant fingers: with the estimator's documented sign, the
  force on P2 is −k1 (l1 − h) P2/h. Rigid fingers: an extension spring pulling P2 toward
  O1 with k (h − l0) for h > l0 (the 2020 paper's 164 N/m; l0 is not published, see
  `SimConfig.rigid_return_rest_length`).
* Servo (eq. 6 of the 2020 paper): τm = clip(Kp (θ_target − θa), ±τmax) on the lever.
* Contact, penalty model: each phalanx carries a pad at its contact point c1 / c2 on
  its inner face (w/2 from the axis). The pad presses the soft forearm along the
  phalanx's inner normal n with f = k_c δ (stiffening by `bone_ratio` beyond the soft
  tissue depth), δ the depth of the undeformed cross-section beyond the pad, measured
  along n. The limb pushes the finger with −f n at the pad; so the generalised contact
  forces are exactly the estimator's J_nᵀ f_n:
  Q1 = −(c1 f1 + (a cos θ2 + c2) f2), Q2 = −c2 f2.
* Joint limits (Liarokapis & Dollar 2016, eq. 8) as stiff penalty torques; optional palm contact (a
  plane at z = palm_z the limb cannot pass, unseen by the estimator); a weak spring of
  the person's arm holding the limb near its rest pose, so the limb is defined when no
  finger touches it.
* Friction and hysteresis (realism): at θ1, θ2 and the servo gearbox, a stick-slip
  (Prandtl) element τ_f = −clip(k_f (θ − anchor), ±τ_c) whose anchor follows the joint
  when it slips; servo dynamics (eq. 5): −J_m θ̈a − B_m θ̇a by implicit Euler.

Equilibrium (Liarokapis & Dollar 2016, eqs. 3-10)
---------------------------------
The state z = (q_1..q_F, x, z, φ) is found where the generalised force residual
E = −∇V + Jᵀf (eq. 3) of every finger joint and the limb's balance G f = −f_ext (eq. 6)
vanish, with f the penalty contact forces (frictionless pads: eq. 7 holds with zero
tangential force; eqs. 9-10 by the penalty). `solve` does damped Newton steps on the
stacked residual with a finite-difference Jacobian that exploits the structure (finger i's
residual depends on q_i and the limb pose only), warm-started from the previous sample
and reusing the last Jacobian while it converges fast: about three residual evaluations
per sample.
"""
import cmath
import math
from dataclasses import dataclass

import numpy as np

from gripper_model.description import GripperDescription
from gripper_model.kinematics import servo_axis

# Newton stops when every residual is below TOLERANCE times its scale (1 mN·m at a joint,
# 10 mN and 1 mN·m on the limb): 0.1 µN·m at a joint (5 µN at a pad), 1 µN and 0.1 µN·m
# on the limb, far below what one count of any sensor resolves.
TOLERANCE = 1e-4
JOINT_TOLERANCE = 1e-7       # N·m
LIMB_FORCE_TOLERANCE = 1e-6  # N
LIMB_TORQUE_TOLERANCE = 1e-7  # N·m


class SimulationError(RuntimeError):
    """No equilibrium found (the grasp cannot hold the applied wrench)."""


@dataclass(frozen=True)
class Limb:
    """The forearm's cross-section in the fingers' plane and its soft tissue."""

    semi_x: float = 0.0306          # m, lateral semi-axis (perimeter 17.7 cm, aspect 1.25)
    semi_z: float = 0.0245          # m
    contact_stiffness: float = 865.0  # N/m per pad (see docs/simulator.md)
    tissue_depth: float = 0.010     # m of soft tissue before the pad feels bone
    bone_ratio: float = 20.0        # stiffening beyond tissue_depth

    @property
    def perimeter(self) -> float:
        return ellipse_perimeter(self.semi_x, self.semi_z)


def ellipse_perimeter(a: float, b: float) -> float:
    """Ramanujan's second approximation (relative error < 1e-9 at these aspect ratios)."""
    h = ((a - b) / (a + b)) ** 2
    return math.pi * (a + b) * (1 + 3 * h / (10 + math.sqrt(4 - 3 * h)))


def limb_from_perimeter(perimeter: float, aspect: float, **kw) -> Limb:
    """A Limb of the given perimeter [m] and lateral/vertical aspect ratio."""
    semi_z = perimeter / ellipse_perimeter(aspect, 1.0)
    return Limb(semi_x=aspect * semi_z, semi_z=semi_z, **kw)


@dataclass(frozen=True)
class Friction:
    """A stick-slip element: Coulomb torque `torque` [N·m], pre-sliding stiffness [N·m/rad]."""

    torque: float = 0.0
    stiffness: float = 5.0


@dataclass(frozen=True)
class SkinFriction:
    """Each pad's friction on the skin: |f_t| <= mu f_n, stiffness before sliding [N/m].

    mu = 0 is a frictionless pad."""

    mu: float = 0.0
    stiffness: float = 600.0


@dataclass(frozen=True)
class Servo:
    """Eq. 6 position control with torque limit, eq. 5 dynamics (J_m, B_m)."""

    kp: float                 # N·m/rad
    torque_limit: float       # τmax [N·m]
    closed_target: float      # θ_closed [rad]
    open_target: float        # θ_open [rad]
    inertia: float = 0.0      # J_m reflected to the output [kg·m²]
    damping: float = 0.0      # B_m [N·m·s/rad]


@dataclass(frozen=True)
class PhysicsConfig:
    base_x: float                     # m, |x| of each finger's O1
    base_z: float                     # m, z of each finger's O1 (grasp centre at 0)
    limb: Limb
    servo: Servo
    joint_low: tuple                  # (θa, θ1, θ2) lower limits [rad]
    joint_high: tuple
    joint_limit_stiffness: float = 20.0       # N·m/rad
    return_rest_length: float | None = None   # rigid fingers' S1 rest length [m]
    rigid_coupler_stiffness: float = 2.0e5    # N/m
    palm_z: float | None = None       # m; None: no palm contact
    palm_stiffness: float = 2.0e4     # N/m
    hold_stiffness: tuple = (5.0, 5.0, 0.05)  # N/m, N/m, N·m/rad: the person's arm
    passive_friction: Friction = Friction()   # θ1, θ2 (and hysteresis)
    servo_friction: Friction = Friction()     # gearbox Coulomb friction at θa
    skin: SkinFriction = SkinFriction()       # the pads' friction cone on the forearm


@dataclass
class StepInputs:
    """What is held fixed while one sample's equilibrium is solved."""

    wrench: np.ndarray            # (3,) human's [Fx, Fz, Tz] on the limb, gripper frame
    servo_target: float
    torque_limit: float
    dt: float
    theta_a_prev: np.ndarray      # (F,) θa one and two samples ago (servo dynamics)
    theta_a_prev2: np.ndarray
    anchors: np.ndarray           # (F, 3) friction anchors for θa, θ1, θ2
    dynamics: bool = False
    pad_anchors: np.ndarray | None = None   # (F, 2, 2) where each pad's skin sticks; None: no skin friction


@dataclass
class Evaluation:
    """Everything about one state, batched over leading axes (..., F)."""

    finger_residual: np.ndarray   # (..., F, 3) generalised forces [N·m]
    limb_terms: np.ndarray        # (..., F, 3) each finger's contact wrench on the limb
    limb_residual: np.ndarray     # (..., 3) net wrench on the limb [N, N, N·m]
    pad_depth: np.ndarray         # (..., F, 2) δ of proximal / distal pad [m]
    pad_force: np.ndarray         # (..., F, 2) f_n [N]
    pad_tangential: np.ndarray    # (..., F, 2) f_t on the limb along the phalanx [N]
    pad_slide: np.ndarray         # (..., F, 2) s: the skin's stretch along each pad [m] (0: no friction)
    servo_torque: np.ndarray      # (..., F) τm commanded by eq. 6 [N·m]
    friction: np.ndarray          # (..., F, 3) friction torques [N·m]
    palm_force: np.ndarray        # (...,) [N]


def _clip(x, lo, hi):
    return np.minimum(np.maximum(x, lo), hi)


class GraspPhysics:
    """The residual of one gripper description holding one limb, and its Newton solver."""

    def __init__(self, description: GripperDescription, config: PhysicsConfig):
        self.description = description
        self.config = config
        self.n = description.n_fingers
        geo = description.geometry
        self.geo = geo
        self.side = np.array([p.side for p in description.layout], dtype=float)
        self.y = np.array([p.y for p in description.layout], dtype=float)
        self.servo_axis = servo_axis(geo)
        self.b_rot = geo.b * cmath.exp(-1j * geo.psi)
        if description.finger_type == 'compliant':
            self.k2, self.l2 = description.elastic_link.stiffness, description.elastic_link.rest_length
            self.k1, self.l1 = description.return_spring.stiffness, description.return_spring.rest_length
            self.estimator_s1 = True
        else:
            self.k2, self.l2 = config.rigid_coupler_stiffness, geo.c
            self.k1 = description.return_spring.stiffness if description.return_spring else 0.0
            self.l1 = config.return_rest_length
            self.estimator_s1 = False
        self.low = np.array(config.joint_low, dtype=float)
        self.high = np.array(config.joint_high, dtype=float)
        self._jacobian_cache = None
        self._side_column = -self.side[:, None]
        self._friction_stiffness = np.array([config.servo_friction.stiffness, config.passive_friction.stiffness,
                                             config.passive_friction.stiffness])
        self._friction_torque = np.array([config.servo_friction.torque, config.passive_friction.torque,
                                          config.passive_friction.torque])
        self._hold = np.asarray(config.hold_stiffness, dtype=float)
        # 1 mN·m at a joint, 10 mN on the limb, 1 mN·m about Z: comparable "small" amounts.
        self._scale = np.concatenate([np.full(3 * self.n, 1e-3), [1e-2, 1e-2, 1e-3]])

    # ----------------------------------------------------------------- geometry
    def to_gripper(self, points):
        """Finger-plane complex points (..., F, K) -> gripper (x, z) arrays."""
        c = self.config
        return self._side_column * (c.base_x + points.real), c.base_z + points.imag

    def pads(self, q, d1=None, d2=None):
        """Pad points and inner normals (finger frame) of both phalanges: (..., F, 2) complex.

        d1, d2: the phalanges' unit directions, if already computed."""
        geo = self.geo
        if d1 is None:
            d1 = np.exp(1j * q[..., 1])
            d2 = d1 * np.exp(1j * q[..., 2])
        normal = np.stack([d1, d2], -1) * 1j
        pad = normal * (0.5 * geo.w)
        pad[..., 0] += geo.c1 * d1
        pad[..., 1] += geo.a * d1 + geo.c2 * d2
        return pad, normal

    def pad_depth(self, q, pose, d1=None, d2=None):
        """δ (..., F, 2): depth of the limb's undeformed section beyond each pad, along n."""
        lim = self.config.limb
        pad, normal = self.pads(q, d1, d2)
        px, pz = self.to_gripper(pad)
        nx, nz = self._side_column * normal.real, normal.imag
        x, z, phi = pose[..., 0], pose[..., 1], pose[..., 2]
        cx = x[..., None, None] - (self.y * np.tan(phi)[..., None])[..., None]
        cz = z[..., None, None]
        ax = lim.semi_x / np.cos(phi)[..., None, None]
        az = lim.semi_z
        dx, dz = px - cx, pz - cz
        alpha = (nx / ax) ** 2 + (nz / az) ** 2
        beta = 2 * (dx * nx / ax ** 2 + dz * nz / az ** 2)
        kappa = (dx / ax) ** 2 + (dz / az) ** 2 - 1
        disc = beta ** 2 - 4 * alpha * kappa
        t_near = (-beta - np.sqrt(np.maximum(disc, 0.0))) / (2 * alpha)
        depth = np.where(disc > 0, np.maximum(-t_near, 0.0), 0.0)
        return depth, (px, pz, nx, nz)

    def pad_slide(self, q, pose, px, pz, d1, d2, anchors):
        """(s, tx, tz): each pad's skin stretch along its tangent (the phalanx direction,
        gripper frame) [m], and that tangent. `anchors` (..., F, 2, 2): where the skin stuck
        to each pad, as an offset [x, z] from the limb section's centre; s is how far that
        skin point now lies along the tangent from the pad. A pad that turns or rolls on
        the skin stretches nothing; only the limb moving past the pad does."""
        t = np.stack([d1, d2], -1)
        tx, tz = self._side_column * t.real, t.imag
        x, z, phi = pose[..., 0], pose[..., 1], pose[..., 2]
        cx = x[..., None, None] - (self.y * np.tan(phi)[..., None])[..., None]
        cz = z[..., None, None]
        return (cx + anchors[..., 0] - px) * tx + (cz + anchors[..., 1] - pz) * tz, tx, tz

    def stick_slip(self, state, anchors=None):
        """The skin anchors (F, 2, 2) after a sample at `state`: a pad whose skin stretch
        exceeds what its friction cone holds (mu f_n) slid, and its anchor follows it; none
        given: the skin sticks to each pad where it touches now."""
        q, pose = split_state(state, self.n)
        d1 = np.exp(1j * q[..., 1])
        d2 = d1 * np.exp(1j * q[..., 2])
        depth, (px, pz, _, _) = self.pad_depth(q, pose, d1, d2)
        x, z, phi = pose
        offset = np.stack([px - (x - self.y * math.tan(phi))[:, None], pz - z], -1)
        if anchors is None:
            return offset
        stretch, tx, tz = self.pad_slide(q, pose, px, pz, d1, d2, anchors)
        reach = self.config.skin.mu * self.contact_force(depth) / self.config.skin.stiffness
        held = _clip(stretch, -reach, reach)
        return offset + held[..., None] * np.stack([tx, tz], -1)

    def contact_force(self, depth):
        lim = self.config.limb
        extra = np.maximum(depth - lim.tissue_depth, 0.0)
        return lim.contact_stiffness * (depth + (lim.bone_ratio - 1.0) * extra)

    # ----------------------------------------------------------------- residual
    def evaluate(self, state, inputs: StepInputs) -> Evaluation:
        """Residuals of states (..., 3F+3)."""
        geo, cfg = self.geo, self.config
        state = np.asarray(state, dtype=float)
        q = state[..., :3 * self.n].reshape(state.shape[:-1] + (self.n, 3))
        pose = state[..., 3 * self.n:]
        ta, t1, t2 = q[..., 0], q[..., 1], q[..., 2]

        d1 = np.exp(1j * t1)
        d2 = d1 * np.exp(1j * t2)
        p1 = geo.a * d1
        p2 = p1 + d2 * self.b_rot
        lever = geo.d * np.exp(1j * ta)
        p3 = self.servo_axis + lever
        link = p2 - p3
        c = np.abs(link)
        f_s2 = self.k2 * (self.l2 - c)
        force_p2 = f_s2 * link / c
        h = np.abs(p2)
        if self.estimator_s1:
            force_p2 = force_p2 - self.k1 * (self.l1 - h) * p2 / h
        elif self.k1:
            force_p2 = force_p2 - self.k1 * np.maximum(h - self.l1, 0.0) * p2 / h
        q1 = (np.conj(p2) * force_p2).imag
        q2 = (np.conj(p2 - p1) * force_p2).imag
        tau_load = (np.conj(lever) * (f_s2 * link / c)).imag

        depth, (px, pz, nx, nz) = self.pad_depth(q, pose, d1, d2)
        f = self.contact_force(depth)
        f1, f2 = f[..., 0], f[..., 1]
        q1 = q1 - geo.c1 * f1 - (geo.a * np.cos(t2) + geo.c2) * f2
        q2 = q2 - geo.c2 * f2
        ft = np.zeros_like(f)
        slide = tx = tz = 0.0
        if inputs.pad_anchors is not None and cfg.skin.mu > 0:
            slide, tx, tz = self.pad_slide(q, pose, px, pz, d1, d2, inputs.pad_anchors)
            # Coulomb with pre-sliding stiffness: the skin sticks at its anchor until the
            # tangential force reaches mu f_n, then slides (the anchor follows: `stick_slip`).
            bound = cfg.skin.mu * f
            ft = -_clip(cfg.skin.stiffness * slide, -bound, bound)
            half_w = 0.5 * geo.w
            q1 = q1 + ft[..., 0] * half_w + ft[..., 1] * (half_w - geo.a * np.sin(t2))
            q2 = q2 + ft[..., 1] * half_w

        servo_torque = _clip(cfg.servo.kp * (inputs.servo_target - ta),
                             -inputs.torque_limit, inputs.torque_limit)
        qa = servo_torque - tau_load
        if inputs.dynamics:
            dt = inputs.dt
            qa = qa - cfg.servo.inertia * (ta - 2 * inputs.theta_a_prev + inputs.theta_a_prev2) / dt ** 2 \
                    - cfg.servo.damping * (ta - inputs.theta_a_prev) / dt
        generalised = np.stack([qa, q1, q2], -1)
        limit = cfg.joint_limit_stiffness * (np.maximum(self.low - q, 0.0) - np.maximum(q - self.high, 0.0))
        tau_c = self._friction_torque
        friction = -_clip(self._friction_stiffness * (q - inputs.anchors), -tau_c, tau_c)
        finger_residual = generalised + limit + friction

        # The pads' push on the limb: f n in gripper frame, moment about Z = −y Fx.
        fx = (f * nx + ft * tx).sum(-1)
        fz = (f * nz + ft * tz).sum(-1)
        limb_terms = np.stack([fx, fz, -self.y * fx], -1)
        z = pose[..., 1]
        palm = np.zeros_like(z)
        if cfg.palm_z is not None:
            palm = cfg.palm_stiffness * np.maximum(cfg.palm_z - (z - cfg.limb.semi_z), 0.0)
        limb_residual = limb_terms.sum(-2) + inputs.wrench - self._hold * pose
        limb_residual[..., 1] += palm
        return Evaluation(finger_residual, limb_terms, limb_residual, depth, f, ft, slide,
                          servo_torque, friction, palm)

    # ------------------------------------------------------------------- solver
    def residual_scale(self):
        return self._scale

    def _residual_vector(self, ev: Evaluation):
        r = np.concatenate([ev.finger_residual.reshape(ev.finger_residual.shape[:-2] + (-1,)),
                            ev.limb_residual], -1)
        return r / self.residual_scale()

    def jacobian(self, state, inputs, base: Evaluation):
        """Scaled residual Jacobian by forward differences, 7 evaluations in one batch."""
        n, m = self.n, 3 * self.n + 3
        steps = np.array([1e-7, 1e-7, 1e-7, 1e-8, 1e-8, 1e-7])
        batch = np.repeat(state[None], 6, 0)
        for k in range(3):
            batch[k, k:3 * n:3] += steps[k]
        for k in range(3):
            batch[3 + k, 3 * n + k] += steps[3 + k]
        ev = self.evaluate(batch, inputs)
        jac = np.zeros((m, m))
        # Finger coordinates: finger i's residual and limb terms change only through q_i.
        d_res = (ev.finger_residual[:3] - base.finger_residual) / steps[:3, None, None]   # (k, F, j)
        d_limb = (ev.limb_terms[:3] - base.limb_terms) / steps[:3, None, None]
        rows = 3 * np.arange(n)[:, None, None] + np.arange(3)[None, :, None]         # (F, j, 1)
        cols = 3 * np.arange(n)[:, None, None] + np.arange(3)[None, None, :]         # (F, 1, k)
        jac[rows, cols] = d_res.transpose(1, 2, 0)
        jac[3 * n:, :3 * n] = d_limb.transpose(2, 1, 0).reshape(3, 3 * n)
        # Limb coordinates: everything changes.
        jac[:3 * n, 3 * n:] = ((ev.finger_residual[3:] - base.finger_residual).reshape(3, -1)
                               / steps[3:, None]).T
        jac[3 * n:, 3 * n:] = ((ev.limb_residual[3:] - base.limb_residual) / steps[3:, None]).T
        return jac / self._scale[:, None]

    def solve(self, state, inputs: StepInputs, tol=TOLERANCE, max_iter=40, relax=None):
        """Equilibrium state near `state`; raises SimulationError if Newton does not converge.

        tol applies to the scaled residual (max |r| / scale): see TOLERANCE.
        `relax` (a pseudo-time damping per variable, in residual units per state unit)
        adds −relax·(state − start) to the residual: a pseudo-transient step that
        `settle` uses to find a first grasp from far away. Returns (state, evaluation,
        iterations).
        """
        start = np.array(state, dtype=float)
        state = start.copy()
        scale = self.residual_scale()
        damp = None if relax is None else np.asarray(relax, dtype=float) / scale

        def residual(ev, s):
            r = self._residual_vector(ev)
            return r if damp is None else r - damp * (s - start)

        ev = self.evaluate(state, inputs)
        r = residual(ev, state)
        norm = np.abs(r).max()
        max_step = np.concatenate([np.full(3 * self.n, 0.1), [0.005, 0.005, 0.1]])
        # Chord steps: a Jacobian (the last sample's, to begin with) is reused while it
        # shrinks the residual at least fourfold per step; else a fresh one is taken.
        jac = self._jacobian_cache if damp is None else None
        fresh = False
        for it in range(max_iter):
            if norm < tol:
                if damp is None:
                    self._jacobian_cache = jac
                return state, ev, it
            if jac is None:
                jac = self.jacobian(state, inputs, ev)
                if damp is not None:
                    jac = jac - np.diag(damp)
                fresh = True
            try:
                step = -np.linalg.solve(jac, r)
            except np.linalg.LinAlgError:
                step = -np.linalg.lstsq(jac, r, rcond=None)[0]
            ratio = np.abs(step / max_step).max()
            if ratio > 1:
                step /= ratio
            if not fresh:
                trial = state + step
                ev_t = self.evaluate(trial, inputs)
                r_t = residual(ev_t, trial)
                n_t = np.abs(r_t).max()
                if n_t < 0.25 * norm:
                    state, ev, r, norm = trial, ev_t, r_t, n_t
                else:
                    jac = None
                continue
            lam = 1.0
            for _ in range(12):
                trial = state + lam * step
                ev_t = self.evaluate(trial, inputs)
                r_t = residual(ev_t, trial)
                n_t = np.abs(r_t).max()
                if n_t < norm or np.linalg.norm(r_t) < np.linalg.norm(r):
                    break
                lam *= 0.5
            if n_t < 0.25 * norm:
                fresh = False        # worth trying again as a chord
            else:
                jac = None
            state, ev, r, norm = trial, ev_t, r_t, n_t
        if norm < tol:
            return state, ev, max_iter
        raise SimulationError(f'no equilibrium after {max_iter} Newton iterations '
                              f'(largest scaled residual {norm:.3g})')

    def settle(self, state, inputs: StepInputs, tol=TOLERANCE, max_steps=400):
        """Equilibrium reached from far away by damped pseudo-time steps, then Newton.

        Damping of 0.05 N·m·s/rad per joint and 50 N·s/m on the limb, pseudo-step 20 ms:
        each step moves the bodies only as far as their forces pull them in that time, so
        contact onset and joint limits are crossed gently.
        """
        relax = np.concatenate([np.full(3 * self.n, 0.05), [50.0, 50.0, 0.05]]) / 0.02
        state = np.array(state, dtype=float)
        for _ in range(max_steps):
            new, ev, _ = self.solve(state, inputs, tol=tol, relax=relax)
            moved = np.abs(new - state).max()
            state = new
            if moved < 1e-6:
                break
        return self.solve(state, inputs, tol=tol)

    # ---------------------------------------------------------------- diagnostics
    def penetrations(self, state):
        """Depth of the fingers' other surface points in the limb (Liarokapis & Dollar 2016, eq. 10) [m].

        The points S_h: joints O1, O2 and the distal tip (at 2·c2, the distal phalanx's
        length being unpublished) on each phalanx's inner face. The depth is radial: how
        far inside the boundary the point lies along the ray from the section's centre.
        Returns (F, 3) depths (0 where outside).
        """
        geo = self.geo
        q = state[:3 * self.n].reshape(self.n, 3)
        pose = state[3 * self.n:]
        d1 = np.exp(1j * q[:, 1])
        d2 = d1 * np.exp(1j * q[:, 2])
        inner = 0.5 * geo.w
        points = np.stack([inner * 1j * d1, geo.a * d1 + inner * 1j * d1,
                           geo.a * d1 + 2 * geo.c2 * d2 + inner * 1j * d2], -1)
        px, pz = self.to_gripper(points)
        x, z, phi = pose
        cx = (x - self.y * math.tan(phi))[:, None]
        ax, az = self.config.limb.semi_x / math.cos(phi), self.config.limb.semi_z
        rho = np.sqrt(((px - cx) / ax) ** 2 + ((pz - z) / az) ** 2)
        # The boundary point on the same ray lies at 1/ρ of the point's distance.
        radius = np.sqrt(((px - cx) / rho) ** 2 + ((pz - z) / rho) ** 2)
        return np.maximum(1 - rho, 0.0) * radius


def split_state(state, n_fingers):
    state = np.asarray(state, dtype=float)
    return state[..., :3 * n_fingers].reshape(state.shape[:-1] + (n_fingers, 3)), state[..., 3 * n_fingers:]
