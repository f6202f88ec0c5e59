"""Slip in the grasp simulator: each pad's friction cone on the skin."""
import numpy as np
import pytest

from gripper_driver.sim import GraspSimulator, Realism, SimulationError
from gripper_driver.sim.physics import JOINT_TOLERANCE, LIMB_FORCE_TOLERANCE
from gripper_driver.sim.simulator import SKIN_FRICTION
from gripper_model.description import load_description

FOUR = load_description('taislab_4f_compliant')
RATE = 100.0


def pull(torque_limit=None, seed=1, duration=12.0):
    sim = GraspSimulator(FOUR, 'pull_free', seed, Realism.full(), duration=duration, rate_hz=RATE)
    if torque_limit is not None:
        sim.set_grip_torque(torque_limit)
    samples, shear, normal = [], [], []
    for k in range(int(duration * RATE)):
        samples.append(sim.step(k / RATE))
        shear.append(sim.last_evaluation.pad_tangential)
        normal.append(sim.last_evaluation.pad_force)
    return sim, samples, np.array(shear), np.array(normal)


def test_a_pull_free_slides_the_forearm_out_of_the_fixed_grasp_and_a_firmer_grip_holds_it():
    """The fixed grasp (0.18 N·m per servo) against a pull of 15 N out of the grasp: the
    pads' shear reaches mu f_n, they slide, and the forearm comes out by more than the
    ~2 mm the grasp yields elastically, and stays out after the pull (a stick would
    spring back; a slide leaves the limb where it slid). The same pull against a grip of
    0.30 N·m: the friction cone grows with the normal force, no pad slides and the limb
    moves less than half as far. Every pad stays inside its cone at every sample."""
    sim, fixed, shear, normal = pull()
    assert 15.0 <= sim.profile.pulses[0].wrench[1] <= 25.0
    assert (np.abs(shear) <= SKIN_FRICTION.mu * normal + 1e-12).all()
    assert sum(s.pads_sliding.any() for s in fixed) > 50
    assert all(s.slipping for s in fixed if s.pads_sliding.any())
    out = np.array([s.limb_displacement[1] for s in fixed])
    assert out.max() > 0.005
    assert out[-1] > 0.002
    _, firm, shear, normal = pull(torque_limit=0.30)
    assert not any(s.slipping for s in firm)
    assert (np.abs(shear) < SKIN_FRICTION.mu * normal).all()
    firm_out = np.array([np.linalg.norm(s.limb_displacement[:2]) for s in firm])
    fixed_out = np.array([np.linalg.norm(s.limb_displacement[:2]) for s in fixed])
    assert firm_out.max() < 0.5 * fixed_out.max()
    ev = sim.last_evaluation
    assert np.abs(ev.finger_residual).max() <= JOINT_TOLERANCE
    assert np.abs(ev.limb_residual[:2]).max() <= LIMB_FORCE_TOLERANCE


def test_ideal_pads_are_frictionless():
    """No pad carries shear, up to the pull that takes the forearm out of a frictionless
    grasp (after its first 2 s)."""
    sim = GraspSimulator(FOUR, 'pull_free', 1, Realism.ideal(), duration=4.0)
    for k in range(300):
        try:
            sample = sim.step(k / RATE)
        except SimulationError:
            assert k >= 2 * RATE
            break
        assert not sample.pads_sliding.any()
        assert not sim.last_evaluation.pad_tangential.any()


def ramp_pull(seed, peak=25.0):
    """The fixed grasp of person `seed` against a pull out of the grasp (+Z) growing
    steadily from 0 to `peak` N over 4 s: (limb z [m], true Fz on the gripper, pull, slipping)
    per sample, up to the sample at which the grasp is lost (then `lost` is its time), and
    the simulator."""
    sim = GraspSimulator(FOUR, 'hold', seed, Realism.full(), duration=6.0, rate_hz=RATE)
    z, held, pulls, slipping, lost = [], [], [], [], None
    for k in range(int(6.0 * RATE)):
        pull = peak * min(max((k / RATE - 0.5) / 4.0, 0.0), 1.0)
        try:
            sample = sim.step(k / RATE, human_wrench=(0.0, pull, 0.0))
        except SimulationError:
            lost = k / RATE
            break
        z.append(sample.limb_displacement[1])
        held.append(sample.true_wrench[1])
        pulls.append(pull)
        slipping.append(sim.slipping)
    return np.array(z), np.array(held), np.array(pulls), np.array(slipping), lost, sim


@pytest.mark.parametrize('seed', [1, 11])
def test_a_pull_beyond_the_grasp_carries_the_forearm_out_never_back_in(seed):
    """A pull that grows steadily past what the fixed grasp holds: the forearm goes out
    along it and never back (from one sample to the next, by no more than 1 µm: the
    solver's 1 µN on the limb over the person's arm's 5 N/m), the samples that no
    equilibrium holds are `slipping` with the gripper holding less than the pull, and the
    grasp is lost (SimulationError) once the pull passes the most it held, not a forearm
    put back into the grasp to be pulled out again."""
    z, held, pulls, slipping, lost, _ = ramp_pull(seed)
    assert np.diff(z).min() >= -1e-6, f'the forearm jumped {-np.diff(z).min() * 1e3:.1f} mm back in'
    assert lost is not None and pulls[-1] > held.max()
    assert slipping.any() and (held[slipping] < pulls[slipping]).all()
    assert z[-1] > 0.02        # out past the give of the grasp (a few mm)


def test_grip_torque_sets_the_squeeze_and_refuses_nonsense():
    """A higher torque limit squeezes harder (the servos saturate there); per finger or
    for all; NaN, inf and negative limits are refused and change nothing."""
    sim = GraspSimulator(FOUR, 'hold', 0, Realism.ideal())
    sim.step(0.0)
    before = sim.last_evaluation.pad_force.sum()
    sim.set_grip_torque(0.25)
    for k in range(1, 30):
        sim.step(k / RATE)
    assert sim.last_evaluation.pad_force.sum() > 1.2 * before
    np.testing.assert_allclose(sim.last_evaluation.servo_torque, 0.25)
    sim.set_grip_torque([0.2, 0.25, 0.25, 0.2])
    sim.step(0.3)
    np.testing.assert_allclose(sim.last_evaluation.servo_torque, [0.2, 0.25, 0.25, 0.2])
    for bad in (float('nan'), float('inf'), -0.1, [0.2, 0.2, -1.0, 0.2]):
        with pytest.raises(ValueError, match='torque limit'):
            sim.set_grip_torque(bad)
    np.testing.assert_allclose(sim.torque_limit, [0.2, 0.25, 0.25, 0.2])


def test_a_lost_grasp_stays_lost_until_the_gripper_grasps_again():
    """Once the forearm has left the grasp, every step says so at once (no new attempt to find
    a grasp that is not there, even with the pull gone); opening and closing the gripper
    (`grip`) grasps the forearm again, back at its rest pose."""
    _, _, _, _, lost, sim = ramp_pull(1)
    assert lost is not None
    iterations = sim.iterations
    with pytest.raises(SimulationError, match='grasp is lost'):
        sim.step(lost + 0.01, human_wrench=(0.0, 0.0, 0.0))
    assert sim.iterations == iterations          # not one Newton iteration spent on it
    sim.grip(False)
    t = lost + 0.02
    for k in range(60):
        sim.step(t + k / RATE)
    sim.grip(True)
    for k in range(60, 160):
        sample = sim.step(t + k / RATE)
    assert (sim.last_evaluation.pad_force.sum(-1) > 0).all()
    assert np.linalg.norm(sample.limb_displacement[:2]) < 0.001
