"""The grasp simulator's physics: same physics as the estimator, real equilibria, its API."""
import math
from dataclasses import replace

import numpy as np
import pytest

from force_estimator.analytical import AnalyticalModel
from gripper_driver.sim import PROFILES, GraspSimulator, Realism, SimulationError
from gripper_driver.sim.physics import JOINT_TOLERANCE, LIMB_FORCE_TOLERANCE, LIMB_TORQUE_TOLERANCE
from gripper_driver.sim.simulator import ARM_DAMPING, GEARBOX_FRICTION, PASSIVE_FRICTION
from gripper_model.description import load_description
from gripper_model.kinematics import finger_points, five_bar_theta1

FOUR = load_description('taislab_4f_compliant')
TWO = load_description('uma_2f_rigid')
RATE = 100.0


def run(description, profile, realism, seed=1, duration=6.0, every=1, until_lost=False):
    """Samples and (state, evaluation) of the simulator after each step; `until_lost`: up to
    the sample at which the forearm leaves the grasp, if it does."""
    sim = GraspSimulator(description, profile, seed, realism, duration=duration, rate_hz=RATE)
    samples, snapshots = [], []
    for k in range(int(duration * RATE)):
        try:
            samples.append(sim.step(k / RATE))
        except SimulationError:
            if not until_lost:
                raise
            break
        if k % every == 0:
            snapshots.append((sim.state.copy(), sim.last_evaluation))
    return sim, samples, snapshots


@pytest.mark.parametrize('profile', PROFILES)
def test_ideal_simulation_is_recovered_by_the_analytical_model(profile):
    """Friction and noise off: the estimator solves the simulator's physics the other way.

    Fx and Tz (the axes the 2022 paper's finger sums observe) within 2 % of the profile's
    range. Fz: the estimator's published sum (distal minus proximal z components) is not
    the z balance of the fingers, and the palm takes part of any push into it, so Fz is
    checked through the per-pad forces instead: the estimator's virtual-work normal forces
    must equal the simulator's penalty forces (to 1e-5 N: the solver's joint tolerance
    over the shortest moment arm, far below one sensor count's worth of force), and with
    the palm's reaction they must add up to the true Fz. The frictionless grasp holds
    `pull_free` for its first 2 s (about 10 N); the rest of the pull takes the forearm out.
    """
    sim, samples, snapshots = run(FOUR, profile, Realism.ideal(), until_lost=profile == 'pull_free')
    assert len(samples) >= 2 * RATE
    joints = np.array([s.joints for s in samples])
    truth = np.array([s.true_wrench for s in samples])
    estimate = AnalyticalModel(FOUR).wrench(joints)
    for axis in (0, 2):
        spread = np.ptp(truth[:, axis])
        assert spread > 0
        assert np.abs(estimate[:, axis] - truth[:, axis]).max() <= 0.02 * spread, axis

    statics = AnalyticalModel(FOUR).finger_statics(joints)
    pad_force = np.array([ev.pad_force for _, ev in snapshots])
    np.testing.assert_allclose(statics.proximal_force, pad_force[..., 0], atol=1e-5)
    np.testing.assert_allclose(statics.distal_force, pad_force[..., 1], atol=1e-5)
    palm = np.array([ev.palm_force for _, ev in snapshots])
    fz_fingers = -(statics.proximal_force * statics.proximal_normal.imag
                   + statics.distal_force * statics.distal_normal.imag).sum(-1)
    np.testing.assert_allclose(fz_fingers - palm, truth[:, 1], atol=1e-4)


def limb_balance(sim, state, ev, forces_prox, forces_dist, normals_prox, normals_dist):
    """Net wrench on the limb from independent sums: pads (normal and, with skin friction,
    tangential along each phalanx: the normal turned back by 90°), palm, person (profile +
    arm)."""
    side, y = sim.physics.side, sim.physics.y
    pads = forces_prox * normals_prox + forces_dist * normals_dist \
        + ev.pad_tangential[:, 0] * normals_prox / 1j + ev.pad_tangential[:, 1] * normals_dist / 1j
    fx = -side * pads.real
    fz = pads.imag
    pose = state[-3:]
    hold = -np.asarray(sim.config.hold_stiffness) * pose
    person = sim.profile.sample(sim.last_t) * (1, 1, 1 if sim.twist_held else 0)
    return np.array([fx.sum(), fz.sum() + ev.palm_force, -(y * fx).sum()]) + hold + person


@pytest.mark.parametrize('realism', [Realism.ideal(), Realism.full()], ids=['ideal', 'full'])
def test_equilibrium_of_every_body_in_the_compliant_gripper(realism):
    """Residual forces on each finger joint and on the limb, recomputed independently.

    Fingers: the estimator's kinetostatics gives the pad forces that balance the springs;
    they must equal the penalty forces, up to the friction torque at the joints (at most
    τ_c, divided by the shortest moment arm c2) and the Newton tolerance. The servo
    balances the elastic link's torque up to its dynamics and gearbox friction. Limb: the
    sum of all forces on it must vanish to the solver's tolerance (1e-6 N, 1e-7 N·m),
    summed independently here. No pad may press deeper than the soft tissue.
    """
    sim, samples, snapshots = run(FOUR, 'cross', realism, duration=4.0, every=7)
    model = AnalyticalModel(FOUR)
    friction = PASSIVE_FRICTION.torque if realism.friction else 0.0
    geo = FOUR.geometry
    for state, ev in snapshots:
        # The skin's shear at a pad acts with moment arm w/2 about its own joint, and the
        # distal pad's with at most a + w/2 about the proximal joint: the frictionless
        # estimator reads it as normal force.
        shear = np.abs(ev.pad_tangential).max(0)
        assert (np.abs(ev.pad_tangential) <= sim.config.skin.mu * ev.pad_force + 1e-12).all()
        # Q2 = c2 f2 is off by at most the joint friction τ_c and the shear's moment;
        # Q1 = c1 f1 + (a cos θ2 + c2) f2 by those plus what f2's error carries over.
        distal_tolerance = (JOINT_TOLERANCE + friction + shear[1] * geo.w / 2) / geo.c2
        proximal_tolerance = (JOINT_TOLERANCE + friction + shear[0] * geo.w / 2
                              + shear[1] * (geo.a + geo.w / 2)) / geo.c1 \
            + (geo.a + geo.c2) / geo.c1 * distal_tolerance
        q = state[:12].reshape(4, 3)
        st = model.finger_statics(q)
        assert np.abs(st.distal_force - ev.pad_force[:, 1]).max() <= distal_tolerance
        assert np.abs(st.proximal_force - ev.pad_force[:, 0]).max() <= proximal_tolerance
        assert np.abs(ev.finger_residual).max() <= JOINT_TOLERANCE
        assert np.abs(ev.friction).max() <= max(PASSIVE_FRICTION.torque, GEARBOX_FRICTION.torque) + 1e-12
        if not realism.servo_dynamics:
            np.testing.assert_allclose(st.actuator_torque, ev.servo_torque,
                                       atol=JOINT_TOLERANCE + GEARBOX_FRICTION.torque * realism.friction)
    # the limb, at the last sample (the profile is evaluated at sim.last_t)
    state, ev = snapshots[-1][0], sim.last_evaluation
    st = model.finger_statics(sim.state[:12].reshape(4, 3))
    net = limb_balance(sim, sim.state, ev, ev.pad_force[:, 0], ev.pad_force[:, 1],
                       st.proximal_normal, st.distal_normal)
    assert np.abs(net[:2]).max() <= LIMB_FORCE_TOLERANCE and abs(net[2]) <= LIMB_TORQUE_TOLERANCE
    depth = max(ev.pad_depth.max() for _, ev in snapshots)
    assert 0 < depth <= sim.limb.tissue_depth


@pytest.mark.parametrize('profile', ['push_x', 'pull_free'])
def test_equilibrium_and_five_bar_of_the_rigid_gripper(profile):
    """2-finger rigid gripper: the joint and limb residuals vanish, the coupler keeps its
    length (stiff link: stretch = force / 2e5 N/m, < 0.15 mm for forces under 30 N), the
    published θ1 is the five-bar value, and no part of a finger goes deeper into the
    forearm than its soft tissue (the contact model's tolerance); a pull free (up to 20 N)
    presses the pads onto the bone layer, 20 times stiffer, which stops them within 1 mm."""
    sim, samples, snapshots = run(TWO, profile, Realism.ideal(), duration=5.0, every=9)
    geo = TWO.geometry
    deepest = sim.limb.tissue_depth + (0.001 if profile == 'pull_free' else 0.0)
    for state, ev in snapshots:
        q = state[:6].reshape(2, 3)
        pts = finger_points(geo, q[:, 0], q[:, 1], q[:, 2])
        assert np.abs(np.abs(pts.p2 - pts.p3) - geo.c).max() < 1.5e-4
        assert np.abs(ev.finger_residual).max() <= JOINT_TOLERANCE
        assert np.abs(ev.limb_residual[:2]).max() <= LIMB_FORCE_TOLERANCE
        assert abs(ev.limb_residual[2]) <= LIMB_TORQUE_TOLERANCE
        assert ev.pad_depth.max() <= deepest
        assert sim.physics.penetrations(state).max() <= deepest
    joints = np.array([s.joints for s in samples])
    true_joints = np.array([s.true_joints for s in samples])
    np.testing.assert_allclose(joints[..., 1], five_bar_theta1(geo, joints[..., 0], joints[..., 2]))
    # The true θ1 differs by the coupler's stretch only: < 1.5e-4 m over the ~40 mm the
    # loop turns it about, < 3.75e-3 rad.
    assert np.abs(joints[..., 1] - true_joints[..., 1]).max() < 3.75e-3
    truth = np.array([s.true_wrench for s in samples])
    assert np.ptp(truth[:, 0 if profile == 'push_x' else 1]) > 3.0   # the person's pushes arrive


def test_realism_changes_the_readings_and_noise_is_seeded():
    """Full realism: quantised readings (multiples of one count), current and PWM from the
    servo model (current / stall current = torque / stall torque), and the same seed
    gives the same samples while another seed does not."""
    _, a, _ = run(FOUR, 'push_x', Realism.full(), seed=5, duration=1.0)
    _, b, _ = run(FOUR, 'push_x', Realism.full(), seed=5, duration=1.0)
    _, c, _ = run(FOUR, 'push_x', Realism.full(), seed=6, duration=1.0)
    ja, jb, jc = (np.array([s.joints for s in x]) for x in (a, b, c))
    assert np.array_equal(ja, jb) and not np.array_equal(ja, jc)
    counts = ja[..., 1:] / (2 * math.pi / 16384)
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)
    current = np.array([s.current for s in a])
    assert np.all(current > 0)        # the servos hold the grasp closed
    pwm = np.array([s.pwm for s in a])
    assert np.all((pwm > 0) & (pwm <= 1))


def test_grip_opens_and_closes_the_simulated_grasp():
    """grip(False): the fingers leave the limb (no contact force, ~no wrench on the
    gripper); grip(True): they close on it again and squeeze it as before."""
    sim = GraspSimulator(FOUR, 'hold', seed=0, realism=Realism.ideal(), duration=10.0)
    closed = sim.step(0.0)
    sim.grip(False)
    for k in range(1, 100):
        opened = sim.step(k / RATE)
    assert sim.last_evaluation.pad_force.max() == 0.0
    # Only the palm still touches, against the person's arm spring (5 N/m) over the few
    # millimetres the limb settled by: well under 0.1 N.
    assert np.abs(opened.true_wrench).max() < 0.1
    assert opened.joints[:, 0].max() < closed.joints[:, 0].min()
    sim.grip(True)
    for k in range(100, 250):
        again = sim.step(k / RATE)
    assert sim.last_evaluation.pad_force.min() > 0.5
    np.testing.assert_allclose(again.joints, closed.joints, atol=0.02)


def test_gripper_offset_loads_the_grasp():
    """Moving the gripper 5 mm sideways against an arm of 300 N/m: the arm pulls the limb
    back, and the fingers feel about 300 N/m x 5 mm = 1.5 N less what the limb's own
    motion in the grasp relieves (it moves toward the arm's rest point)."""
    sim = GraspSimulator(FOUR, 'hold', seed=0, realism=Realism.ideal(), hold_stiffness=(300, 300, 3))
    start = sim.step(0.0, human_wrench=(0, 0, 0))
    moved = sim.step(0.01, human_wrench=(0, 0, 0), gripper_pose_offset=(0.005, 0, 0))
    dfx = moved.true_wrench[0] - start.true_wrench[0]
    dx = moved.limb_displacement[0] - start.limb_displacement[0]
    assert dfx == pytest.approx(300 * (-0.005 - dx), rel=1e-6)
    assert -1.5 < dfx < -0.1


def test_realism_parse():
    assert Realism.parse('ideal') == Realism.ideal()
    assert Realism.parse('friction,noise') == Realism(False, True, True, False, False, False)
    with pytest.raises(ValueError, match='unknown realism'):
        Realism.parse('friction,wind')
    # the label is what parse reads back
    assert (Realism.ideal().label(), Realism.full().label()) == ('ideal', 'full')
    assert Realism.parse('friction,noise').label() == 'friction,noise'
    for text in ('ideal', 'full', 'noise,skin_friction'):
        assert Realism.parse(Realism.parse(text).label()) == Realism.parse(text)


def test_the_first_step_is_one_sample_period_like_any_other():
    # From the settled grasp, a push at the first sample moves it as the same push does
    # one sample after a quiet one: the servo's dynamics see one period either way.
    servo_only = Realism(True, False, False, False, False, False)
    first, later = (GraspSimulator(FOUR, 'hold', seed=1, realism=servo_only) for _ in range(2))
    pushed_first = first.step(0.0, human_wrench=(5.0, 0.0, 0.0))
    later.step(0.0, human_wrench=(0.0, 0.0, 0.0))
    pushed_later = later.step(1 / RATE, human_wrench=(5.0, 0.0, 0.0))
    np.testing.assert_allclose(pushed_first.true_joints, pushed_later.true_joints, rtol=0, atol=1e-9)
    np.testing.assert_allclose(pushed_first.true_wrench, pushed_later.true_wrench, rtol=0, atol=1e-9)


def test_a_sample_is_stamped_with_its_time():
    sim = GraspSimulator(FOUR, 'hold', seed=2)
    assert [sim.step(k / RATE).stamp_ns for k in range(3)] == [round(k / RATE * 1e9) for k in range(3)]


def test_the_default_profile_is_hold():
    default, hold = GraspSimulator(FOUR, seed=4), GraspSimulator(FOUR, 'hold', seed=4)
    assert default.profile.name == 'hold'
    for k in range(3):
        assert default.step(k / RATE).joints.tolist() == hold.step(k / RATE).joints.tolist()


def test_a_push_beyond_the_grasp_carries_the_forearm_along_it_out_of_the_grasp():
    """60 N sideways is more than the 4-finger grasp resists (its servos yield at 0.18 N·m,
    its pads slide on the skin): no equilibrium holds it, so the forearm moves along the
    push against the person's arm damping, the net force on it that damping times its speed
    (one solve per sample here: the solver's tolerance), and what reaches the gripper is
    what the pads hold, less than the push. It moves on along the push, never back, and
    once it has gone past the fingers the grasp is lost: SimulationError, not a limb put
    back into the grasp."""
    sim = GraspSimulator(FOUR, 'hold', seed=0, realism=Realism.full())
    before = sim.state[-3:].copy()
    first = sim.step(0.0, human_wrench=(60.0, 0, 0))
    assert sim.slipping and 5.0 < first.true_wrench[0] < 60.0
    ev = sim.last_evaluation
    assert np.abs(ev.finger_residual).max() <= JOINT_TOLERANCE
    speed = (sim.state[-3:] - before) * RATE
    np.testing.assert_allclose(ev.limb_residual[:2], np.asarray(ARM_DAMPING[:2]) * speed[:2],
                               rtol=0, atol=LIMB_FORCE_TOLERANCE)
    pushed = [first.limb_displacement[0]]
    with pytest.raises(SimulationError, match='grasp is lost'):
        for k in range(1, 20):
            sample = sim.step(k / RATE, human_wrench=(60.0, 0, 0))
            assert sample.slipping and sample.true_wrench[0] < 60.0
            pushed.append(sample.limb_displacement[0])
    assert (np.diff(pushed) > 0).all()


def test_a_push_the_grasp_holds_springs_back_when_it_ends():
    """45 N sideways the grasp still holds (the pads slide, the fingers yield, an
    equilibrium exists): the forearm goes about 20 mm along the push and, the push gone,
    comes back to within the few mm its pads slid on the skin."""
    sim = GraspSimulator(FOUR, 'hold', seed=0, realism=Realism.full())
    pushed = [sim.step(k / RATE, human_wrench=(45.0, 0, 0)) for k in range(6)]
    assert all(abs(s.true_wrench[0] - 45.0) < 0.5 for s in pushed[1:])
    back = [sim.step((6 + k) / RATE, human_wrench=(0, 0, 0)) for k in range(20)]
    assert abs(back[-1].true_wrench[0]) < 0.5
    assert abs(back[-1].limb_displacement[0]) < 0.5 * abs(pushed[-1].limb_displacement[0])


def test_bad_step_inputs_are_refused_and_lose_nothing():
    sim = GraspSimulator(FOUR, 'hold', seed=0, realism=Realism.ideal())
    first = sim.step(0.0, human_wrench=(0, 0, 0))
    with pytest.raises(ValueError, match='finite'):
        sim.step(0.01, human_wrench=(float('nan'), 0, 0))
    with pytest.raises(ValueError, match='gripper_pose_offset'):
        sim.step(0.01, gripper_pose_offset=(0, 0))
    with pytest.raises(ValueError, match='time must increase'):
        sim.step(0.0)
    again = sim.step(0.01, human_wrench=(0, 0, 0))
    np.testing.assert_allclose(again.joints, first.joints, atol=1e-9)


def test_the_servo_dynamics_are_eq_5_its_inertia_and_back_emf_damping():
    """With dynamics, the servo's generalised force gains −J_m θ̈a − B_m θ̇a (eq. 5), the
    derivatives by backward differences over the two samples before; nothing else moves."""
    sim = GraspSimulator(FOUR, 'hold', seed=1)
    servo = sim.config.servo
    assert servo.inertia > 0 and servo.damping > 0
    theta_a = sim.state[0:12:3]
    dt, previous, before = 0.01, theta_a - 0.002, theta_a - 0.005
    static = replace(sim._inputs(np.zeros(3), dt, False), theta_a_prev=previous, theta_a_prev2=before)
    still, moving = (sim.physics.evaluate(sim.state, replace(static, dynamics=d)) for d in (False, True))
    expected = (-servo.inertia * (theta_a - 2 * previous + before) / dt ** 2
                - servo.damping * (theta_a - previous) / dt)
    np.testing.assert_allclose(moving.finger_residual[:, 0] - still.finger_residual[:, 0], expected,
                               rtol=1e-9, atol=1e-15)
    np.testing.assert_array_equal(moving.finger_residual[:, 1:], still.finger_residual[:, 1:])
    np.testing.assert_array_equal(moving.limb_residual, still.limb_residual)


def test_with_servo_dynamics_the_grasp_opens_at_the_servos_pace_not_at_once():
    """The servo turns at most at about τmax / B_m (0.18 / 0.144 ≈ 1.2 rad/s): opening the
    0.6 rad of a closed grasp takes about half a second, so the first sample after grip(False)
    has moved the servo far less than halfway to where the grasp opens at once without
    dynamics."""
    moved = {}
    for dynamics in (True, False):
        realism = Realism(servo_dynamics=dynamics, friction=False, noise=False, quantisation=False,
                          person_variation=False, skin_friction=False)
        sim = GraspSimulator(FOUR, 'hold', seed=1, realism=realism)
        for k in range(50):
            sim.step(k / RATE)
        closed = sim.state[0:12:3].copy()
        sim.grip(False)
        sim.step(50 / RATE)
        moved[dynamics] = closed - sim.state[0:12:3]
    assert (moved[False] > 0.3).all()                 # open at once: most of the 0.6 rad
    assert (moved[True] > 0).all() and (moved[True] < 0.5 * moved[False]).all()
