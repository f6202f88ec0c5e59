"""Synthetic bags: a simulated run written as the driver would record it (`phri synth`).

Topics (under /gripper, RELIABLE / VOLATILE / KEEP_LAST 10 offered QoS):
`joint_states` (every joint; for the 2-finger gripper θ1 is the five-bar value computed
from the measured θa and θ2, as the driver publishes it), `actuator_current` and
`actuator_pwm` (JointState, names = actuator joints, effort = A / duty), the truth
`ground_truth/wrench` (WrenchStamped, gripper frame) and `ground_truth/limb_pose`
(PoseStamped: the limb's displacement from its rest grasp, x and z in the fingers' plane
and the yaw φ about Z). Every message of a sample carries its stamp, and is logged at it.

Bags are deterministic: the same arguments write the same bytes.
"""
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
from rosbags.typesys.stores.ros2_kilted import builtin_interfaces__msg__Time as Time
from rosbags.typesys.stores.ros2_kilted import geometry_msgs__msg__Point as Point
from rosbags.typesys.stores.ros2_kilted import geometry_msgs__msg__Pose as Pose
from rosbags.typesys.stores.ros2_kilted import geometry_msgs__msg__PoseStamped as PoseStamped
from rosbags.typesys.stores.ros2_kilted import geometry_msgs__msg__Quaternion as Quaternion
from rosbags.typesys.stores.ros2_kilted import sensor_msgs__msg__JointState as JointState
from rosbags.typesys.stores.ros2_kilted import std_msgs__msg__Header as Header

from gripper_driver.sim import PROFILES, GraspSimulator, Realism, SimulationError
from gripper_model.description import GripperDescription, load_description
from msg_conventions import names
from msg_conventions.stamps import split_ns

from .atomic import atomic_output, check_output
from .bagio import CONTRACT_QOS, TYPESTORE, WRENCH_TYPE, BagError, wrench_cdr
from .progress import Progress

JOINT_STATE_TYPE = 'sensor_msgs/msg/JointState'
POSE_TYPE = 'geometry_msgs/msg/PoseStamped'
DEFAULT_START_NS = 1_767_225_600_000_000_000   # 2026-01-01T00:00:00Z: fixed, so bags are reproducible


@dataclass
class SimRun:
    description: GripperDescription
    stamps_ns: np.ndarray        # (n,)
    joints: np.ndarray           # (n, F, 3) measured
    true_joints: np.ndarray      # (n, F, 3)
    current: np.ndarray          # (n, F)
    pwm: np.ndarray              # (n, F)
    wrench: np.ndarray           # (n, 3) truth on the gripper
    limb: np.ndarray             # (n, 3) [x, z, φ] displacement
    iterations: int              # Newton iterations in total


def simulate(description: GripperDescription, profile: str, seed: int, realism: Realism,
             duration: float, rate_hz: float, start_ns: int = DEFAULT_START_NS, progress=None) -> SimRun:
    """`progress(done, total)` hears the samples simulated."""
    sim = GraspSimulator(description, profile, seed, realism, duration=duration, rate_hz=rate_hz)
    n = int(round(duration * rate_hz))
    samples = []
    for k in range(n):
        samples.append(sim.step(k / rate_hz))
        if progress:
            progress(k + 1, n)
    stamps = np.array([start_ns + s.stamp_ns for s in samples], dtype=np.int64)
    return SimRun(description, stamps,
                  np.array([s.joints for s in samples]), np.array([s.true_joints for s in samples]),
                  np.array([s.current for s in samples]), np.array([s.pwm for s in samples]),
                  np.array([s.true_wrench for s in samples]), np.array([s.limb_displacement for s in samples]),
                  sim.iterations)


def _header(stamp_ns: int, frame_id: str) -> Header:
    sec, nanosec = split_ns(stamp_ns)
    return Header(stamp=Time(sec=sec, nanosec=nanosec), frame_id=frame_id)


def _joint_state(stamp_ns, frame_id, joint_names, position=(), effort=()):
    msg = JointState(header=_header(stamp_ns, frame_id), name=list(joint_names),
                     position=np.asarray(position, dtype=np.float64),
                     velocity=np.zeros(0, dtype=np.float64),
                     effort=np.asarray(effort, dtype=np.float64))
    return bytes(TYPESTORE.serialize_cdr(msg, JOINT_STATE_TYPE))


def _pose(stamp_ns, frame_id, x, z, phi):
    msg = PoseStamped(header=_header(stamp_ns, frame_id), pose=Pose(
        position=Point(x=float(x), y=0.0, z=float(z)),
        orientation=Quaternion(x=0.0, y=0.0, z=math.sin(phi / 2), w=math.cos(phi / 2))))
    return bytes(TYPESTORE.serialize_cdr(msg, POSE_TYPE))


def write_bag(path, run: SimRun, frame_id: str = names.DEFAULT_FRAME) -> int:
    """Write `run` as a rosbag2 bag at `path` (which must not exist). Returns messages written."""
    path = Path(path)
    if path.exists():
        raise BagError(f'{path}: already exists; choose a new output path')
    desc = run.description
    joint_names = names.joint_names(desc.n_fingers)
    actuators = names.actuator_joint_names(desc.n_fingers)
    qos = [CONTRACT_QOS]
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    # zstd-compressed MCAP chunks (what `ros2 bag record --storage-preset-profile zstd_fast`
    # writes): JointState names repeat in every message, so bags shrink about tenfold.
    writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    writer.open()
    count = 0
    try:
        conn = {
            'js': writer.add_connection(names.bag_topic(names.JOINT_STATES), JOINT_STATE_TYPE,
                                        typestore=TYPESTORE, offered_qos_profiles=qos),
            'cur': writer.add_connection(names.bag_topic(names.ACTUATOR_CURRENT), JOINT_STATE_TYPE,
                                         typestore=TYPESTORE, offered_qos_profiles=qos),
            'pwm': writer.add_connection(names.bag_topic(names.ACTUATOR_PWM), JOINT_STATE_TYPE,
                                         typestore=TYPESTORE, offered_qos_profiles=qos),
            'gt': writer.add_connection(names.bag_topic(names.GROUND_TRUTH_WRENCH), WRENCH_TYPE,
                                        typestore=TYPESTORE, offered_qos_profiles=qos),
            'limb': writer.add_connection(names.bag_topic(names.GROUND_TRUTH_LIMB_POSE), POSE_TYPE,
                                          typestore=TYPESTORE, offered_qos_profiles=qos),
        }
        for i, stamp in enumerate(run.stamps_ns.tolist()):
            writer.write(conn['js'], stamp, _joint_state(stamp, frame_id, joint_names,
                                                         position=run.joints[i].reshape(-1)))
            writer.write(conn['cur'], stamp, _joint_state(stamp, frame_id, actuators, effort=run.current[i]))
            writer.write(conn['pwm'], stamp, _joint_state(stamp, frame_id, actuators, effort=run.pwm[i]))
            writer.write(conn['gt'], stamp, wrench_cdr(stamp, frame_id, *run.wrench[i]))
            writer.write(conn['limb'], stamp, _pose(stamp, frame_id, *run.limb[i]))
            count += 5
    finally:
        writer.close()
    return count


# ------------------------------------------------------------------ phri synth
def add_arguments(parser):
    parser.add_argument('--gripper', default=names.DEFAULT_GRIPPER,
                        help='gripper description name or YAML path (default: %(default)s)')
    parser.add_argument('--profile', default='push_x', choices=PROFILES,
                        help='the person\'s interaction profile (default: %(default)s)')
    parser.add_argument('--seed', type=int, default=0, help='seed of profile, person and noise')
    parser.add_argument('--duration', type=float, default=15.0, help='seconds (default: %(default)s)')
    parser.add_argument('--rate', type=float, default=100.0, help='sample rate [Hz] (default: %(default)s)')
    parser.add_argument('--realism', default='full',
                        help="'full', 'ideal', or a comma list of servo_dynamics, friction, noise, "
                             "quantisation, person_variation (default: %(default)s)")
    parser.add_argument('--frame-id', default=names.DEFAULT_FRAME)
    parser.add_argument('--force', action='store_true', help='replace OUT_BAG if it exists')
    parser.add_argument('out_bag')


MAX_DURATION = 3600.0     # s: an hour of samples is already ~1 GB of bag
MAX_RATE = 2000.0         # Hz: the fastest protocol delivers 500


def run(args) -> int:
    if not (0 < args.duration <= MAX_DURATION and 0 < args.rate <= MAX_RATE):
        raise BagError(f'--duration must be in (0, {MAX_DURATION:g}] s and --rate in (0, {MAX_RATE:g}] Hz')
    check_output(args.out_bag, [args.gripper if Path(args.gripper).exists() else None], args.force, 'dir')
    try:
        realism = Realism.parse(args.realism)
    except ValueError as exc:
        raise BagError(f'--realism: {exc}') from exc
    description = load_description(args.gripper)
    try:
        with Progress('phri synth', 1) as bar:
            result = simulate(description, args.profile, args.seed, realism, args.duration, args.rate,
                              progress=bar.part(1))
    except (SimulationError, ValueError) as exc:
        raise BagError(f'simulation failed: {exc}') from exc
    with atomic_output(args.out_bag, [], args.force, 'dir') as staging:
        written = write_bag(staging, result, args.frame_id)
    print(f'{args.out_bag}: {len(result.stamps_ns)} samples, {written} messages '
          f'({description.name}, {args.profile}, seed {args.seed}, realism {realism.label()})')
    return 0
