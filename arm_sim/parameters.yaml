# The parameters of arm_sim, all read at start (msg_conventions/params.py says the fields);
# docs/arm_sim.md says what they do. The Servo's are MoveIt Servo's of the same name.
arm_sim:
  gripper:
    description: 'gripper description: its mount puts gripper_link on the flange'
  start_joints:
    type: double_array
    default_value: [0.0, -0.7853981633974483, 0.0, -2.356194490192345, 0.0, 1.5707963267948966,
                    0.7853981633974483]
    description: "the arm's joint angles at start (default: Franka's ready pose)"
    read_only: true
    unit: rad
    validation:
      bounds<>: [-3.1416, 3.7525]
  servo_period:
    type: double
    default_value: 0.01
    description: "the Servo's period (MoveIt Servo's publish_period)"
    read_only: true
    unit: s
    validation:
      bounds<>: [0.001, 0.05]
  publish_period:
    type: double
    default_value: 0.005
    description: >-
      the simulation runs in ticks of this, each ending with arm_pose published (arm/joint_states,
      servo_status and the person's wrench and target: once a Servo period)
    read_only: true
    unit: s
    validation:
      bounds<>: [0.001, 0.01]
  command_timeout:
    type: double
    default_value: 0.1
    description: "a twist older than this stops the arm (Servo's incoming_command_timeout)"
    read_only: true
    unit: s
    validation:
      bounds<>: [0.01, 1.0]
  lower_singularity_threshold:
    type: double
    default_value: 17.0
    description: condition number of the Jacobian where the Servo starts to decelerate
    read_only: true
    validation:
      bounds<>: [2.0, 1000.0]
  hard_stop_singularity_threshold:
    type: double
    default_value: 30.0
    description: condition number where the Servo halts (above the lower one)
    read_only: true
    validation:
      bounds<>: [2.0, 1000.0]
  leaving_singularity_threshold_multiplier:
    type: double
    default_value: 2.0
    description: the thresholds times this while moving away from a singularity
    read_only: true
    validation:
      bounds<>: [1.0, 10.0]
  joint_limit_margin:
    type: double
    default_value: 0.1
    description: a joint this close to its bound and commanded toward it halts the arm
    read_only: true
    unit: rad
    validation:
      bounds<>: [0.0, 0.5]
  person_task:
    type: string
    default_value: guide
    description: what the person does from ~/start_task on
    read_only: true
    validation:
      one_of<>: [[hold, guide, push, twist]]
  person_stiffness:
    type: double
    default_value: 200.0
    description: "the person's arm's stiffness toward the target"
    read_only: true
    unit: N/m
    validation:
      bounds<>: [0.0, 10000.0]
  person_damping:
    type: double
    default_value: 10.0
    description: "the person's arm's damping"
    read_only: true
    unit: N·s/m
    validation:
      bounds<>: [0.0, 200.0]
  person_rot_stiffness:
    type: double
    default_value: 1.0
    description: "the person's rotational stiffness"
    read_only: true
    unit: N·m/rad
    validation:
      bounds<>: [0.0, 500.0]
  person_rot_damping:
    type: double
    default_value: 0.2
    description: "the person's rotational damping"
    read_only: true
    unit: N·m·s/rad
    validation:
      bounds<>: [0.0, 50.0]
  person_delay:
    type: double
    default_value: 0.0
    description: "the person's reaction delay"
    read_only: true
    unit: s
    validation:
      bounds<>: [0.0, 0.5]
  diagnostics_period: {}
