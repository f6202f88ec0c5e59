"""The grip regulator in closed loop with the simulator: its joints -> the estimator's
contact forces -> the regulator -> the servos' torque limit on the next sample, as
bench.grip runs it. The comfort bound is on the force the fingers put on the forearm."""
import numpy as np

from force_estimator.analytical import AnalyticalModel
from force_estimator.contact_forces import ContactForces
from grip_controller.regulator import GripRegulator, GripTable
from gripper_driver.sim import GraspSimulator, Realism
from gripper_driver.sim_backend import SIM_TORQUE_PER_DUTY
from gripper_model.description import load_description

GRIPPER = load_description('taislab_4f_compliant')
FLOOR, RATE = 0.28, 100.0
# Person 11 of the simulator: a forearm that the comfort bound's goal PWM (0.46) squeezes
# with 11.2 N a finger at rest, past the bound's 10 N: capping the command alone is not
# enough for it.
PERSON = 11
PULL = 16.0       # N out of the grasp (+Z): more than the fixed grasp holds (it slides)


def pull_out(t):
    """A raised-cosine pull out of the grasp from 0.5 s to 2.5 s, then let go."""
    phase = np.clip((t - 0.5) / 2.0, 0.0, 1.0)
    return np.array([0.0, PULL * (0.5 - 0.5 * np.cos(2 * np.pi * phase)), 0.0])


def run(sim, steps, table=GripTable(), start_at=FLOOR, regulate=True, wrench=None, rereference_at=None):
    """`steps` samples of `sim` in closed loop (the person's `wrench(t)`, else the profile's):
    per sample the grip force (true: every finger's squeeze), the command (its largest), the
    forearm's sideways displacement |x| [m] and whether it slips. `rereference_at`: the sample
    at which the estimator takes its grasp reference again (what its ~/tare does); the grip
    starts at `start_at` (and stays there unless `regulate`)."""
    contacts = ContactForces(AnalyticalModel(GRIPPER))
    regulator = GripRegulator(GRIPPER.n_fingers, table, GRIPPER.comfort, FLOOR)
    regulator.command[:] = start_at
    sim.set_grip_torque(SIM_TORQUE_PER_DUTY * regulator.command)
    grip, command, sideways, slipping = [], [], [], []
    for k in range(steps):
        sample = sim.step(k / RATE, human_wrench=None if wrench is None else wrench(k / RATE))
        grip.append(sim.last_evaluation.pad_force.sum(-1).min())
        sideways.append(abs(sample.limb_displacement[0]))
        slipping.append(sample.slipping)
        if k == rereference_at:
            contacts.rereference()
        estimate = contacts.step(sample.joints)
        if regulate:
            sim.set_grip_torque(SIM_TORQUE_PER_DUTY * regulator.update(*estimate))
        command.append(regulator.command.max())
    return np.array(grip), np.array(command), np.array(sideways), np.array(slipping)


def closed_loop(table=GripTable(), duration=3.5, rereference_at=None, start_at=FLOOR, regulate=True):
    """Grip force (true), command, slipping per sample of the pull out of person 11's grasp."""
    sim = GraspSimulator(GRIPPER, 'hold', PERSON, Realism.full(), duration=duration, rate_hz=RATE)
    grip, command, _, slipping = run(sim, int(duration * RATE), table, start_at, regulate, pull_out, rereference_at)
    return grip, command, slipping


def test_a_pull_out_never_squeezes_the_forearm_past_the_comfort_bound():
    """The pull slides the fixed grasp: the regulator closes, to the bound's goal PWM on the
    finger that needs most, and the true grip force (the least finger squeeze, simulator
    truth) stays within the bound's 10 N on every sample, through the pull and after it,
    and after the estimator takes its reference again (its ~/tare, here at 2.6 s, the pull
    over), when the grip is the fixed grasp again."""
    grip, command, slipping = closed_loop()
    assert slipping.any()                                   # the load needed more grip
    assert command.max() == GRIPPER.comfort.max_grip_pwm    # and got it, up to the bound
    assert grip.max() <= GRIPPER.comfort.max_finger_force, f'{grip.max():.2f} N'
    grip, command, _ = closed_loop(rereference_at=int(2.6 * RATE))
    assert grip.max() <= GRIPPER.comfort.max_finger_force, f'{grip.max():.2f} N'
    assert command[-1] == FLOOR                              # given back after the tare


def test_the_command_bound_alone_squeezes_this_forearm_past_the_force_bound():
    """A grasp held at the goal PWM bound squeezes this forearm past 10 N through the same
    pull: the bound on the command alone does not keep the force within the comfort bound,
    which is why the regulator also holds the estimated grip force to its limit
    (test_grip_regulator.py) and why the test above checks the force, not the command."""
    held, _, _ = closed_loop(start_at=GRIPPER.comfort.max_grip_pwm, regulate=False)
    assert held.max() > GRIPPER.comfort.max_finger_force


def sideways(regulate: bool, fixed_at=FLOOR, run_for=6.0):
    """The forearm's largest |x| [m] in the grasp under the simulator's sideways push (push_x,
    seed 0, its 12 s profile as bench.grip runs it: 6.7 N at 4.75 s) over its first `run_for`
    s, with the grip regulated or held at `fixed_at`, and the regulator's largest command."""
    sim = GraspSimulator(GRIPPER, 'push_x', 0, Realism.full(), duration=12.0, rate_hz=RATE)
    _, command, displacement, _ = run(sim, int(run_for * RATE), start_at=fixed_at, regulate=regulate)
    return displacement.max(), command.max()


def test_closing_under_a_sideways_push_does_not_carry_the_forearm_along_it():
    """The push asks for grip (Table 1), and the regulator closes. It closes the fingers the
    forearm is pushed into most: closing the other side as much pushes the forearm further
    along the push (equal steps: 2.06 -> 3.01 mm). A grip held at the fixed grasp or at the
    bound gives the forearm's largest sideways displacement within 5 % of each other (2.06,
    1.99 mm): a tighter grip hardly changes the give. So a grip that moves between them
    should stay within twice that, 10 %, of the fixed grasp's."""
    fixed, _ = sideways(regulate=False)
    at_bound, _ = sideways(regulate=False, fixed_at=GRIPPER.comfort.max_grip_pwm)
    regulated, command = sideways(regulate=True)
    assert command > FLOOR                                 # it did close under the push
    assert abs(at_bound - fixed) <= 0.05 * fixed
    assert regulated <= 1.10 * fixed, f'{regulated * 1e3:.2f} mm regulated, {fixed * 1e3:.2f} mm fixed'
