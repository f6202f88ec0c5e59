# Generated from gripper_view/parameters.yaml by `python -m msg_conventions.params --write`:
# the node's defaults, for `--ros-args --params-file`. Descriptions, units and
# ranges: `ros2 param describe`, or docs/view.md.
gripper_view:
  ros__parameters:
    diagnostics_period: 1.0
    discovery_period: 1.0
    force_scale: 0.005
    foxglove_host: 127.0.0.1
    foxglove_port: 8765
    gripper: taislab_4f_compliant
    limb_pose: true
    mu: 0.5
    prefix: ''
    publish_description: true
    rate: 20.0
    stale_after: 0.5
    torque_scale: 3.0
