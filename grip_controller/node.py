"""grip_controller node: contact_forces in, grip_cmd out (docs/grip_controller.md).

Thin wrapper around the ROS-free regulator (regulator.py): parameters, topics, the
~/enable service and /diagnostics. Starts disabled. While enabled, every fresh estimate
(stamped no older than `max_input_age`, at most `rate` per second) moves the grip by
Table 1 and a changed grip is published at once, with the estimate's stamp. A stale,
missing or bad estimate changes nothing: the grip holds where it is (it never opens
because the estimator went quiet). Enabling starts from the fixed grasp (`floor`);
disabling publishes the fixed grasp once, then nothing.
"""
import sys
import time

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool

from gripper_model.description import DescriptionError, load_description
from msg_conventions import names
from msg_conventions.contact import ContactForcesError, contact_arrays
from msg_conventions.params import load_spec
from msg_conventions.ros import Health, RateMeter, contract_qos, declare_parameters, run_node, stamp_to_ns

from .regulator import STATE_NAMES, GripRegulator, GripTable, RegulatorError

SPEC = load_spec('grip_controller')     # grip_controller/parameters.yaml


class GripControllerNode(Node):

    def __init__(self):
        super().__init__('grip_controller')
        p = declare_parameters(self, SPEC)
        self.description = load_description(p['gripper'])
        comfort = self.description.comfort
        if comfort is None:
            raise RegulatorError(f'gripper {self.description.name} has no comfort bound in its '
                                 'description: its grip cannot be regulated')
        self.n = self.description.n_fingers
        table = GripTable(p['mu'], p['safety_factor'], p['band_loose'], p['band_stable'],
                          p['band_tight'], p['step'], p['force_margin'])
        self.regulator = GripRegulator(self.n, table, comfort, p['floor'])
        self.min_interval_ns = int(1e9 / p['rate'])
        self.max_age_ns = int(p['max_input_age'] * 1e9)
        self.frame_id = p['frame_id']
        self.actuators = list(names.actuator_joint_names(self.n))

        self.publisher = self.create_publisher(JointState, names.GRIP_CMD, contract_qos())
        self.create_subscription(JointState, names.CONTACT_FORCES, self.on_contact, contract_qos())
        self.create_service(SetBool, '~/enable', self.on_enable)
        self.health = Health(self, 'grip', p['diagnostics_period'], self.report)

        self.enabled = False
        self.received = self.adjustments = self.published = 0
        self.dropped: dict[str, int] = {}
        self._last_acted_ns = None
        self._last_stamp_ns = None
        self._rate = RateMeter()
        self.get_logger().info(
            f'grip controller ready, disabled (call ~/enable): {self.description.name}, mu {table.mu}, '
            f'bands {table.loose}/{table.stable}/{table.tight}, step {table.step}, grip from '
            f'{self.regulator.floor} to the comfort bound {comfort.max_grip_pwm} '
            f'({comfort.max_finger_force} N a finger, estimated grip held to {table.force_limit(comfort):.2f} N)')

    def on_contact(self, msg: JointState):
        self.received += 1
        now = self.get_clock().now().nanoseconds
        stamp = stamp_to_ns(msg.header.stamp)
        try:
            normal, tangential, squeeze = contact_arrays(msg.name, msg.effort, self.n)
        except ContactForcesError as exc:
            return self.drop('bad_message', str(exc))
        if not all(np.isfinite(v).all() for v in (normal, tangential, squeeze)):
            return self.drop('non_finite', 'a contact force is NaN or infinite')
        if now - stamp > self.max_age_ns or stamp > now:
            return self.drop('stale', f'estimate stamped {(now - stamp) * 1e-9:.3f} s from now: the grip holds')
        if self._last_stamp_ns is not None and stamp <= self._last_stamp_ns:
            return self.drop('not_advancing', 'an estimate no newer than the last')
        self._last_stamp_ns = stamp
        if not self.enabled:
            return
        if self._last_acted_ns is not None and now - self._last_acted_ns < self.min_interval_ns:
            return
        self._last_acted_ns = now
        before = self.regulator.command.copy()
        command = self.regulator.update(normal, tangential, squeeze)
        if not np.array_equal(command, before):
            self.adjustments += 1
            self.publish(command, msg.header.stamp)

    def publish(self, command, stamp=None):
        msg = JointState(name=self.actuators, effort=[float(v) for v in command])
        msg.header.stamp = stamp if stamp is not None else self.get_clock().now().to_msg()
        msg.header.frame_id = self.frame_id
        self.publisher.publish(msg)
        self.published += 1

    def drop(self, cause: str, detail: str):
        self.dropped[cause] = self.dropped.get(cause, 0) + 1
        self.health.log_first(cause, f'not acting on contact forces ({cause}): {detail}')

    def on_enable(self, request, response):
        self.enabled = bool(request.data)
        self.regulator.reset()
        self._last_acted_ns = None
        self.publish(self.regulator.command)
        response.success = True
        response.message = ('enabled: regulating from the fixed grasp' if self.enabled
                            else 'disabled: back to the fixed grasp')
        self.get_logger().info(f'~/enable {self.enabled}: {response.message}')
        return response

    def report(self):
        rate = self._rate.rate(self.received, time.monotonic())
        reg = self.regulator
        level, message = names.OK, 'enabled' if self.enabled else 'disabled'
        if self.enabled and reg.at_bound.any():
            level, message = names.WARN, 'enabled; at the comfort bound: the limb may slide'
        values = {
            'enabled': self.enabled, 'contact_forces_received': self.received, 'input_rate_hz': f'{rate:.1f}',
            'grip_adjustments': self.adjustments, 'grip_cmd_published': self.published,
            'grip_cmd': ' '.join(f'{v:.3f}' for v in reg.command),
            'grip_state': ' '.join(STATE_NAMES.get(int(a), str(a)) for a in reg.actions),
            'at_comfort_bound': str(bool(reg.at_bound.any())),
            'load_beyond_comfort_bound': str(bool(reg.beyond_bound.any())),
        }
        values.update({f'dropped_{cause}': n for cause, n in sorted(self.dropped.items())})
        return level, message, self.description.name, values


def main(args=None) -> int:
    return run_node(GripControllerNode, args, (DescriptionError, RegulatorError), 'grip_controller')


if __name__ == '__main__':
    sys.exit(main())
