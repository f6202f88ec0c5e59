# Generated from grip_controller/parameters.yaml by `python -m msg_conventions.params --write`:
# the node's defaults, for `--ros-args --params-file`. Descriptions, units and
# ranges: `ros2 param describe`, or docs/grip_controller.md.
grip_controller:
  ros__parameters:
    band_loose: 0.95
    band_stable: 1.25
    band_tight: 1.45
    diagnostics_period: 1.0
    floor: 0.28
    force_margin: 0.1
    frame_id: gripper_link
    gripper: taislab_4f_compliant
    max_input_age: 0.1
    mu: 0.5
    rate: 100.0
    safety_factor: 1.2
    step: 0.005
