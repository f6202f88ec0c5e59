# The parameters of grip_controller, all read at start (msg_conventions/params.py says the
# fields); Table 1 and eq. 1 are those of docs/grip_controller.md.
grip_controller:
  gripper:
    description: 'gripper description: its comfort bound caps the grip'
  frame_id:
    description: frame_id of grip_cmd
  mu:
    type: double
    default_value: 0.5
    description: static friction coefficient assumed in eq. 1 (the conservative 0.5)
    read_only: true
    validation:
      bounds<>: [0.05, 2.0]
  safety_factor:
    type: double
    default_value: 1.2
    description: 'grip overage: a load needs safety_factor x T / mu of normal force'
    read_only: true
    validation:
      bounds<>: [1.0, 3.0]
  band_loose:
    type: double
    default_value: 0.95
    description: 'Table 1: R below this is no/poor grip (close 2 steps)'
    read_only: true
    validation:
      bounds<>: [0.1, 5.0]
  band_stable:
    type: double
    default_value: 1.25
    description: 'Table 1: R below this is a loose grip (close 1 step)'
    read_only: true
    validation:
      bounds<>: [0.1, 5.0]
  band_tight:
    type: double
    default_value: 1.45
    description: 'Table 1: R above this is a tight grip (open 2 steps)'
    read_only: true
    validation:
      bounds<>: [0.1, 5.0]
  step:
    type: double
    default_value: 0.005
    description: goal PWM duty ratio of one step (885 units = 1)
    read_only: true
    validation:
      bounds<>: [0.001, 0.1]
  force_margin:
    type: double
    default_value: 0.1
    description: >-
      the estimated grip force is held to the comfort bound's finger force / (1 + this):
      the estimate's error near the bound, so the true squeeze stays within it (bench.grip)
    read_only: true
    validation:
      bounds<>: [0.0, 0.5]
  floor:
    type: double
    default_value: 0.28
    description: >-
      goal PWM duty of the fixed grasp: the grip starts and ends here and goes below only
      while the grip force is past the comfort bound (the driver's close_pwm)
    read_only: true
    validation:
      bounds<>: [0.0, 1.0]
  rate:
    type: double
    default_value: 100.0
    description: at most this many grip adjustments per second
    read_only: true
    unit: Hz
    validation:
      bounds<>: [1.0, 1000.0]
  max_input_age:
    description: 'an estimate older than this by its stamp is stale: the grip holds'
    validation:
      bounds<>: [0.005, 2.0]
  diagnostics_period: {}
