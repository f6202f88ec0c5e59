"""The closed loop on the simulated Panda (arm_sim), in lock-step simulated time.

`PandaPersonLoop` is `closed_loop.ArmPersonLoop` with the kinematic integrator replaced by
arm_sim's core: the MuJoCo Panda behind its Servo-like twist interface (limits, singularity
and joint-bound halts, the joint controllers' lag, the arm giving way under the person's
force), the person holding the grasp with their spring and damper, all in one simulated clock
(the arm's). Same interface, so
`closed_loop.run_supervised(supervisor, PandaPersonLoop(lateral, twist), duration, delay)`
runs the supervisor and its law against the physics arm:

    step(twist, dt)   the arm acts on the twist (gripper frame) for dt seconds
    wrench()          the person's wrench on the grasp, gripper frame [Fx, Fz, Tz]
    errors()          [lateral, yaw] of the target minus the grasp, in the start's frame

The person's target is `lateral.target` along the start's gripper X and `twist_axis.target`
about its Z, from the first step on (`targets`, settable: a test may move them, as
ArmPersonLoop's); their stiffness and damping are the axes' (translation: the lateral's, in
every direction; rotation: the twist axis's; `lateral` and `twist_axis` settable too), with
the axis's grasp in series where the PersonAxis has one (`grasp`, N/m or N·m/rad). For the arm's own faults:
`at(t, action)` runs `action(arm)` at time t of the run (`lambda arm: arm.block(True)`: the
joints held, a blocked arm); `status` is Servo's code (6: a joint at its bound, 2: a
singularity; a `start` near a bound or `servo` thresholds make one); `pose()` is gripper_link
in panda_link0, what `arm_pose` carries.
"""
from __future__ import annotations

import math

import numpy as np

from arm_sim import ArmSim, PersonParams, ServoParams
from arm_sim.model import READY
from arm_sim.person import rotation_log
from gripper_model.description import load_description
from test.support.closed_loop import PersonAxis

GRIPPER = 'taislab_4f_compliant'


class PandaPersonLoop:

    def __init__(self, lateral: PersonAxis, twist_axis: PersonAxis, start=READY,
                 servo: ServoParams = ServoParams(), gripper: str = GRIPPER):
        mount = load_description(gripper).mount
        self.arm = ArmSim(mount.flange_z, mount.palm_z, start, servo, _person(lateral, twist_axis), 'hold')
        self.start = self.arm.pose()
        self.arm.start_task()
        self._lateral, self._twist_axis = lateral, twist_axis
        self.targets = np.array([lateral.target, twist_axis.target])
        self.events: list[tuple[float, object]] = []     # (time [s], action(arm)), by time

    # The person, as ArmPersonLoop has them: a test may move the targets or change the person.
    @property
    def targets(self) -> np.ndarray:
        return self._targets

    @targets.setter
    def targets(self, value):
        self._targets = np.array(value, dtype=float)
        self._pull()

    def _pull(self):
        """The person pulls to `targets` (also after an in-place change: `loop.targets[0] = x`)."""
        self._pulling = self._targets.copy()
        self.arm.person.pull_to(self._targets[0], 0.0, self._targets[1])

    @property
    def lateral(self) -> PersonAxis:
        return self._lateral

    @lateral.setter
    def lateral(self, axis: PersonAxis):
        self._lateral = axis
        self.arm.person.params = _person(axis, self._twist_axis)

    @property
    def twist_axis(self) -> PersonAxis:
        return self._twist_axis

    @twist_axis.setter
    def twist_axis(self, axis: PersonAxis):
        self._twist_axis = axis
        self.arm.person.params = _person(self._lateral, axis)

    def at(self, t: float, action):
        """Do `action(arm)` once the loop's time reaches t [s] (e.g. `lambda arm: arm.block(True)`)."""
        self.events = sorted([*self.events, (t, action)], key=lambda e: e[0])

    @property
    def status(self) -> int:
        return self.arm.status

    def pose(self):
        return self.arm.pose()

    def step(self, twist, dt: float):
        while self.events and self.events[0][0] <= self.arm.time + 1e-9:
            self.events.pop(0)[1](self.arm)
        if not np.array_equal(self._targets, self._pulling):
            self._pull()
        self.arm.command(np.asarray(twist, dtype=float), 'gripper_link')
        self.arm.advance(dt)

    def wrench(self) -> np.ndarray:
        w = self.arm.person_wrench_in_gripper()
        return np.array([w[0], w[2], w[5]])

    def displacement(self) -> np.ndarray:
        """[x along the start's gripper X, yaw about its Z] of the grasp since the start."""
        pose, start = self.arm.pose(), self.start
        x = (pose.position - start.position) @ start.rotation[:, 0]
        yaw = rotation_log(pose.rotation @ start.rotation.T) @ start.rotation[:, 2]
        return np.array([x, yaw])

    def errors(self) -> np.ndarray:
        return self.targets - self.displacement()


def _person(lateral: PersonAxis, twist_axis: PersonAxis) -> PersonParams:
    """The person of two axes: the lateral's spring and damper in every direction, the twist
    axis's about every axis; a grasp in series where the axis has one (`grasp`, if the
    PersonAxis carries it)."""
    return PersonParams(lateral.stiffness, lateral.damping, twist_axis.stiffness, twist_axis.damping,
                        grasp_stiffness=getattr(lateral, 'grasp', math.inf),
                        grasp_rot_stiffness=getattr(twist_axis, 'grasp', math.inf))
