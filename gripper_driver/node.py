"""gripper_driver node: the gripper's proprioception onto topics, ~/grip onto the actuators.

A managed (lifecycle) node:
  configure   load the description, open the port (or start the simulator): samples flow
              in, nothing is published yet
  activate    publish every sample
  deactivate  relax the servos, stop publishing (the port stays open)
  cleanup     close the port (stop the simulator); shutdown does the same from any state
`autostart` (default true) configures and activates it at start-up, so a plain
`ros2 run phri_gripper gripper_driver` streams at once; a configuration it cannot run with
is then one fatal log line and exit code 1. With autostart false a failed configure is
one error line and the node stays unconfigured (the lifecycle services answer false).

Publishes while active, one set per sample, stamped with the time the sample was taken:
  joint_states      (sensor_msgs/JointState) position of every joint of the description;
                    velocity from a causal moving average (size `velocity_window`) of
                    discrete differences, empty at the first sample of a segment
  actuator_current  (JointState, effort = present current [A]) when the backend reports it
  actuator_pwm      (JointState, effort = PWM duty ratio) when the backend reports it
The three take the contract's QoS, which the standard overrides change, e.g.
`-p qos_overrides./gripper/joint_states.publisher.reliability:=best_effort`.
  /diagnostics      in every state: lifecycle state, link state, sample rate, dropped
                    samples by cause, last error, time since the last sample; hardware_id
                    is the port (or `sim`)
Service ~/grip (std_srvs/SetBool), while active: true closes with the configured grasp
command, false opens. Subscribes grip_cmd (JointState, effort = closing goal PWM duty per
actuator joint), while active: checked and capped at the comfort bound by
`grip_command.GripGate`, refused commands are counted by cause, never forwarded. On
shutdown the backend leaves the servos safe (relaxed / zero PWM).

Backends. The `backend` parameter picks a factory from BACKENDS: a function
`factory(description, parameters, grasp, logger, now_ns) -> Backend` that takes the node's
parameter values as a plain dict and returns a `gripper_driver.backend.Backend`:
  start(on_sample)  begin delivering; on_sample(Sample) from any thread, once per sample,
                    Sample(stamp_ns, joints (n_fingers, 3) [θa, θ1, θ2] rad,
                    current (n_fingers,) A or None, pwm (n_fingers,) duty or None,
                    device_time s or None)
  relax()           leave the actuators relaxed, keep delivering; raises BackendError
  stop()            leave the actuators safe, stop delivering (idempotent)
  grip(close)       -> message; raises BackendError if the command could not be sent
  diagnostics()     -> (level OK/WARN/ERROR, summary, {key: value})
Factories raise BackendError for a configuration they cannot run.
"""
import sys
import threading
import time

import numpy as np
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool

from gripper_model.description import DescriptionError, load_description
from msg_conventions import names
from msg_conventions.frozen import FrozenSignal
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
    stamp_to_ns,
)
from msg_conventions.wire import JointStateWriter, VectorsWriter

from .backend import ERROR, WARN, BackendError, GraspCommand, Sample
from .grip_command import GripCommandRefused, GripGate
from .joint_completion import JointCompleter
from .protocols.drops import implausible
from .serial_backend import serial_backend
from .sim_backend import TOPIC, sim_backend
from .velocity import VelocityFilter

SPEC = load_spec('gripper_driver')     # gripper_driver/parameters.yaml


BACKENDS = {'serial': serial_backend, 'sim': sim_backend}


SUCCESS, FAILURE = TransitionCallbackReturn.SUCCESS, TransitionCallbackReturn.FAILURE


class GripperDriverNode(LifecycleNode):

    def __init__(self):
        super().__init__('gripper_driver')
        self.backend = None
        self.state = 'unconfigured'
        self.publishers_ = []
        self.person_subscription = None     # sim_profile topic: the person's wrench (arm_sim)
        # Held while a sample is published and while streaming starts or stops, so that
        # nothing is published once deactivate has returned.
        self._streaming_lock = threading.Lock()
        self._streaming = False
        declare_parameters(self, SPEC)     # (a bad one raises: destroy_node must work by now)
        self.frame_id = self.param('frame_id')
        self.backend_name = self.param('backend') or ('serial' if self.param('port') else 'sim')
        self.description = None
        self.published = 0
        self.newer_samples_waiting = 0   # of the sample being published (gripper_pipeline reads it)
        self.dropped: dict[str, int] = {}
        self.frozen = FrozenSignal()      # a stuck sensor: bit-identical joints (msg_conventions.frozen)
        self.frozen_samples = 0
        self.last_error = ''
        self._last_sample_time = None
        self._rate = RateMeter()
        self.create_service(SetBool, '~/grip', self.on_grip)
        self.grip_gate = None
        self.grip_refused: dict[str, int] = {}
        self.create_subscription(JointState, names.GRIP_CMD, self.on_grip_cmd, contract_qos())
        self.health = Health(self, 'driver', self.param('diagnostics_period'), self.report)
        if self.param('autostart'):
            if self.trigger_configure() != SUCCESS:
                raise BackendError(self.last_error)
            self.trigger_activate()

    @property
    def hardware_id(self) -> str:
        return 'sim' if self.backend_name == 'sim' else self.param('port')

    # ------------------------------------------------------------------ lifecycle
    def on_configure(self, state) -> TransitionCallbackReturn:
        try:
            self.configure()
        except (DescriptionError, BackendError) as exc:
            self.last_error = str(exc)
            if not self.param('autostart'):
                self.get_logger().error(f'cannot configure: {exc}')
            self.release()
            return FAILURE
        self.state = 'inactive'
        self.get_logger().info(
            f'driving {self.description.name} ({self.n_fingers} fingers) with the '
            f'{self.backend_name} backend ({self.hardware_id})')
        return SUCCESS

    def configure(self):
        self.description = load_description(self.param('gripper'))
        self.grasp = GraspCommand(self.param('close_mode'), self.param('close_pwm'),
                                  self.param('close_current'), self.param('open_pwm'))
        self.n_fingers = self.description.n_fingers
        self.joint_names = list(names.joint_names(self.n_fingers))
        self.actuator_names = list(names.actuator_joint_names(self.n_fingers))
        # the per-sample topics go out as bytes (msg_conventions.wire)
        self.joint_state_wire = JointStateWriter(self.frame_id, self.joint_names)
        self.actuator_wire = JointStateWriter(self.frame_id, self.actuator_names)
        self.wrench_wire = VectorsWriter(self.frame_id, 6)
        self.velocity = self.new_velocity_filter()
        self.complete = JointCompleter(self.description)
        if self.backend_name == 'serial' and not self.param('port'):
            raise BackendError('backend serial needs a port (e.g. -p port:=/dev/ttyACM0)')
        if self.backend_name not in BACKENDS:
            raise BackendError(f'unknown backend {self.backend_name!r}; expected one of {sorted(BACKENDS)}')
        values = {p.name: self.param(p.name) for p in SPEC}
        self.backend = BACKENDS[self.backend_name](
            self.description, values, self.grasp, logger=self.get_logger(),
            now_ns=lambda: self.get_clock().now().nanoseconds)
        self.joint_states = self.sensor_publisher(JointState, names.JOINT_STATES)
        self.actuator_current = self.sensor_publisher(JointState, names.ACTUATOR_CURRENT)
        self.actuator_pwm = self.sensor_publisher(JointState, names.ACTUATOR_PWM)
        self.ground_truth = (self.sensor_publisher(WrenchStamped, names.GROUND_TRUTH_WRENCH)
                             if self.backend_name == 'sim' else None)
        self.limb_truth = (self.sensor_publisher(PoseStamped, names.GROUND_TRUTH_LIMB_POSE)
                           if self.backend_name == 'sim' else None)
        self.grip_gate = GripGate(self.description, closed=(self.backend_name == 'sim'))
        if self.backend_name == 'sim' and self.param('sim_profile') == TOPIC:
            self.person_subscription = self.create_subscription(
                WrenchStamped, names.PERSON_WRENCH, self.on_person_wrench, contract_qos())
        self.backend.start(self.on_sample)

    def new_velocity_filter(self) -> VelocityFilter:
        try:
            return VelocityFilter(self.param('velocity_window'), self.param('velocity_max_gap'))
        except ValueError as exc:
            raise BackendError(f'velocity_window: {exc}') from exc

    def sensor_publisher(self, msg_type, topic):
        """A lifecycle publisher with the contract's QoS, open to the standard overrides."""
        publisher = self.create_lifecycle_publisher(
            msg_type, topic, contract_qos(),
            qos_overriding_options=sensor_qos_overrides())
        self.publishers_.append(publisher)
        return publisher

    def on_activate(self, state) -> TransitionCallbackReturn:
        result = super().on_activate(state)          # the lifecycle publishers
        with self._streaming_lock:
            self.velocity = self.new_velocity_filter()   # no velocity across the pause
            self.frozen.reset()
            self._streaming = True
        self.state = 'active'
        return result

    def on_deactivate(self, state) -> TransitionCallbackReturn:
        with self._streaming_lock:
            self._streaming = False
        if self.grip_gate is not None:
            self.grip_gate.closed = False     # relaxed: a grip command must not close it again
        try:
            self.backend.relax()
        except BackendError as exc:
            self.last_error = f'could not relax the servos: {exc}'
            self.get_logger().warning(self.last_error)
        self.state = 'inactive'
        return super().on_deactivate(state)

    def on_cleanup(self, state) -> TransitionCallbackReturn:
        self.release()
        self.state = 'unconfigured'
        return SUCCESS

    def on_shutdown(self, state) -> TransitionCallbackReturn:
        with self._streaming_lock:
            self._streaming = False
        self.release()
        self.state = 'finalized'
        return SUCCESS

    def release(self):
        """Stop the backend (servos safe, port closed) and drop the publishers."""
        if self.backend is not None:
            self.backend.stop()
            self.backend = None
        if self.person_subscription is not None:
            self.destroy_subscription(self.person_subscription)
            self.person_subscription = None
        for publisher in self.publishers_:
            self.destroy_lifecycle_publisher(publisher)
        self.publishers_ = []

    def param(self, name):
        return self.get_parameter(name).value

    def on_sample(self, sample: Sample):
        """Called by the backend, from its own thread, once per sample."""
        try:
            with self._streaming_lock:
                if self._streaming:
                    self.newer_samples_waiting = sample.newer
                    self.publish_sample(sample)
        except Exception:
            # Ctrl-C shuts the context down before main() stops the backend: a sample in
            # flight then has nowhere to go, which is no error
            if self.context.ok():
                raise

    def publish_sample(self, sample: Sample):
        joints = self.complete(sample.joints)
        if joints.shape != (self.n_fingers, 3) or not np.isfinite(joints).all():
            self.drop('non_finite_joint', f'sample without a finite angle for every joint: {joints.tolist()}')
            return
        why = implausible(self.description.limits, joints, sample.current, sample.pwm)
        if why:
            self.drop('out_of_range', why)
            return
        if self.frozen.update(joints, sample.stamp_ns * 1e-9):
            self.frozen_samples += 1
            self.health.log_first('frozen_sensor', f'frozen sensor: joint values bit-identical for '
                                  f'{self.frozen.held_for:.1f} s while streaming (reported as ERROR)')
        t = sample.device_time if sample.device_time is not None else sample.stamp_ns * 1e-9
        velocity = self.velocity.update(t, joints)
        stamp_ns = sample.stamp_ns
        self.joint_states.publish(self.joint_state_wire.encode(stamp_ns, joints, () if velocity is None else velocity))
        for publisher, values in ((self.actuator_current, sample.current), (self.actuator_pwm, sample.pwm)):
            if values is not None:
                publisher.publish(self.actuator_wire.encode(stamp_ns, effort=values))
        if self.ground_truth is not None and sample.true_wrench is not None:
            fx, fz, tz = sample.true_wrench
            self.ground_truth.publish(self.wrench_wire.encode(stamp_ns, (fx, 0.0, fz, 0.0, 0.0, tz)))
        if self.limb_truth is not None and sample.true_limb_pose is not None:
            self.limb_truth.publish(pose_msg(ns_to_stamp(stamp_ns), self.frame_id, *sample.true_limb_pose))
        self.published += 1
        self._last_sample_time = time.monotonic()

    def drop(self, cause: str, detail: str):
        self.last_error = detail
        self.dropped[cause] = self.dropped.get(cause, 0) + 1
        self.health.log_first(cause, f'dropping samples ({cause}): {detail}')

    def on_grip(self, request, response):
        if self.state != 'active':
            response.success = False
            response.message = f'the driver is {self.state}: ~/grip needs it active'
            return response
        try:
            response.message = self.backend.grip(bool(request.data))
            response.success = True
            self.grip_gate.closed = bool(request.data)
            self.get_logger().info(f'~/grip {request.data}: {response.message}')
        except BackendError as exc:
            response.success, response.message = False, str(exc)
            self.get_logger().warning(f'~/grip {request.data} failed: {exc}')
        return response

    def on_person_wrench(self, msg: WrenchStamped):
        """sim_profile topic: the simulated person's wrench on the grasp, for the simulator."""
        if msg.header.frame_id != self.frame_id:
            return self.drop('person_wrench_frame', f'a person/wrench in {msg.header.frame_id!r}, '
                             f'not {self.frame_id!r}: not applied')
        w = msg.wrench
        try:
            self.backend.set_person_wrench(stamp_to_ns(msg.header.stamp), (w.force.x, w.force.z, w.torque.z))
        except ValueError as exc:
            self.drop('person_wrench_non_finite', str(exc))

    def on_grip_cmd(self, msg: JointState):
        try:
            if self.state != 'active' or self.grip_gate is None:
                raise GripCommandRefused('inactive', f'the driver is {self.state}: grip commands need it active')
            self.backend.set_grip(self.grip_gate.accept(msg.name, msg.effort))
        except (GripCommandRefused, BackendError) as exc:
            cause = getattr(exc, 'cause', 'not_sent')
            self.grip_refused[cause] = self.grip_refused.get(cause, 0) + 1
            self.health.log_first(f'grip_cmd_{cause}', f'refusing grip commands ({cause}): {exc}')

    def report(self):
        now = time.monotonic()
        rate = self._rate.rate(self.published, now)
        values = {'lifecycle_state': self.state, 'backend': self.backend_name,
                  'gripper': self.description.name if self.description else self.param('gripper'),
                  'samples_published': self.published, 'sample_rate_hz': f'{rate:.1f}'}
        if self.backend is None:
            level, summary = (ERROR, f'not configured: {self.last_error}') if self.last_error \
                else (WARN, f'{self.state}: no port open, nothing published')
        else:
            level, summary, backend_values = self.backend.diagnostics()
            age = None if self._last_sample_time is None else now - self._last_sample_time
            if self.state != 'active':
                summary = f'{summary}; {self.state}: not publishing'
            elif age is None or age > 1.0:
                level = max(level, WARN)
                summary = f'{summary}; no sample for {"ever" if age is None else f"{age:.1f} s"}'
            values['seconds_since_last_sample'] = 'never' if age is None else f'{age:.3f}'
            values.update(backend_values)
            if self.state == 'active' and self.frozen.frozen:
                level = ERROR
                summary = f'{summary}; frozen sensor: joint values bit-identical for {self.frozen.held_for:.1f} s'
            values['frozen_samples'] = self.frozen_samples
        values.update({f'dropped_{cause}': n for cause, n in sorted(dict(self.dropped).items())})
        if self.grip_gate is not None:
            values.update({'grip_cmd_accepted': self.grip_gate.accepted, 'grip_cmd_bounded': self.grip_gate.bounded})
        values.update({f'grip_cmd_refused_{cause}': n for cause, n in sorted(dict(self.grip_refused).items())})
        if self.last_error:
            values['last_node_error'] = self.last_error
        return level, summary, self.hardware_id, values

    def destroy_node(self):
        with self._streaming_lock:
            self._streaming = False
        self.release()      # the actuators safe before the node goes
        super().destroy_node()


# A configuration the node cannot run with: one fatal line, exit code 1 (also in gripper_pipeline).
STARTUP_ERRORS = (DescriptionError, BackendError)


def main(args=None) -> int:
    return run_node(GripperDriverNode, args, STARTUP_ERRORS, 'gripper_driver')


if __name__ == '__main__':
    sys.exit(main())
