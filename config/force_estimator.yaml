# Generated from force_estimator/parameters.yaml by `python -m msg_conventions.params --write`:
# the node's defaults, for `--ros-args --params-file`. Descriptions, units and
# ranges: `ros2 param describe`, or docs/force_estimator.md.
force_estimator:
  ros__parameters:
    diagnostics_period: 1.0
    filter: none
    filter_window: 5
    frame_id: gripper_link
    gripper: taislab_4f_compliant
    intent_threshold: 2.0
    method: analytical
    model_path: ''
    tare_window: 10
