# The parameters of gripper_driver, all read at start (msg_conventions/params.py says the
# fields). The `sim_*` ones are read by the sim backend only.
gripper_driver:
  backend:
    type: string
    default_value: ''
    description: >-
      where samples come from: serial (hardware on `port`) or sim (the grasp simulator);
      empty: serial when a port is given, else sim
    read_only: true
    validation:
      one_of<>: [['', serial, sim]]
  protocol:
    type: string
    default_value: taislab_v8
    description: serial protocol
    read_only: true
    validation:
      one_of<>: [[taislab_v8, phri_frame_v1]]
  port:
    type: string
    default_value: ''
    description: serial port path, e.g. /dev/ttyACM0 (a missing port is retried until it appears)
    read_only: true
  baud:
    type: int
    default_value: 0
    description: >-
      baud rate; 0 = the protocol's (taislab_v8 500000, phri_frame_v1 1000000); else at least
      what the protocol's samples need and at most 12 Mbaud
    read_only: true
    validation:
      # 12 Mbaud: the fastest USB-serial bridges (FTDI FT232H)
      bounds<>: [0, 12000000]
  gripper: {}
  frame_id:
    description: frame_id of the published joint states
  close_mode:
    type: string
    default_value: pwm
    description: ~/grip true closes by goal PWM (pwm) or by a current limit (current)
    read_only: true
    validation:
      one_of<>: [[pwm, current]]
  close_pwm:
    type: double
    default_value: 0.28
    description: closing goal PWM duty ratio in [0, 1] (0.28 = 250 of 885, the paper's grasp)
    read_only: true
  close_current:
    type: double
    default_value: 0.5
    description: closing current limit (close_mode current; phri_frame_v1 only)
    read_only: true
    unit: A
  open_pwm:
    type: double
    default_value: 0.15
    description: opening PWM duty ratio in [0, 1]
    read_only: true
  heartbeat_timeout:
    type: double
    default_value: 0.5
    description: 'phri_frame_v1: the device relaxes if the host is silent this long'
    read_only: true
    unit: s
    validation:
      bounds<>: [0.01, 60.0]
  reconnect_period:
    type: double
    default_value: 0.5
    description: seconds between attempts to (re)open a missing port
    read_only: true
    unit: s
    validation:
      bounds<>: [0.01, 60.0]
  silence_timeout:
    type: double
    default_value: 1.0
    description: seconds without bytes after which the link is reported silent
    read_only: true
    unit: s
    validation:
      bounds<>: [0.01, 60.0]
  velocity_window:
    type: int
    default_value: 3
    description: moving-average size of the joint-velocity filter (samples)
    read_only: true
    validation:
      bounds<>: [1, 1000]
  velocity_max_gap:
    type: double
    default_value: 0.1
    description: a longer time step between samples restarts the velocity filter
    read_only: true
    unit: s
    validation:
      bounds<>: [0.001, 10.0]
  diagnostics_period: {}
  autostart:
    type: bool
    default_value: true
    description: >-
      configure and activate at start-up (false: wait for the lifecycle services, e.g.
      ros2 lifecycle set)
    read_only: true
  sim_profile:
    type: string
    default_value: hold
    description: >-
      the simulated person; topic: their wrench from the person/wrench topic (arm_sim) instead
      of a built-in profile
    read_only: true
    validation:
      one_of<>: [[hold, push_x, twist, push_z, cross, circle, pull_free, topic]]
  sim_seed:
    type: int
    default_value: 0
    description: seed of the simulated person, profile and sensor noise
    read_only: true
  sim_realism:
    type: string
    default_value: full
    description: >-
      'full', 'ideal', or a comma list of servo_dynamics, friction, noise, quantisation,
      person_variation
    read_only: true
  sim_rate:
    type: double
    default_value: 100.0
    description: simulated sample rate
    read_only: true
    unit: Hz
    validation:
      bounds<>: [1.0, 1000.0]
  sim_profile_period:
    type: double
    default_value: 20.0
    description: the profile repeats every this many seconds
    read_only: true
    unit: s
    validation:
      bounds<>: [2.0, 3600.0]
  sim_wrench_timeout:
    type: double
    default_value: 0.1
    description: "sim_profile topic: an older person's wrench (by its stamp) is not applied"
    read_only: true
    unit: s
    validation:
      bounds<>: [0.001, 10.0]
