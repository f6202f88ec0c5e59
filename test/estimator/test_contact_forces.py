"""Per-finger contact forces (force_estimator.contact_forces): squeeze, weaker pad, load across."""
import numpy as np

from force_estimator.analytical import AnalyticalModel
from force_estimator.contact_forces import ContactForces
from gripper_driver.sim import GraspSimulator, Realism
from gripper_model.description import load_description
from msg_conventions.contact import ContactForcesError, contact_arrays, contact_effort
from msg_conventions.names import contact_force_names
from phri_tools.bagio import read_gripper_bag
from test.support.paths import REPO

FOUR = load_description('taislab_4f_compliant')
MODEL = AnalyticalModel(FOUR)


def simulate(profile, realism, seed=1, seconds=12.0, torque=None):
    sim = GraspSimulator(FOUR, profile, seed, realism, duration=seconds)
    joints, pads = [], []
    for k in range(int(seconds * 100)):
        if torque is not None:
            sim.set_grip_torque(torque(k / 100))
        joints.append(sim.step(k / 100).joints)
        pads.append(sim.last_evaluation.pad_force.copy())
    return np.array(joints), np.array(pads)


def test_ideal_grasp_reads_the_simulated_pads_and_a_push_shows_as_load():
    """Ideal simulation (frictionless, the estimator's own physics): squeeze and normal are
    the simulator's pad forces (sum, smaller) to the 1e-5 N the pads are recovered to; the
    sideways pushes load the fingers across their squeeze and take it from the fingers on
    the far side: tangential grows from the grasp's (within the person's tremor, at most
    0.1 N an axis) to more than 1 N on every finger."""
    joints, pads = simulate('push_x', Realism.ideal(), seconds=6.0)
    normal, tangential, squeeze = ContactForces(MODEL).batch(joints)
    np.testing.assert_allclose(squeeze, pads.sum(-1), atol=2e-5)
    np.testing.assert_allclose(normal, pads.min(-1), atol=1e-5)
    assert tangential[:10].max() < 0.1
    assert (tangential.max(0) > 1.0).all()


def test_a_tighter_grip_is_squeeze_not_load():
    """Raising the servos' torque limit from 0.18 to 0.30 N·m at rest: the squeeze grows by
    some 4.5 N a finger; what shows across it (the fingers curl as they close, turning
    their push) stays under a quarter of that, so that the regulator's ratio stays above
    Table 1's tight band (0.5 x N / T > 1.45) and a controller does not chase its own grip."""
    joints, _ = simulate('hold', Realism.ideal(), seconds=3.0,
                         torque=lambda t: 0.18 + 0.12 * min(1.0, max(0.0, (t - 0.5) / 1.0)))
    normal, tangential, squeeze = ContactForces(MODEL).batch(joints)
    grew = squeeze[-1] - squeeze[:10].mean(0)
    assert (grew > 4.0).all()
    assert (tangential.max(0) < 0.25 * grew).all()
    assert (0.5 * normal[-1] / tangential[-1] > 1.45).all()


def test_one_sample_at_a_time_is_the_batch_and_tare_takes_the_grasp_again():
    bag = read_gripper_bag(REPO / 'bags' / 'real' / 'interY1', 4)
    joints = bag.joints[1400:2000]      # the grasp closing, then held
    batch = ContactForces(MODEL).batch(joints)
    stream = ContactForces(MODEL)
    online = np.array([stream.step(j) for j in joints]).transpose(1, 0, 2)
    np.testing.assert_allclose(online, np.array(batch), rtol=1e-12, atol=1e-12)
    assert np.isfinite(online).all() and (online >= 0).all()
    assert online[1, 300].max() > 0.1
    stream.rereference()
    again = stream.step(joints[300])
    assert again[1].max() == 0.0          # the present sample is the grasp again: no load


def test_open_hand_reads_zero():
    joints = np.zeros((4, 3))      # θ2 = 0: no finger in contact
    assert all((v == 0).all() for v in ContactForces(MODEL).step(joints))


def test_message_entries_round_trip_in_any_order():
    values = np.arange(12.0).reshape(3, 4)
    effort = contact_effort(*values)
    names = list(contact_force_names(4))
    np.testing.assert_array_equal(np.array(contact_arrays(names, effort, 4)), values)
    order = np.random.default_rng(0).permutation(12)
    np.testing.assert_array_equal(np.array(contact_arrays([names[i] for i in order],
                                                          [effort[i] for i in order], 4)), values)
    for bad_names, bad_effort in ((names[:-1], effort[:-1]), (names[:-1] + ['finger9_normal'], effort),
                                  (names, effort[:-1])):
        try:
            contact_arrays(bad_names, bad_effort, 4)
        except ContactForcesError:
            continue
        raise AssertionError('accepted a malformed contact_forces message')
