"""The grip regulator in closed loop with the simulator: its joints -> the estimator's
contact forces -> the regulator -> the servos' torque limit on the next sample, as
bench.grip runs it. The comfort bound is on the force the fingers put on the forearm."""
import numpy as np

from force_estimator.analytical import AnalyticalModel
from force_estimator.contact import ContactForces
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


def closed_loop(table=GripTable(), duration=3.5, rereference_at=None):
    """Grip force (true), command, slipping per sample; `rereference_at`: the sample at which
    the estimator takes its grasp reference again (what its ~/tare does)."""
    sim = GraspSimulator(GRIPPER, 'hold', PERSON, Realism.full(), duration=duration, rate_hz=RATE)
    contacts = ContactForces(AnalyticalModel(GRIPPER))
    regulator = GripRegulator(GRIPPER.n_fingers, table, GRIPPER.comfort, FLOOR)
    sim.set_grip_torque(SIM_TORQUE_PER_DUTY * regulator.command)
    grip, command, slipping = [], [], []
    for k in range(int(duration * RATE)):
        sample = sim.step(k / RATE, human_wrench=pull_out(k / RATE))
        grip.append(sim.last_evaluation.pad_force.sum(-1).min())     # true: every finger's squeeze
        slipping.append(sample.slipping)
        if k == rereference_at:
            contacts.rereference()
        sim.set_grip_torque(SIM_TORQUE_PER_DUTY * regulator.update(*contacts.step(sample.joints)))
        command.append(regulator.command.max())
    return np.array(grip), np.array(command), np.array(slipping)


def test_a_pull_out_never_squeezes_the_forearm_past_the_comfort_bound():
    """The pull slides the fixed grasp: the regulator closes, to the bound's goal PWM, and
    the true grip force (the least finger squeeze, simulator truth) stays within the
    bound's 10 N on every sample, through the pull and after it. The forearm stays where
    it slid (about 4 mm out): the contact forces, taken against the grasp reference, read
    that as load, so the grip is given back only once the estimator takes its reference
    again (its ~/tare, here at 2.6 s, the pull over)."""
    grip, command, slipping = closed_loop()
    assert slipping.any()                                   # the load needed more grip
    assert command.max() == GRIPPER.comfort.max_grip_pwm    # and got it, up to the bound
    assert grip.max() <= GRIPPER.comfort.max_finger_force, f'{grip.max():.2f} N'
    assert command[-1] > FLOOR                              # the slid forearm reads as load
    grip, command, _ = closed_loop(rereference_at=int(2.6 * RATE))
    assert grip.max() <= GRIPPER.comfort.max_finger_force, f'{grip.max():.2f} N'
    assert command[-1] == FLOOR                              # given back after the tare


def test_capping_the_command_alone_squeezes_this_forearm_past_the_bound():
    """The same run with no force limit (only max_grip_pwm): the grip force passes 10 N,
    which is what the test above guards against."""
    class CommandCapOnly(GripTable):
        def force_limit(self, comfort):
            return np.inf

    grip, _, _ = closed_loop(CommandCapOnly())
    assert grip.max() > GRIPPER.comfort.max_finger_force
