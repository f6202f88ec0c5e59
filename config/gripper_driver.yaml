# Generated from gripper_driver/parameters.yaml by `python -m msg_conventions.params --write`:
# the node's defaults, for `--ros-args --params-file`. Descriptions, units and
# ranges: `ros2 param describe`, or docs/driver.md.
gripper_driver:
  ros__parameters:
    autostart: true
    backend: ''
    baud: 0
    close_current: 0.5
    close_mode: pwm
    close_pwm: 0.28
    diagnostics_period: 1.0
    frame_id: gripper_link
    gripper: taislab_4f_compliant
    heartbeat_timeout: 0.5
    open_pwm: 0.15
    port: ''
    protocol: taislab_v8
    reconnect_period: 0.5
    silence_timeout: 1.0
    sim_profile: hold
    sim_profile_period: 20.0
    sim_rate: 100.0
    sim_realism: full
    sim_seed: 0
    sim_wrench_timeout: 0.1
    velocity_max_gap: 0.1
    velocity_window: 3
