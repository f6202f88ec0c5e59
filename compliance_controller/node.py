"""compliance_controller node: interaction_wrench in, twist_cmd out, one per accepted wrench.

Thin wrapper around the ROS-free law (law.py) and safety supervisor (safety.py): parameters
(a change that loosens safety is refused while enabled), topics, the ~/enable service, the
tick that finds staleness, clock steps and extra publishers and ramps the stops, and
/diagnostics. Starts disabled, and is silent while disabled or latched.
"""
import math
import sys
import time

import numpy as np
from geometry_msgs.msg import TwistStamped, WrenchStamped
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, ParameterType, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import InvalidParameterValueException
from rclpy.node import Node
from std_srvs.srv import SetBool

from msg_conventions import names
from msg_conventions.ros import (
    Health,
    RateMeter,
    contract_qos,
    declare_parameters,
    declare_with_descriptor,
    run_node,
    subscribe_newest,
)
from msg_conventions.wire import VectorsWriter, WireError, decode_vectors

from .law import AXES, AXIS_RANGES, RANGES, ComplianceLaw, ComplianceParams, ParameterError, axis_range
from .safety import (
    FAULTS,
    IMMEDIATE,
    LATCHED,
    PAUSED,
    RESUMABLE,
    RESUME_WINDOW_OVER,
    RESUMED,
    RUNNING,
    SAFETY_RANGES,
    STOPPING,
    SafetyLimits,
    Supervisor,
    loosening,
)

TICK_PERIOD = 0.005   # [s] staleness, clock and publishers checked, stop ramps published, this often
CLOCK_READ_TIME = 0.001   # [s] the ROS clock and the monotonic one, read together, within this

READ_ONLY = {
    'gripper': (names.DEFAULT_GRIPPER, 'gripper description (accepted by every node; the '
                'controller itself needs no gripper geometry)'),
    'frame_id': (names.DEFAULT_FRAME, "frame_id of twist_cmd: the arm's command frame"),
    'command_frame_rpy': ([0.0, 0.0, 0.0], 'roll, pitch, yaw [rad] of the gripper frame in the '
                          'command frame (fixed rotation applied to the twist)'),
    'diagnostics_period': (1.0, 'seconds between /diagnostics reports', (0.01, 3600.0, 's')),
    'wrench_frame_id': (names.DEFAULT_FRAME, 'the only frame_id of interaction_wrench accepted'),
}


def _range_descriptor(name: str, rng) -> ParameterDescriptor:
    return ParameterDescriptor(
        name=name, type=ParameterType.PARAMETER_DOUBLE,
        description=f'{rng.doc} [{rng.unit}]; run-time changes within [{rng.low}, {rng.high}]',
        floating_point_range=[FloatingPointRange(from_value=rng.low, to_value=rng.high)])


def tunable_parameters(params: ComplianceParams, limits: SafetyLimits):
    """(name, default, descriptor) of every run-time tunable parameter."""
    for i, axis in enumerate(AXES):
        yield (f'{axis}.enabled', bool(params.enabled[i]),
               ParameterDescriptor(description=f'command motion from {axis}'))
        for quantity in AXIS_RANGES:
            name = f'{axis}.{quantity}'
            rng = axis_range(quantity, axis)
            yield name, float(getattr(params, quantity)[i]), _range_descriptor(name, rng)
    for name, rng in RANGES.items():
        yield name, float(getattr(params, name)), _range_descriptor(name, rng)
    for name, rng in SAFETY_RANGES.items():
        yield name, float(getattr(limits, name)), _range_descriptor(name, rng)


def twist_vector(msg: TwistStamped) -> np.ndarray:
    """The 6-vector [vx, vy, vz, wx, wy, wz] of a TwistStamped."""
    t = msg.twist
    return np.array([t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z])


class ComplianceControllerNode(Node):

    def __init__(self):
        super().__init__('compliance_controller')
        declare_parameters(self, READ_ONLY)
        self.tunable = []
        for name, default, descriptor in tunable_parameters(ComplianceParams(), SafetyLimits()):
            declare_with_descriptor(self, name, default, descriptor)
            self.tunable.append(name)
        self.frame_id = self.get_parameter('frame_id').value
        params, limits = self._build(self._values())
        self.supervisor = Supervisor(ComplianceLaw(params), limits,
                                     wrench_frame=self.get_parameter('wrench_frame_id').value,
                                     sim_time=bool(self.get_parameter('use_sim_time').value))
        self.add_on_set_parameters_callback(self.on_set_parameters)
        self.add_post_set_parameters_callback(self.on_parameters_set)

        # twist_cmd and interaction_wrench as bytes (msg_conventions.wire)
        self.twist_wire = VectorsWriter(self.frame_id, 6)
        self.publisher = self.create_publisher(TwistStamped, names.TWIST_CMD, contract_qos())
        # Behind, the controller follows the newest wrench and skips (counts) the older ones.
        self.newest = subscribe_newest(self, WrenchStamped, names.INTERACTION_WRENCH, self.on_wrench, raw=True)
        self.subscription = self.newest.subscription
        # Resolved once here: in gripper_pipeline the subscription's handle gives way to a direct call.
        self.watched_topics = (self.subscription.topic_name, self.publisher.topic_name)
        self.create_service(SetBool, '~/enable', self.on_enable)
        # The tick runs on the steady clock: under use_sim_time a paused /clock must not
        # pause the staleness check and the stop ramps.
        self.create_timer(TICK_PERIOD, self.on_tick, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.health = Health(self, 'compliance', self.get_parameter('diagnostics_period').value,
                             self.report)

        self.received = 0
        self.published = 0
        self.publishers_seen = (0, 0)
        self._state = self.supervisor.state
        self._rate = RateMeter()
        self.get_logger().info(
            f'compliance controller ready, disabled (call ~/enable): axes '
            f'{[a for a, on in zip(AXES, params.enabled) if on]}, wrench frame '
            f'{self.supervisor.wrench_frame}, twist frame {self.frame_id}, limits '
            f'{params.max_linear_speed} m/s, {params.max_angular_speed} rad/s, {limits.force_limit} N, '
            f'{limits.torque_limit} N m')

    # Parameters ---------------------------------------------------------------------------
    def _values(self, changes=()) -> dict:
        values = {name: self.get_parameter(name).value for name in self.tunable}
        values['command_frame_rpy'] = list(self.get_parameter('command_frame_rpy').value)
        values.update({p.name: p.value for p in changes})
        return values

    @staticmethod
    def _build(values: dict) -> tuple[ComplianceParams, SafetyLimits]:
        per_axis = lambda quantity: tuple(values[f'{a}.{quantity}'] for a in AXES)  # noqa: E731
        params = ComplianceParams(
            enabled=per_axis('enabled'),
            **{q: tuple(float(v) for v in per_axis(q)) for q in AXIS_RANGES},
            **{name: float(values[name]) for name in RANGES},
            command_frame_rpy=tuple(float(v) for v in values['command_frame_rpy']))
        limits = SafetyLimits(**{name: float(values[name]) for name in SAFETY_RANGES})
        return params, limits

    def on_set_parameters(self, changed) -> SetParametersResult:
        reason = self._refusal(changed)
        if reason:
            self.get_logger().warning(f'refused parameter change: {reason}')
            return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _refusal(self, changed) -> str:
        try:
            self._build(self._values(changed))
        except (ParameterError, TypeError, ValueError) as exc:
            return str(exc)
        if not self.supervisor.enabled:
            return ''
        if any(p.name == 'use_sim_time' and p.value != self.supervisor.sim_time for p in changed):
            return 'use_sim_time changes the clock stamps are judged by: disable first'
        old = self._values()
        reasons = loosening(old, {p.name: p.value for p in changed if p.name in old})
        if reasons:
            return f'loosens safety while enabled ({self.supervisor.state}): {"; ".join(reasons)}; disable first'
        return ''

    def on_parameters_set(self, changed):
        params, limits = self._build(self._values())
        self.supervisor.law.set_params(params)
        self.supervisor.set_limits(limits)
        self.supervisor.sim_time = bool(self.get_parameter('use_sim_time').value)
        changes = ', '.join(f'{p.name}={p.value}' for p in changed)
        self.get_logger().info(f'parameters changed: {changes}')

    # Events -------------------------------------------------------------------------------
    def on_wrench(self, data: bytes, info=None):
        self.received += 1
        try:
            msg = decode_vectors(data, 6, 'WrenchStamped')
            stamp_ns, frame_id, values = msg.stamp_ns, msg.frame_id, msg.values
        except WireError as exc:
            # judged as a wrench with no finite component: rejected, and a stop if running
            self.health.log_first('undecodable_wrench', f'an interaction_wrench that cannot be read: {exc}')
            stamp_ns, frame_id, values = 0, self.supervisor.wrench_frame, (math.nan,) * 6
        ros_ns, mono = self.clocks()
        command = self.supervisor.on_wrench(
            values[:3], values[3:], frame_id, stamp_ns, publisher_id(info), ros_ns, mono)
        self.emit(command, ros_ns)

    def on_tick(self):
        self.publishers_seen = tuple(self.count_publishers(topic) for topic in self.watched_topics)
        self.supervisor.set_graph(*self.publishers_seen)
        ros_ns, mono = self.clocks()
        self.emit(self.supervisor.on_tick(ros_ns, mono), ros_ns)

    def clocks(self) -> tuple[int, float]:
        """The ROS clock [ns] and the monotonic one [s], read together: the supervisor takes a
        step of one against the other for a clock jump, so a preemption between the two
        reads (tens of ms on a loaded machine) must not come between them. Read again if
        one did (more than 1 ms between two monotonic reads around the ROS clock's)."""
        for _ in range(3):
            before = time.monotonic()
            ros_ns = self.get_clock().now().nanoseconds
            after = time.monotonic()
            if after - before < CLOCK_READ_TIME:
                break
        return ros_ns, after

    def on_enable(self, request, response):
        ros_ns, mono = self.clocks()
        response.success, response.message, command = self.supervisor.set_enabled(bool(request.data), mono)
        if response.success:
            self.get_logger().info(f'~/enable {request.data}: {response.message}')
        else:
            self.get_logger().warning(f'~/enable {request.data}: {response.message}')
        self.emit(command, ros_ns)
        return response

    def emit(self, command, ros_ns: int):
        """Publish a command, log what the supervisor found, report a change of state at once.
        A command of the node's own (a ramp, a zero) is stamped `ros_ns`, the node's clock read
        with the monotonic time it was computed for: its stamps step as its speeds do."""
        if command is not None:
            stamp_ns = ros_ns if command.stamp_ns is None else command.stamp_ns
            self.publisher.publish(self.twist_wire.encode(stamp_ns, command.twist))
            self.published += 1
        sv = self.supervisor
        for cause, detail in sv.events:
            if cause in (RESUMED, RESUME_WINDOW_OVER):      # as often as the stops they end
                self.get_logger().warning(f'{cause}: {detail}')
            else:
                self.health.log_first(cause, f'{cause}: {detail}')
        sv.events.clear()
        if sv.state != self._state:
            was_running, self._state = self._state == RUNNING, sv.state
            if was_running and sv.stop_reason in FAULTS:
                how = 'zero at once' if sv.stop_reason in IMMEDIATE else 'ramping to zero'
                after = (f'resumes on fresh input within {sv.limits.resume_window} s, else latched'
                         if sv.resume_until is not None else 'latched until ~/enable true')
                self.get_logger().error(f'stop ({sv.stop_reason}): {how}; {after}')
            self.health.publish()

    def report(self):
        now = time.monotonic()
        rate = self._rate.rate(self.received, now)
        sv = self.supervisor
        graph = sv.graph_error()
        if graph:
            level, message = names.ERROR, f'{sv.state}: {graph}'
        elif sv.state == LATCHED:
            level, message = names.ERROR, f'latched ({sv.stop_reason}): needs ~/enable true'
        elif sv.state == STOPPING:
            level, message = names.WARN, f'stopping ({sv.stop_reason})'
        elif sv.state == PAUSED:
            level, message = names.WARN, (f'paused ({sv.stop_reason}): resumes on fresh input for '
                                          f'{max(sv.resume_until - now, 0.0):.2f} s more, then latches')
        elif sv.state == RUNNING:
            level, message = names.OK, 'running'
        else:
            level, message = names.OK, 'disabled (call ~/enable)'
        age = None if sv.last_receipt is None else now - sv.last_receipt
        law = sv.law
        values = {
            'state': sv.state, 'stop_reason': sv.stop_reason, 'wrenches_received': self.received,
            'wrenches_skipped_behind': self.newest.skipped,
            'twists_published': self.published, 'input_rate_hz': f'{rate:.1f}',
            'seconds_since_last_accepted_wrench': 'never' if age is None else f'{age:.3f}',
            'wrench_publishers': self.publishers_seen[0], 'twist_publishers': self.publishers_seen[1],
            'gain_scale': law.gain_scale, 'travel_m': f'{float(np.linalg.norm(law.position)):.4f}',
            'travel_rad': f'{abs(law.yaw):.4f}', 'enable_refusal': sv.enable_refusal(now) or 'none',
        }
        values.update({f'rejected_{cause}': sv.rejected[cause] for cause in FAULTS})
        values.update({f'stops_{cause}': sv.faults[cause] for cause in FAULTS})
        values.update({f'resumed_{cause}': sv.resumed[cause] for cause in RESUMABLE})
        return level, message, self.get_parameter('gripper').value, values


def publisher_id(info) -> bytes | None:
    """The publishing endpoint's GID from a MessageInfo (None when the middleware gives none)."""
    gid = None if info is None else info.get('publisher_gid')
    if isinstance(gid, dict):
        gid = gid.get('data')
    return None if gid is None else bytes(gid)


# A configuration the node cannot run with: one fatal line, exit code 1 (also in gripper_pipeline).
STARTUP_ERRORS = (ParameterError, InvalidParameterValueException)


def main(args=None) -> int:
    return run_node(ComplianceControllerNode, args, STARTUP_ERRORS, 'compliance_controller')


if __name__ == '__main__':
    sys.exit(main())
