"""gripper_driver node: the gripper's proprioception onto topics, ~/grip onto the actuators.

Publishes, one set per sample, stamped with the time the sample was taken:
  joint_states      (sensor_msgs/JointState) position of every joint of the description;
                    velocity from a causal moving average (size `velocity_window`) of
                    discrete differences, empty at the first sample of a segment
  actuator_current  (JointState, effort = present current [A]) when the backend reports it
  actuator_pwm      (JointState, effort = PWM duty ratio) when the backend reports it
  /diagnostics      link state, sample rate, dropped samples by cause, last error, time
                    since the last sample
Service ~/grip (std_srvs/SetBool): true closes with the configured grasp command, false
opens. On shutdown the backend leaves the servos safe (relaxed / zero PWM).

Backends. The `backend` parameter picks a factory from BACKENDS: a function
`factory(description, parameters, grasp, logger, now_ns) -> Backend` that takes the node's
parameter values as a plain dict and returns a `gripper_driver.backend.Backend`:
  start(on_sample)  begin delivering; on_sample(Sample) from any thread, once per sample,
                    Sample(stamp_ns, joints (n_fingers, 3) [θa, θ1, θ2] rad,
                    current (n_fingers,) A or None, pwm (n_fingers,) duty or None,
                    device_time s or None)
  stop()            leave the actuators safe, stop delivering (idempotent)
  grip(close)       -> message; raises BackendError if the command could not be sent
  diagnostics()     -> (level OK/WARN/ERROR, summary, {key: value})
Factories raise BackendError for a configuration they cannot run; the node then logs a
fatal line and exits with 1.
"""
import sys
import time

import numpy as np
from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool

from gripper_model.description import DescriptionError, load_description
from msg_conventions import names
from msg_conventions.ros import Health, RateMeter, contract_qos, ns_to_stamp, run_node, wrench_msg

from .backend import WARN, BackendError, GraspCommand, Sample
from .joints import JointCompleter
from .protocols import PROTOCOLS
from .serial_backend import serial_backend
from .sim_backend import SIM_PARAMETERS, sim_backend
from .velocity import VelocityFilter

PARAMETERS = {
    'backend': ('', 'where samples come from: serial (hardware on `port`) or sim (the grasp '
                    'simulator); empty: serial when a port is given, else sim'),
    'protocol': ('taislab_v8', f'serial protocol, one of {list(PROTOCOLS)}'),
    'port': ('', 'serial port path, e.g. /dev/ttyACM0 (a missing port is retried until it appears)'),
    'baud': (0, "baud rate; 0 = the protocol's (taislab_v8 500000, phri_frame_v1 1000000)"),
    'gripper': (names.DEFAULT_GRIPPER,
                'gripper description: a shipped name (taislab_4f_compliant, uma_2f_rigid) or a YAML path'),
    'frame_id': (names.DEFAULT_FRAME, 'frame_id of the published joint states'),
    'close_mode': ('pwm', '~/grip true closes by goal PWM (pwm) or by a current limit (current)'),
    'close_pwm': (0.28, 'closing goal PWM duty ratio in [0, 1] (0.28 = 250 of 885, the paper\'s grasp)'),
    'close_current': (0.5, 'closing current limit [A] (close_mode current; phri_frame_v1 only)'),
    'open_pwm': (0.15, 'opening PWM duty ratio in [0, 1]'),
    'heartbeat_timeout': (0.5, 'phri_frame_v1: the device relaxes if the host is silent this long [s]'),
    'reconnect_period': (0.5, 'seconds between attempts to (re)open a missing port'),
    'silence_timeout': (1.0, 'seconds without bytes after which the link is reported silent'),
    'velocity_window': (3, 'moving-average size of the joint-velocity filter (samples)'),
    'velocity_max_gap': (0.1, 'a longer time step between samples restarts the velocity filter [s]'),
    'diagnostics_period': (1.0, 'seconds between /diagnostics reports'),
    **SIM_PARAMETERS,
}


BACKENDS = {'serial': serial_backend, 'sim': sim_backend}


class GripperDriverNode(Node):

    def __init__(self):
        super().__init__('gripper_driver')
        self.backend = None
        for name, (default, doc) in PARAMETERS.items():
            self.declare_parameter(name, default, ParameterDescriptor(description=doc, read_only=True))
        self.description = load_description(self.param('gripper'))
        self.frame_id = self.param('frame_id')
        self.grasp = GraspCommand(self.param('close_mode'), self.param('close_pwm'),
                                  self.param('close_current'), self.param('open_pwm'))
        self.n_fingers = self.description.n_fingers
        self.joint_names = list(names.joint_names(self.n_fingers))
        self.actuator_names = list(names.actuator_joint_names(self.n_fingers))
        try:
            self.velocity = VelocityFilter(self.param('velocity_window'), self.param('velocity_max_gap'))
        except ValueError as exc:
            raise BackendError(f'velocity_window: {exc}') from exc
        self.complete = JointCompleter(self.description)

        qos = contract_qos()
        self.joint_states = self.create_publisher(JointState, names.JOINT_STATES, qos)
        self.actuator_current = self.create_publisher(JointState, names.ACTUATOR_CURRENT, qos)
        self.actuator_pwm = self.create_publisher(JointState, names.ACTUATOR_PWM, qos)
        self.create_service(SetBool, '~/grip', self.on_grip)
        self.health = Health(self, 'driver', self.param('diagnostics_period'), self.report)

        self.published = 0
        self.dropped: dict[str, int] = {}
        self.last_error = ''
        self._last_sample_time = None
        self._rate = RateMeter()

        backend_name = self.param('backend') or ('serial' if self.param('port') else 'sim')
        if backend_name == 'serial' and not self.param('port'):
            raise BackendError('backend serial needs a port (e.g. -p port:=/dev/ttyACM0)')
        if backend_name not in BACKENDS:
            raise BackendError(f'unknown backend {backend_name!r}; expected one of {sorted(BACKENDS)}')
        self.backend_name = backend_name
        values = {name: self.param(name) for name in PARAMETERS}
        self.backend = BACKENDS[backend_name](
            self.description, values, self.grasp, logger=self.get_logger(),
            now_ns=lambda: self.get_clock().now().nanoseconds)
        self.ground_truth = (self.create_publisher(WrenchStamped, names.GROUND_TRUTH_WRENCH, qos)
                             if backend_name == 'sim' else None)
        self.backend.start(self.on_sample)
        self.get_logger().info(
            f'driving {self.description.name} ({self.n_fingers} fingers) with the {backend_name} backend')

    def param(self, name):
        return self.get_parameter(name).value

    def on_sample(self, sample: Sample):
        """Called by the backend, from its own thread, once per sample."""
        try:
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
        t = sample.device_time if sample.device_time is not None else sample.stamp_ns * 1e-9
        velocity = self.velocity.update(t, joints)
        stamp = ns_to_stamp(sample.stamp_ns)
        msg = JointState(name=self.joint_names, position=joints.reshape(-1).tolist(),
                         velocity=[] if velocity is None else velocity.reshape(-1).tolist())
        msg.header.stamp, msg.header.frame_id = stamp, self.frame_id
        self.joint_states.publish(msg)
        for publisher, values in ((self.actuator_current, sample.current), (self.actuator_pwm, sample.pwm)):
            if values is not None:
                actuator = JointState(name=self.actuator_names, effort=np.asarray(values, float).tolist())
                actuator.header.stamp, actuator.header.frame_id = stamp, self.frame_id
                publisher.publish(actuator)
        if self.ground_truth is not None and sample.true_wrench is not None:
            self.ground_truth.publish(wrench_msg(stamp, self.frame_id, *sample.true_wrench))
        self.published += 1
        self._last_sample_time = time.monotonic()

    def drop(self, cause: str, detail: str):
        self.last_error = detail
        self.dropped[cause] = self.dropped.get(cause, 0) + 1
        self.health.log_first(cause, f'dropping samples ({cause}): {detail}')

    def on_grip(self, request, response):
        try:
            response.message = self.backend.grip(bool(request.data))
            response.success = True
            self.get_logger().info(f'~/grip {request.data}: {response.message}')
        except BackendError as exc:
            response.success, response.message = False, str(exc)
            self.get_logger().warning(f'~/grip {request.data} failed: {exc}')
        return response

    def report(self):
        now = time.monotonic()
        rate = self._rate.rate(self.published, now)
        level, summary, backend_values = self.backend.diagnostics()
        age = None if self._last_sample_time is None else now - self._last_sample_time
        if age is None or age > 1.0:
            level = max(level, WARN)
            summary = f'{summary}; no sample for {"ever" if age is None else f"{age:.1f} s"}'
        values = {'backend': self.backend_name, 'gripper': self.description.name,
                  'samples_published': self.published, 'sample_rate_hz': f'{rate:.1f}',
                  'seconds_since_last_sample': 'never' if age is None else f'{age:.3f}'}
        values.update(backend_values)
        values.update({f'dropped_{cause}': n for cause, n in sorted(dict(self.dropped).items())})
        if self.last_error:
            values['last_node_error'] = self.last_error
        return level, summary, self.description.name, values

    def destroy_node(self):
        if self.backend is not None:
            self.backend.stop()      # the actuators safe before the node goes
        super().destroy_node()


def main(args=None) -> int:
    return run_node(GripperDriverNode, args, (DescriptionError, BackendError), 'gripper_driver')


if __name__ == '__main__':
    sys.exit(main())
