# The parameters of force_estimator, all read at start (msg_conventions/params.py says the fields).
force_estimator:
  gripper: {}
  method:
    type: string
    default_value: analytical
    description: estimation method
    read_only: true
    validation:
      one_of<>: [[analytical, learned, hybrid]]
  model_path:
    type: string
    default_value: ''
    description: trained model file from `phri train` (learned and hybrid methods)
    read_only: true
  frame_id:
    description: frame_id of the published wrench (the gripper frame)
  tare_window:
    type: int
    default_value: 10
    description: >-
      number of latest samples whose mean wrench ~/tare takes as the zero; also the samples
      in contact that are the grasp of contact_forces and limb_pose (again after ~/tare)
    read_only: true
    validation:
      bounds<>: [1, 100000]
  diagnostics_period: {}
  filter:
    type: string
    default_value: none
    description: >-
      filter on interaction_wrench and contact_forces: the raw per-sample estimate (none),
      the mean of the latest filter_window samples (moving_average), or a random-walk Kalman
      filter with the noises of the real recordings (kalman; docs/filter.md)
    read_only: true
    validation:
      one_of<>: [[none, moving_average, kalman]]
  filter_window:
    type: int
    default_value: 5
    description: samples the moving_average filter takes
    read_only: true
    validation:
      # 10 s at 100 Hz, beyond any use
      bounds<>: [1, 1000]
  intent_threshold:
    type: double
    default_value: 2.0
    description: a force in the X-Z plane at most this strong is no intent (intent is zero)
    read_only: true
    unit: N
    validation:
      bounds<>: [0.0, 100.0]
