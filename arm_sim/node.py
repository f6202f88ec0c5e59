"""arm_sim node: the MuJoCo Panda behind a Servo-like twist interface, with the person in the
loop (docs/arm_sim.md).

Subscribes `twist_cmd` (TwistStamped, frame_id gripper_link or panda_link0). Publishes
`arm_pose` (gripper_link in panda_link0) every `publish_period`, and once a Servo period
`arm/joint_states`, `servo_status` (std_msgs/Int8, MoveIt Servo's StatusCode),
`person/wrench` (the simulated person's wrench on the grasp, gripper_link: the grasp
simulator's input, `gripper_driver -p sim_profile:=topic`) and `person/target` (where the
person pulls the grasp to, panda_link0). Services: `~/start_task` (Trigger: the person
starts `person_task` from where the grasp is) and `~/block` (SetBool: the joints held still
whatever is commanded, a blocked arm).

The simulation runs in real time in its own thread, one `publish_period` of physics per tick; a
twist is taken when it arrives. A twist in another frame is refused and counted; a
non-finite one is a zero twist, counted.
"""
import sys
import threading
import time

import numpy as np
from geometry_msgs.msg import PoseStamped, TwistStamped, WrenchStamped
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Int8
from std_srvs.srv import SetBool, Trigger

from gripper_model.description import DescriptionError, load_description
from msg_conventions import names
from msg_conventions.params import load_spec
from msg_conventions.ros import Health, contract_qos, declare_parameters, ns_to_stamp, run_node

from .arm import ArmSim
from .model import JOINTS, Pose
from .person import TASKS, PersonParams
from .servo import NO_WARNING, STATUS_TEXT, ServoParams

SPEC = load_spec('arm_sim')     # arm_sim/parameters.yaml
BEHIND = 0.95                   # a real-time factor below this since the last report: a warning


class ArmSimNode(Node):

    def __init__(self):
        super().__init__('arm_sim')
        p = declare_parameters(self, SPEC)
        if p['person_task'] not in TASKS:
            raise ValueError(f"person_task {p['person_task']!r}: expected one of {list(TASKS)}")
        mount = load_description(p['gripper']).mount
        servo = ServoParams(p['servo_period'], p['command_timeout'], p['lower_singularity_threshold'],
                            p['hard_stop_singularity_threshold'], p['leaving_singularity_threshold_multiplier'],
                            p['joint_limit_margin'])
        person = PersonParams(p['person_stiffness'], p['person_damping'], p['person_rot_stiffness'],
                              p['person_rot_damping'], p['person_delay'])
        self.sim = ArmSim(mount.flange_z, mount.palm_z, p['start_joints'], servo, person, p['person_task'])
        self.period = p['publish_period']
        self.ticks_per_servo_period = max(1, int(round(p['servo_period'] / self.period)))
        self.lock = threading.Lock()
        qos = contract_qos()
        self.joint_pub = self.create_publisher(JointState, names.ARM_JOINT_STATES, qos)
        self.pose_pub = self.create_publisher(PoseStamped, names.ARM_POSE, qos)
        self.status_pub = self.create_publisher(Int8, names.SERVO_STATUS, qos)
        self.wrench_pub = self.create_publisher(WrenchStamped, names.PERSON_WRENCH, qos)
        self.target_pub = self.create_publisher(PoseStamped, names.PERSON_TARGET, qos)
        self.create_subscription(TwistStamped, names.TWIST_CMD, self.on_twist, qos)
        self.create_service(Trigger, '~/start_task', self.on_start_task)
        self.create_service(SetBool, '~/block', self.on_block)
        self.health = Health(self, 'arm', p['diagnostics_period'], self.report)
        self.status_counts: dict[int, int] = {}
        self.late_ticks = 0
        self.busy = 0.0                 # CPU seconds the simulation thread spent
        self._wall_start = None
        self._last_report = (0.0, 0.0)  # (sim time, monotonic) at the last /diagnostics
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name='arm_sim', daemon=True)
        self._thread.start()
        self.get_logger().info(
            f'arm_sim ready: Panda with {p["gripper"]} at the flange, task {p["person_task"]!r} '
            f'(call ~/start_task), twists in {names.DEFAULT_FRAME} or {names.ARM_BASE_FRAME}')

    # ------------------------------------------------------------------ callbacks
    def on_twist(self, msg: TwistStamped):
        t = msg.twist
        twist = (t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z)
        with self.lock:
            refused = self.sim.command(twist, msg.header.frame_id)
            non_finite = self.sim.counts['non_finite']
        if refused:
            self.health.log_first('unknown_frame', f'refusing twist_cmd: {refused}')
        elif non_finite and not np.isfinite(twist).all():
            self.health.log_first('non_finite', 'a twist_cmd with a NaN or infinite component: taken as zero')

    def on_start_task(self, request, response):
        with self.lock:
            self.sim.start_task()
        response.success = True
        response.message = f'the person starts {self.sim.person.task!r} from the present pose'
        self.get_logger().info(response.message)
        return response

    def on_block(self, request, response):
        with self.lock:
            self.sim.block(bool(request.data))
        response.success = True
        response.message = 'the joints are held still' if request.data else 'the joints move again'
        self.get_logger().info(f'~/block {request.data}: {response.message}')
        return response

    # ------------------------------------------------------------------ the simulation thread
    def _run(self):
        self._wall_start = next_time = time.monotonic()
        tick = 0
        while not self._stop.is_set():
            began = time.thread_time()
            with self.lock:
                self.sim.advance(self.period)
                self.status_counts[self.sim.status] = self.status_counts.get(self.sim.status, 0) + 1
                self._publish(every_servo_period=tick % self.ticks_per_servo_period == 0)
            self.busy += time.thread_time() - began
            tick += 1
            next_time += self.period
            delay = next_time - time.monotonic()
            if delay > 0:
                self._stop.wait(delay)
            elif delay < -1.0:              # far behind (a stalled machine): do not race
                self.late_ticks += 1
                next_time = time.monotonic()

    def _publish(self, every_servo_period: bool):
        """arm_pose every tick; the joints, the status and the person once a Servo period."""
        if not self.context.ok():
            return
        stamp = ns_to_stamp(self.get_clock().now().nanoseconds)
        pose = self.sim.pose()
        self.pose_pub.publish(_pose(stamp, names.ARM_BASE_FRAME, pose.position, pose.quaternion()))
        if not every_servo_period:
            return
        q, dq, tau = self.sim.joints()
        joints = JointState(name=list(JOINTS), position=q.tolist(), velocity=dq.tolist(), effort=tau.tolist())
        joints.header.stamp = stamp
        self.joint_pub.publish(joints)
        self.status_pub.publish(Int8(data=int(self.sim.status)))
        w = self.sim.person_wrench_in_gripper()
        wrench = WrenchStamped()
        wrench.header.stamp, wrench.header.frame_id = stamp, names.DEFAULT_FRAME
        f, t = wrench.wrench.force, wrench.wrench.torque
        f.x, f.y, f.z, t.x, t.y, t.z = (float(v) for v in w)
        self.wrench_pub.publish(wrench)
        target = self.sim.person.target
        if target is not None:
            self.target_pub.publish(_pose(stamp, names.ARM_BASE_FRAME, target[0], Pose(*target).quaternion()))

    def report(self):
        with self.lock:
            sim = self.sim
            status, counts, t, blocked = sim.status, dict(sim.counts), sim.time, sim.blocked
            phase = sim.person.phase if sim.person.t0 is not None else 'not started'
        now = time.monotonic()
        wall = now - self._wall_start if self._wall_start else 0.0
        last_t, last_wall = self._last_report
        recent = (t - last_t) / (now - last_wall) if now > last_wall and last_wall else 1.0
        self._last_report = (t, now)
        level, message = names.OK, STATUS_TEXT[status]
        if status != NO_WARNING:
            level = names.WARN
        if blocked:
            level, message = names.WARN, f'{message}; blocked: the joints are held'
        if self.late_ticks:
            level, message = names.WARN, f'{message}; fell behind real time {self.late_ticks} times'
        if recent < BEHIND:
            # the arm then moves slower than commanded in wall time: a supervisor listening
            # to arm_pose sees an arm that does not follow
            level, message = names.WARN, f'{message}; behind real time: {recent:.2f} since the last report'
        values = {'servo_status': status, 'sim_time': f'{t:.2f}',
                  'real_time_factor': f'{t / wall:.3f}' if wall > 0 else 'n/a',
                  'real_time_factor_recent': f'{recent:.3f}',
                  'cpu_per_sim_second': f'{self.busy / t:.3f}' if t > 0 else 'n/a',
                  'late_resyncs': self.late_ticks, 'blocked': blocked, 'person_phase': phase,
                  'twists_taken': counts['commands'], 'twists_refused_unknown_frame': counts['unknown_frame'],
                  'twists_non_finite_taken_as_zero': counts['non_finite'],
                  'stops_for_stale_commands': counts['stale_stops']}
        values.update({f'periods_status_{code}': n for code, n in sorted(self.status_counts.items())})
        return level, message, 'arm_sim', values

    def destroy_node(self):
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        super().destroy_node()


def _pose(stamp, frame_id, position, quaternion) -> PoseStamped:
    msg = PoseStamped()
    msg.header.stamp, msg.header.frame_id = stamp, frame_id
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in position)
    o = msg.pose.orientation
    o.x, o.y, o.z, o.w = (float(v) for v in quaternion)
    return msg


def main(args=None) -> int:
    return run_node(ArmSimNode, args, (DescriptionError, ValueError), 'arm_sim')


if __name__ == '__main__':
    sys.exit(main())
