"""force_estimator node: joint_states in, interaction_wrench out, one per sample; for a
compliant gripper also contact_forces (per finger normal, tangential, squeeze: contact_forces.py)
and limb_pose (the forearm's displacement in the grasp: limb_pose.py)."""
import sys
import time
from functools import partial

import numpy as np
from geometry_msgs.msg import PoseStamped, Vector3Stamped, WrenchStamped
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from gripper_model.description import DescriptionError, load_description
from msg_conventions import names
from msg_conventions.contact import contact_effort
from msg_conventions.frozen import FrozenSignal
from msg_conventions.joints import JointError, JointLayout
from msg_conventions.pairing import StampPairer
from msg_conventions.params import load_spec
from msg_conventions.ros import (
    Health,
    RateMeter,
    contract_qos,
    declare_parameters,
    ns_to_stamp,
    pose_msg,
    run_node,
    sensor_qos_overrides,
    subscribe_newest,
)
from msg_conventions.wire import JointStateData, JointStateWriter, VectorsWriter, WireError, decode_joint_state

from .analytical import AnalyticalModel
from .contact_forces import ContactForces
from .estimator import EstimatorError, SampleRejected, WrenchEstimator, make_model
from .filters import FilterError, output_filters
from .intent import intent_vector
from .limb_pose import LimbPose

SPEC = load_spec('force_estimator')     # force_estimator/parameters.yaml


class ForceEstimatorNode(Node):

    def __init__(self):
        super().__init__('force_estimator')
        declare_parameters(self, SPEC)
        param = lambda name: self.get_parameter(name).value  # noqa: E731
        self.description = load_description(param('gripper'))
        self.method = param('method')
        self.frame_id = param('frame_id')
        self.filter = param('filter')
        wrench_filter, contact_filter = output_filters(
            self.description.name, self.description.n_fingers, self.filter, param('filter_window'))
        self.estimator = WrenchEstimator(
            make_model(self.description, self.method, param('model_path')), param('tare_window'),
            contact_threshold=self.description.contact_threshold, output_filter=wrench_filter)
        # A stuck sensor (msg_conventions.frozen): nothing is estimated from a grasp whose
        # joints stay bit-identical (an open hand estimates zero and moves nothing anyway).
        self.frozen = FrozenSignal()
        self._grasping = False
        self.layout = JointLayout(self.description.n_fingers, self.estimator.joint_roles)
        self.actuator_layout = JointLayout(self.description.n_fingers, ('actuator',))

        self.publisher = self.create_publisher(WrenchStamped, names.INTERACTION_WRENCH, contract_qos())
        self.intent_publisher = self.create_publisher(Vector3Stamped, names.INTENT, contract_qos())
        # the per-sample topics in and out as bytes (msg_conventions.wire)
        self.wrench_wire = VectorsWriter(self.frame_id, 6)
        self.intent_wire = VectorsWriter(self.frame_id, 3)
        self.intent_threshold = float(param('intent_threshold'))
        self.contacts = None
        if self.description.finger_type == 'compliant':
            # The analytical pad forces, whatever the wrench method (grip control reads them).
            self.contacts = ContactForces(AnalyticalModel(self.description), param('tare_window'),
                                          contact_filter)
            self.contact_wire = JointStateWriter(self.frame_id, names.contact_force_names(self.description.n_fingers))
            self.contact_publisher = self.create_publisher(JointState, names.CONTACT_FORCES, contract_qos())
            self.limb_pose = LimbPose(self.contacts.model, param('tare_window'))
            self.limb_pose_publisher = self.create_publisher(PoseStamped, names.LIMB_POSE, contract_qos())
        # Behind, the estimator works on the newest sample and skips (counts) the older ones.
        if self.estimator.needs_actuators:
            # joint_states and both actuator topics of one sample carry the same stamp.
            self.pairer = StampPairer((names.JOINT_STATES, names.ACTUATOR_CURRENT, names.ACTUATOR_PWM))
            self.newest = [subscribe_newest(self, JointState, topic, partial(self.on_part, topic),
                                            qos_overriding_options=sensor_qos_overrides(), raw=True)
                           for topic in self.pairer.streams]
        else:
            self.pairer = None
            self.newest = [subscribe_newest(self, JointState, names.JOINT_STATES, self.on_joint_state,
                                            qos_overriding_options=sensor_qos_overrides(), raw=True)]
        self.create_service(Trigger, '~/tare', self.on_tare)
        self.health = Health(self, 'estimation', param('diagnostics_period'), self.report)

        self.received = 0
        self.published = 0
        self.last_error = ''
        self._rate = RateMeter()
        self._last_sample_time = None
        self.get_logger().info(
            f'estimating the interaction wrench of {self.description.name} '
            f'({self.description.n_fingers} fingers) by the {self.method} method, filter {self.filter}, '
            f'frame {self.frame_id}; '
            f'description {self.description.source}')

    def decoded(self, data: bytes) -> JointStateData | None:
        try:
            return decode_joint_state(data)
        except WireError as exc:
            self.received += 1
            self.drop('undecodable', str(exc))
            return None

    def on_part(self, topic: str, data: bytes):
        msg = self.decoded(data)
        if msg is None:
            return
        evicted = self.pairer.evicted
        parts = self.pairer.add(topic, msg.stamp_ns, msg)
        if self.pairer.evicted > evicted:
            self.drop('unpaired', 'a joint_states or actuator message found no partner with '
                      'its stamp', self.pairer.evicted - evicted)
        if parts is not None:
            self.on_sample(*parts)

    def on_joint_state(self, data: bytes):
        msg = self.decoded(data)
        if msg is not None:
            self.on_sample(msg)

    def on_sample(self, msg: JointStateData, current: JointStateData = None, pwm: JointStateData = None):
        self.received += 1
        self._last_sample_time = time.monotonic()
        stamp_ns = msg.stamp_ns
        try:
            sample = self.layout.positions(msg.name, msg.position)
            self._grasping = self.estimator.grasping(sample)
            if self.frozen.update(msg.position, stamp_ns * 1e-9) and self._grasping:
                self.drop('frozen_joints', f'joint values bit-identical for {self.frozen.held_for:.2f} s '
                          'in a grasp: a stuck sensor; nothing estimated from it')
                return
            actuators = () if current is None else (
                self.actuator_layout.actuator_values(current.name, current.effort),
                self.actuator_layout.actuator_values(pwm.name, pwm.effort))
            fx, fz, tz = self.estimator.estimate_one(sample, *actuators, stamp_ns=stamp_ns)
        except JointError as exc:
            self.drop('missing_joint', str(exc))
            return
        except SampleRejected as exc:
            self.drop(exc.cause, str(exc))
            return
        self.publisher.publish(self.wrench_wire.encode(stamp_ns, (fx, 0.0, fz, 0.0, 0.0, tz)))
        self.published += 1
        intent_x, intent_z = intent_vector((fx, fz, tz), self.intent_threshold)
        self.intent_publisher.publish(self.intent_wire.encode(stamp_ns, (intent_x, 0.0, intent_z)))
        if self.contacts is not None:
            self.contact_publisher.publish(
                self.contact_wire.encode(stamp_ns, effort=contact_effort(*self.contacts.step(sample, stamp_ns))))
            # A pose is a sample's own fit less the grasp's reference: past the reference, it
            # is fitted only for a subscriber (a quarter of a millisecond a sample otherwise
            # spent for nobody); the numbers are the same either way.
            if self.limb_pose.learning or self.limb_pose_publisher.get_subscription_count():
                pose = self.limb_pose.step(sample)
                if np.isfinite(pose).all():      # every finger holds the forearm
                    self.limb_pose_publisher.publish(pose_msg(ns_to_stamp(stamp_ns), self.frame_id, *pose))

    def skipped(self) -> int:
        """Samples passed over for a newer one: joint_states left waiting in the queue, and
        those whose actuator parts a newer whole sample overtook."""
        return self.newest[0].skipped + (self.pairer.superseded if self.pairer else 0)

    def drop(self, cause: str, detail: str, count: int = 1):
        self.estimator.reject(cause, count)
        self.last_error = detail
        self.health.log_first(cause, f'dropping samples ({cause}): {detail}')

    def on_tare(self, request, response):
        try:
            offset = self.estimator.tare(self._grasping)
        except EstimatorError as exc:
            response.success, response.message = False, str(exc)
            return response
        if self.contacts is not None:
            self.contacts.rereference()
            self.limb_pose.rereference()
        response.success = True
        response.message = (f'tared: offset Fx {offset[0]:.3f} N, Fz {offset[1]:.3f} N, '
                            f'Tz {offset[2]:.4f} N·m')
        self.get_logger().info(response.message)
        return response

    def report(self):
        now = time.monotonic()
        rate = self._rate.rate(self.received, now)
        age = None if self._last_sample_time is None else now - self._last_sample_time
        if age is None or age > 1.0:
            level, message = names.WARN, 'no joint_states received lately'
        elif self.estimator.dropped:
            level, message = names.WARN, 'estimating; some samples dropped'
        else:
            level, message = names.OK, 'estimating'
        values = {
            'gripper': self.description.name, 'method': self.method, 'filter': self.filter,
            'samples_received': self.received, 'wrenches_published': self.published,
            'samples_skipped_behind': self.skipped(),
            'input_rate_hz': f'{rate:.1f}',
            'seconds_since_last_sample': 'never' if age is None else f'{age:.3f}',
            'tare_offset': ' '.join(f'{v:.4f}' for v in self.estimator.offset),
            'last_error': self.last_error,
        }
        values.update({f'dropped_{cause}': n for cause, n in sorted(self.estimator.dropped.items())})
        return level, message, self.description.name, values


# A configuration the node cannot run with: one fatal line, exit code 1 (also in gripper_pipeline).
STARTUP_ERRORS = (DescriptionError, EstimatorError, FilterError)


def main(args=None) -> int:
    return run_node(ForceEstimatorNode, args, STARTUP_ERRORS, 'force_estimator')


if __name__ == '__main__':
    sys.exit(main())
