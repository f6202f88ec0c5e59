"""The whole chain closed in software: a simulated gripper holds a simulated
forearm whose person pulls toward a target with a spring-damper arm of their own; the real
force_estimator and compliance_controller nodes close the loop over real topics; a simulated
arm integrates twist_cmd into the gripper's pose.

The samples go out in real time at 100 Hz, stamped when taken (the controller judges stamps
by the clock and steps its law by receipt time, so the loop cannot run faster or slower than
real time); each sample's twist, with its stamp, comes back before the next and the arm holds
it for one period. So the wrench-to-arm delay is one period, and the bounds are the
first-order loop's of test.support.closed_loop, with the person's spring in series with the
grasp's own stiffness (the forearm also moves inside the grasp): k_eff = k_p k_g / (k_p + k_g).
The controller's max_input_age is 0.5 s here: the test proves the loop, not this shared 2-core
machine's worst scheduling delay (a 150 ms hiccup was seen under load). The simulator runs
without friction and noise, where the analytical estimate is the limb's
wrench exactly (test_sim_*), so the bounds need no allowance for estimation error.

The person is at rest while the controller is armed (it refuses to arm under a push), then
pulls sideways. Only the lateral axis: this grasp's own yaw stiffness (about 1 N·m/rad) in
series makes the yaw loop's time constant, at the torque gain the stability envelope allows,
half a minute; the yaw loop is tested against stiffer people in test/controller.
"""
import dataclasses
import math
import time

import numpy as np
from geometry_msgs.msg import TwistStamped
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool

from compliance_controller.law import ComplianceParams
from compliance_controller.node import twist_vector
from gripper_driver.sim import GraspSimulator, Realism
from gripper_model.description import load_description
from msg_conventions import names
from msg_conventions.ros import contract_qos, ns_to_stamp, stamp_to_ns
from phri_live.emulators import EnablingDevice
from test.support.closed_loop import PersonAxis, settling_time, tracking_error_bound
from test.support.rosutil import NodeProcess, TestNode

FOUR = load_description('taislab_4f_compliant')
PARAMS = ComplianceParams()
PERIOD = 0.01
# A relaxed forearm pulled 4 cm sideways (8 N at first, 6 N through the grasp in series:
# 0.012 m/s asked), not turned.
LATERAL = PersonAxis(stiffness=200.0, damping=10.0, target=0.04)
TWIST = PersonAxis(stiffness=1.0, damping=0.2, target=0.0)


def grasp_stiffness() -> tuple[float, float]:
    """The grasp's own lateral [N/m] and yaw [N·m/rad] stiffness: the limb's displacement in
    the grasp under a small push and twist, on a simulator of its own."""
    probe = GraspSimulator(FOUR, 'hold', seed=3, realism=Realism.ideal(), rate_hz=1 / PERIOD)
    for k in range(30):
        s = probe.step(k * PERIOD, human_wrench=(2.0, 0.0, 0.0))
    lateral = 2.0 / s.limb_displacement[0]
    for k in range(30, 60):
        s = probe.step(k * PERIOD, human_wrench=(0.0, 0.0, 0.05))
    return lateral, 0.05 / s.limb_displacement[2]   # the default hold spring (5 N/m) is negligible


def in_series(person: PersonAxis, grasp: float) -> PersonAxis:
    return dataclasses.replace(person, stiffness=person.stiffness * grasp / (person.stiffness + grasp))


class ArmPersonGrasp:
    """The arm's planar pose (x, yaw) and the person's arm. The person's springs live inside
    the simulator (`hold_stiffness`, pulling the forearm toward the person's target, i.e.
    toward −offset of the gripper from it), so that the forearm's equilibrium between the
    person and the grasp is solved together; their dampers act on the forearm's motion,
    which is the arm's (the forearm moves with the grasp)."""

    def __init__(self):
        self.x = self.yaw = self.vx = self.wz = 0.0
        self.pulling = False      # at rest (the target where the forearm is) until then

    def offset(self):
        if not self.pulling:
            return np.zeros(3)
        return np.array([self.x - LATERAL.target, 0.0, self.yaw - TWIST.target])

    def damping_wrench(self):
        return np.array([-LATERAL.damping * self.vx * math.cos(self.yaw), 0.0, -TWIST.damping * self.wz])

    def person(self, limb):
        """The person's lateral force [N] (world X) and torque [N·m] with the forearm at
        `limb` = (x, z, φ) inside the grasp."""
        force = LATERAL.stiffness * (LATERAL.target - self.x - limb[0]) - LATERAL.damping * self.vx
        torque = TWIST.stiffness * (TWIST.target - self.yaw - limb[2]) - TWIST.damping * self.wz
        return force, torque

    def hold(self, twist, dt):
        self.vx = math.cos(self.yaw) * twist[0] - math.sin(self.yaw) * twist[1]
        self.wz = twist[5]
        self.x += self.vx * dt
        self.yaw += self.wz * dt


def test_the_arm_follows_the_person_through_the_estimator():
    k_lateral, k_yaw = grasp_stiffness()
    lateral, twist_axis = in_series(LATERAL, k_lateral), in_series(TWIST, k_yaw)
    common = dict(release=PARAMS.deadband_release, transport_delay=PERIOD)
    settle = np.array([
        settling_time(PARAMS.gain[0], PARAMS.deadband[0], person=lateral, start_error=LATERAL.target,
                      max_speed=PARAMS.max_linear_speed, max_accel=PARAMS.max_linear_accel,
                      cutoff_hz=PARAMS.lowpass_cutoff_hz, cos2_min=math.cos(TWIST.target) ** 2, **common),
        settling_time(PARAMS.gain[2], PARAMS.deadband[2], person=twist_axis, start_error=TWIST.target,
                      max_speed=PARAMS.max_angular_speed, max_accel=PARAMS.max_angular_accel,
                      cutoff_hz=PARAMS.lowpass_cutoff_hz, **common)])
    # The error bound is on the person's arm: the forearm's own offset in the grasp is part of
    # the spring in series, so the gripper's error is bounded with k_eff.
    bound = np.array([
        tracking_error_bound(PARAMS.gain[0], PARAMS.deadband[0], PARAMS.deadband_release, lateral,
                             cos_min=math.cos(TWIST.target)),
        tracking_error_bound(PARAMS.gain[2], PARAMS.deadband[2], PARAMS.deadband_release, twist_axis)])

    sim = GraspSimulator(FOUR, 'hold', seed=3, realism=Realism.ideal(), rate_hz=1 / PERIOD,
                         hold_stiffness=(LATERAL.stiffness, LATERAL.stiffness, TWIST.stiffness))
    arm = ArmPersonGrasp()
    layout_names = list(names.joint_names(4))
    rows = []
    with NodeProcess('force_estimator.node') as estimator, \
            NodeProcess('compliance_controller.node', {'max_input_age': 0.5}) as controller, \
            TestNode('arm_person_grasp') as tn:
        assert estimator.wait_for_output('estimating the interaction wrench'), estimator.text()
        assert controller.wait_for_output('compliance controller ready'), controller.text()
        twists = {}
        twist_subscription = tn.node.create_subscription(
            TwistStamped, names.TWIST_CMD,
            lambda m: twists.__setitem__(stamp_to_ns(m.header.stamp), twist_vector(m)), contract_qos())
        publisher = tn.node.create_publisher(JointState, names.JOINT_STATES, contract_qos())
        assert tn.wait_matched(publisher, twist_subscription)
        EnablingDevice(tn.node).press()     # the person holds the enabling device throughout
        enable = tn.node.create_client(SetBool, 'compliance_controller/enable')
        assert enable.wait_for_service(timeout_sec=15.0)
        assert tn.wait_matched(publisher, twist_subscription)
        start = time.monotonic()
        k = 0

        def sample():
            """The next sample, at its time (pacing, not waiting for a result) -> its stamp."""
            nonlocal k
            time.sleep(max(0.0, start + k * PERIOD - time.monotonic()))
            s = sim.step(k * PERIOD, human_wrench=arm.damping_wrench(), gripper_pose_offset=arm.offset())
            stamp = time.time_ns()
            msg = JointState(name=layout_names, position=s.joints.reshape(-1).tolist())
            msg.header.stamp = ns_to_stamp(stamp)
            publisher.publish(msg)
            k += 1
            return s, stamp
        future = None
        for _ in range(1000):               # at rest until the controller takes the arm
            sample()
            if future is None or future.done():
                if future is not None and future.result().success:
                    break
                future = enable.call_async(SetBool.Request(data=True))
        assert future.done() and future.result().success, future.result()
        arm.pulling = True
        first = k
        for _ in range(int((settle.max() + 1.0) / PERIOD)):
            s, stamp = sample()
            force, torque = arm.person(s.limb_displacement)
            assert tn.wait_until(lambda: stamp in twists, 5.0), f'no twist for sample {k}'  # noqa: B023
            twist = twists.pop(stamp)
            arm.hold(twist, PERIOD)
            rows.append(((k - 1 - first) * PERIOD, force, torque, LATERAL.target - arm.x,
                         TWIST.target - arm.yaw, *twist))
        assert controller.stop() == 0 and estimator.stop() == 0
    assert 'stop (' not in controller.text()        # no safety stop on the way
    h = np.array(rows)
    times, forces, torques, errors, commanded = h[:, 0], h[:, 1], h[:, 2], h[:, 3:5], h[:, 5:]
    assert abs(forces[0]) > PARAMS.deadband[0]
    for axis, measured, deadband in ((0, forces, PARAMS.deadband[0]), (1, torques, PARAMS.deadband[2])):
        after = times >= settle[axis]
        assert after.sum() > 50
        assert np.all(np.abs(measured[after]) <= deadband), (axis, np.abs(measured[after]).max())
        assert np.all(np.abs(errors[after, axis]) <= bound[axis]), (axis, errors[after, axis], bound)
        assert np.all(errors[after, axis] >= 0.0)     # no overshoot past the target
    assert np.all(commanded[times >= settle.max()] == 0.0)   # settled: nothing moves any more
