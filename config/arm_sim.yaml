# Generated from arm_sim/parameters.yaml by `python -m msg_conventions.params --write`:
# the node's defaults, for `--ros-args --params-file`. Descriptions, units and
# ranges: `ros2 param describe`, or docs/arm_sim.md.
arm_sim:
  ros__parameters:
    command_timeout: 0.1
    diagnostics_period: 1.0
    gripper: taislab_4f_compliant
    hard_stop_singularity_threshold: 30.0
    joint_limit_margin: 0.1
    leaving_singularity_threshold_multiplier: 2.0
    lower_singularity_threshold: 17.0
    person_damping: 10.0
    person_delay: 0.0
    person_rot_damping: 0.2
    person_rot_stiffness: 1.0
    person_stiffness: 200.0
    person_task: guide
    publish_period: 0.005
    servo_period: 0.01
    start_joints:
    - 0.0
    - -0.7853981633974483
    - 0.0
    - -2.356194490192345
    - 0.0
    - 1.5707963267948966
    - 0.7853981633974483
