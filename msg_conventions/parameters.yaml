# The parameters several nodes share (msg_conventions/params.py): a node's parameters.yaml
# entry of one of these names takes every field it does not set from here.
shared:
  gripper:
    type: string
    default_value: taislab_4f_compliant
    description: >-
      gripper description: a shipped name (taislab_4f_compliant, uma_2f_rigid) or a YAML path
    read_only: true
  frame_id:
    type: string
    default_value: gripper_link
    description: frame_id of the published messages
    read_only: true
  diagnostics_period:
    type: double
    default_value: 1.0
    description: seconds between /diagnostics reports
    read_only: true
    unit: s
    validation:
      bounds<>: [0.01, 3600.0]
  # The age of the newest input a controller still acts on. The subscriptions' queue of a
  # per-sample topic (msg_conventions.names.SAMPLE_QUEUE_DEPTH) holds this long at the
  # fastest device, and the estimator's output filters start again after a gap this long.
  max_input_age:
    type: double
    default_value: 0.1
    description: an input older than this by its stamp is stale
    read_only: true
    unit: s
