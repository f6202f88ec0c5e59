"""Names and values of the interface contract (docs/interface.md): topics, frames, joints,
wrench axes, the default gripper and the publishers' QoS. No other module spells them, but
for the defaults the nodes share: parameters.yaml beside this file holds those (params.py)."""
from .params import SHARED_SPEC

NAMESPACE = '/gripper'
DEFAULT_FRAME = SHARED_SPEC.default('frame_id')
DEFAULT_GRIPPER = SHARED_SPEC.default('gripper')
# [s] the age of the newest input a controller still acts on (the default of both
# controllers' `max_input_age`); what must span it derives from it.
MAX_INPUT_AGE = SHARED_SPEC.default('max_input_age')

JOINT_STATES = 'joint_states'
ACTUATOR_CURRENT = 'actuator_current'
ACTUATOR_PWM = 'actuator_pwm'
INTERACTION_WRENCH = 'interaction_wrench'
GROUND_TRUTH_WRENCH = 'ground_truth/wrench'
GROUND_TRUTH_LIMB_POSE = 'ground_truth/limb_pose'   # simulated bags: the limb's displacement in the grasp
BASELINE_WRENCH = 'baseline/interaction_wrench'
TWIST_CMD = 'twist_cmd'
GRIP_CMD = 'grip_cmd'                  # grip controller -> driver: goal PWM duty per actuator joint
CONTACT_FORCES = 'contact_forces'      # estimator: per-finger normal / tangential / squeeze [N]
INTENT = 'intent'                      # estimator: the intended force in the X-Z plane, zero for none
LIMB_POSE = 'limb_pose'                # estimator: the forearm's estimated displacement in the grasp
DIAGNOSTICS = '/diagnostics'
# Hand guiding (the compliance controller's further inputs)
ENABLING_DEVICE = 'enabling_device'    # std_msgs/Bool: true only while held, >= 20 Hz
PROTECTIVE_STOP = 'protective_stop'    # std_msgs/Bool: true stops now and latches
SERVO_STATUS = 'servo_status'          # std_msgs/Int8: MoveIt Servo's StatusCode
ARM_POSE = 'arm_pose'                  # geometry_msgs/PoseStamped: gripper_link in the arm's base frame

# Per-finger joint roles, in the order the core's arrays use: [θa, θ1, θ2].
JOINT_ROLES = ('actuator', 'proximal', 'distal')
ACTUATOR, PROXIMAL, DISTAL = range(3)

# The wrench components the gripper observes, in the order the core's arrays use.
WRENCH_AXES = ('force_x', 'force_z', 'torque_z')
WRENCH_UNITS = {'force_x': 'N', 'force_z': 'N', 'torque_z': 'N·m'}

# Every publisher of the contract: RELIABLE, VOLATILE, KEEP_LAST of this depth, so both
# reliable and best-effort subscribers match (msg_conventions.ros and phri_tools.bagio build
# their QoS objects from it).
QOS_DEPTH = 10

# The queue of a subscription to a per-sample topic (joint_states, interaction_wrench): the
# samples MAX_INPUT_AGE spans at the fastest device (50 at 0.1 s). A consumer held up for
# that long (a 2-core machine under load) then loses nothing that reached it; a sample older
# than that the controller refuses anyway.
FASTEST_SAMPLE_RATE = 500.0   # [Hz]
SAMPLE_QUEUE_DEPTH = round(MAX_INPUT_AGE * FASTEST_SAMPLE_RATE)

# Levels of diagnostic_msgs/DiagnosticStatus.
OK, WARN, ERROR = 0, 1, 2


def bag_topic(relative_name: str) -> str:
    """Absolute topic name under the reference namespace, as bags record it."""
    return f'{NAMESPACE}/{relative_name}'


def joint_name(finger: int, role: str) -> str:
    """Name of one joint; `finger` counts from 1."""
    if role not in JOINT_ROLES:
        raise ValueError(f'unknown joint role {role!r}; expected one of {JOINT_ROLES}')
    return f'finger{finger}_{role}_joint'


def joint_names(n_fingers: int) -> tuple[str, ...]:
    """All joints of a gripper, finger by finger, each as [actuator, proximal, distal]."""
    return tuple(joint_name(f, role) for f in range(1, n_fingers + 1) for role in JOINT_ROLES)


def actuator_joint_names(n_fingers: int) -> tuple[str, ...]:
    return tuple(joint_name(f, 'actuator') for f in range(1, n_fingers + 1))


CONTACT_QUANTITIES = ('normal', 'tangential', 'squeeze')


def contact_force_names(n_fingers: int) -> tuple[str, ...]:
    """Names of `contact_forces` entries, finger by finger: finger{i}_normal, _tangential, _squeeze."""
    return tuple(f'finger{f}_{q}' for f in range(1, n_fingers + 1) for q in CONTACT_QUANTITIES)


# The arm (arm_sim, or a real arm's state broadcaster and MoveIt Servo, remapped).
ARM_BASE_FRAME = 'panda_link0'
ARM_JOINT_STATES = 'arm/joint_states'
# The simulated person (arm_sim): their wrench on the grasp, which the grasp simulator takes
# (gripper_driver, backend sim, sim_profile topic), and where they pull it to.
PERSON_WRENCH = 'person/wrench'        # WrenchStamped in gripper_link
PERSON_TARGET = 'person/target'        # PoseStamped in the arm's base frame

# The type each topic of the contract carries, as bags name them (docs/interface.md).
_JOINT_STATE = 'sensor_msgs/msg/JointState'
_WRENCH, _POSE, _BOOL = 'geometry_msgs/msg/WrenchStamped', 'geometry_msgs/msg/PoseStamped', 'std_msgs/msg/Bool'
TOPIC_TYPES = {
    JOINT_STATES: _JOINT_STATE, ACTUATOR_CURRENT: _JOINT_STATE, ACTUATOR_PWM: _JOINT_STATE,
    GRIP_CMD: _JOINT_STATE, CONTACT_FORCES: _JOINT_STATE, ARM_JOINT_STATES: _JOINT_STATE,
    INTERACTION_WRENCH: _WRENCH, GROUND_TRUTH_WRENCH: _WRENCH, BASELINE_WRENCH: _WRENCH, PERSON_WRENCH: _WRENCH,
    GROUND_TRUTH_LIMB_POSE: _POSE, LIMB_POSE: _POSE, ARM_POSE: _POSE, PERSON_TARGET: _POSE,
    TWIST_CMD: 'geometry_msgs/msg/TwistStamped', INTENT: 'geometry_msgs/msg/Vector3Stamped',
    ENABLING_DEVICE: _BOOL, PROTECTIVE_STOP: _BOOL, SERVO_STATUS: 'std_msgs/msg/Int8',
    DIAGNOSTICS: 'diagnostic_msgs/msg/DiagnosticArray',
}
