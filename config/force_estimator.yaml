# Default parameters of force_estimator (the values the node declares), for
# `--ros-args --params-file`. Descriptions, units and ranges: `ros2 param describe`.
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
