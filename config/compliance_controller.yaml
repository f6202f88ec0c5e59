# Default parameters of compliance_controller (the values the node declares), for
# `--ros-args --params-file`. Descriptions, units and ranges: `ros2 param describe`.
compliance_controller:
  ros__parameters:
    command_frame_rpy:
    - 0.0
    - 0.0
    - 0.0
    deadband_release: 0.5
    diagnostics_period: 1.0
    force_limit: 60.0
    force_x.deadband: 1.5
    force_x.enabled: true
    force_x.gain: 0.002
    force_x.virtual_mass: 0.0
    force_z.deadband: 1.5
    force_z.enabled: false
    force_z.gain: 0.002
    force_z.virtual_mass: 0.0
    frame_id: gripper_link
    gripper: taislab_4f_compliant
    lowpass_cutoff_hz: 5.0
    max_angular_accel: 2.0
    max_angular_speed: 0.5
    max_input_age: 0.1
    max_linear_accel: 1.0
    max_linear_speed: 0.2
    max_travel: 0.3
    max_travel_angle: 0.7853981633974483
    resume_window: 0.5
    torque_limit: 2.4
    torque_z.deadband: 0.1
    torque_z.enabled: true
    torque_z.gain: 0.03
    torque_z.virtual_mass: 0.0
    wrench_frame_id: gripper_link
