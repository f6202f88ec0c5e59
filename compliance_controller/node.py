"""compliance_controller node: interaction_wrench in, twist_cmd out, one per wrench.

Thin wrapper around the ROS-free law (law.py) and safety supervisor (safety.py): parameters,
topics, the ~/enable service, the staleness timer and /diagnostics. Starts disabled.
"""
import math
import sys
import time

import numpy as np
from geometry_msgs.msg import TwistStamped, WrenchStamped
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, ParameterType, SetParametersResult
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
    stamp_to_ns,
)

from .law import AXES, AXIS_RANGES, RANGES, ComplianceLaw, ComplianceParams, ParameterError, axis_range
from .safety import LATCHING, SAFETY_RANGES, STOP_REASONS, SafetyLimits, Supervisor

STALE_CHECK_PERIOD = 0.01   # [s] the zero twist follows the staleness within this

READ_ONLY = {
    'gripper': (names.DEFAULT_GRIPPER, 'gripper description (accepted by every node; the '
                'controller itself needs no gripper geometry)'),
    'frame_id': (names.DEFAULT_FRAME, "frame_id of twist_cmd: the arm's command frame"),
    'command_frame_rpy': ([0.0, 0.0, 0.0], 'roll, pitch, yaw [rad] of the gripper frame in the '
                          'command frame (fixed rotation applied to the twist)'),
    'diagnostics_period': (1.0, 'seconds between /diagnostics reports', (0.01, 3600.0, 's')),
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


def twist_msg(stamp, frame_id: str, twist) -> TwistStamped:
    """A TwistStamped from a 6-vector [vx, vy, vz, wx, wy, wz]."""
    msg = TwistStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    t = msg.twist
    (t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z) = map(float, twist)
    return msg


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
        self.supervisor = Supervisor(ComplianceLaw(params), limits)
        self.add_on_set_parameters_callback(self.on_set_parameters)
        self.add_post_set_parameters_callback(self.on_parameters_set)

        self.publisher = self.create_publisher(TwistStamped, names.TWIST_CMD, contract_qos())
        self.create_subscription(WrenchStamped, names.INTERACTION_WRENCH, self.on_wrench, contract_qos())
        self.create_service(SetBool, '~/enable', self.on_enable)
        self.create_timer(STALE_CHECK_PERIOD, self.on_stale_check)
        self.health = Health(self, 'compliance', self.get_parameter('diagnostics_period').value,
                             self.report)

        self.received = 0
        self.published = 0
        self._rate = RateMeter()
        self.get_logger().info(
            f'compliance controller ready, disabled (call ~/enable): axes '
            f'{[a for a, on in zip(AXES, params.enabled) if on]}, twist frame {self.frame_id}, '
            f'limits {params.max_linear_speed} m/s, {params.max_angular_speed} rad/s')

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
        try:
            self._build(self._values(changed))
        except (ParameterError, TypeError, ValueError) as exc:
            self.get_logger().warning(f'rejected parameter change: {exc}')
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def on_parameters_set(self, changed):
        params, limits = self._build(self._values())
        self.supervisor.law.set_params(params)
        self.supervisor.set_limits(limits)
        changes = ', '.join(f'{p.name}={p.value}' for p in changed)
        self.get_logger().info(f'parameters changed: {changes}')

    # Events -------------------------------------------------------------------------------
    def on_wrench(self, msg: WrenchStamped):
        self.received += 1
        f, t = msg.wrench.force, msg.wrench.torque
        wrench = [f.x, f.z, t.z]
        if not all(map(math.isfinite, (f.y, t.x, t.y))):   # a corrupt message, whichever part
            wrench = [math.nan] * 3
        decision = self.supervisor.on_wrench(
            wrench, stamp_to_ns(msg.header.stamp), time.monotonic())
        self.publish(msg.header.stamp, decision)

    def on_stale_check(self):
        decision = self.supervisor.on_tick(time.monotonic())
        if decision is not None:   # explicit stop: stamped now, so the arm does not discard it
            self.publish(self.get_clock().now().to_msg(), decision)

    def on_enable(self, request, response):
        response.message = self.supervisor.set_enabled(bool(request.data))
        response.success = True
        self.get_logger().info(f'~/enable {request.data}: {response.message}')
        return response

    def publish(self, stamp, decision):
        self.publisher.publish(twist_msg(stamp, self.frame_id, decision.twist))
        self.published += 1
        if decision.new_stop:
            self.log_stop(decision.stop_reason)

    def log_stop(self, reason: str):
        if reason in LATCHING:   # rare (needs a re-enable each time) and serious: every time
            self.get_logger().error(
                f'stop ({reason}): wrench beyond the safety limit; publishing zero twists '
                'until ~/enable true')
        else:
            self.health.log_first(reason, f'stop ({reason}): zero twist published')

    def report(self):
        now = time.monotonic()
        rate = self._rate.rate(self.received, now)
        sv = self.supervisor
        state = sv.state
        if sv.latched:
            level, message = names.ERROR, f'stopped: {state}, needs ~/enable'
        elif state == 'running':
            level, message = names.OK, 'running'
        else:
            level, message = names.WARN, f'stopped: {state}'
        age = None if sv.last_receipt is None else now - sv.last_receipt
        values = {
            'state': state, 'enabled': sv.enabled, 'wrenches_received': self.received,
            'twists_published': self.published, 'input_rate_hz': f'{rate:.1f}',
            'seconds_since_last_wrench': 'never' if age is None else f'{age:.3f}',
            'last_stop_reason': sv.last_stop_reason,
            'non_monotonic_stamps': sv.non_monotonic_stamps,
        }
        values.update({f'stops_{r}': sv.trips[r] for r in STOP_REASONS})
        values.update({f'zero_twists_{r}': sv.stops[r] for r in STOP_REASONS})
        return level, message, self.get_parameter('gripper').value, values


# A configuration the node cannot run with: one fatal line, exit code 1 (also in gripper_pipeline).
STARTUP_ERRORS = (ParameterError, InvalidParameterValueException)


def main(args=None) -> int:
    return run_node(ComplianceControllerNode, args, STARTUP_ERRORS, 'compliance_controller')


if __name__ == '__main__':
    sys.exit(main())
