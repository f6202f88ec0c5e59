# UMA 2-finger rigid-link pHRI gripper (Ballesteros et al., Sensors 2020, Table 1).
# Lengths in m, angles in rad, stiffness in N/m.
name: uma_2f_rigid
finger_type: rigid            # a rigid coupler c closes the five-bar loop
fingers: 2
geometry:
  a: 0.040        # proximal phalanx
  b: 0.020        # crank of the distal phalanx
  c: 0.060        # rigid coupler, lever tip P3 to P2
  psi: 1.5707963267948966   # 90 deg
  e: 0.0278
  d: 0.025        # servo lever
  gamma: 0.9773843811168246 # 56 deg
  w: 0.010
  c1: 0.020       # not in Table 1: mid-phalanx, as on the 4-finger gripper
  c2: 0.020       # not in Table 1: as on the 4-finger gripper
return_spring:    # the paper's extension springs (164 N/m); rest length not published
  stiffness: 164.0
  rest_length: null
contact_threshold: 0.035
layout:
  - {side: 1, y: 0.0}     # right finger
  - {side: -1, y: 0.0}    # left finger
actuator: XL430-W250
measured_joints: [actuator, distal]   # theta1 follows from the five-bar kinematics
# The physical range of every signal [low, high]: outside it a value is not a measurement
# (a glitch, a corrupt line) and the driver and estimator drop it, counted as out_of_range.
# Angles: the fingers' mechanical travel with margin (the real recordings span θa -0.87 to
# 0.79, θ1 0 to 1.97, θ2 -0.02 to 1.40 rad); current: beyond the servo's stall current
# (1.4 A at 12 V); PWM: the duty ratio's own range.
limits:
  actuator: [-1.6, 1.6]     # rad
  proximal: [-0.5, 2.6]     # rad
  distal: [-0.5, 2.0]       # rad
  current: [-3.0, 3.0]      # A
  pwm: [-1.0, 1.0]          # duty ratio
# The grasp's own stiffness (gripper_driver/sim/stiffness.py, as for the 4-finger gripper).
# Both fingers sit at y = 0: no lever about Z, the grasp neither holds nor senses a twist.
grasp_stiffness:
  lateral: 1334.0   # N/m, along X
  yaw: 0.0          # N m/rad
# Where the fingers and the mounting flange sit in gripper_link (origin at the grasp
# centre, Z out of the palm toward the limb): the URDF (urdf/) and the simulator read them.
mount:
  finger_base_x: 0.020   # |x| of each finger's proximal joint O1 (a finger of side s is at x = −s·this)
  finger_base_z: -0.030  # z of the proximal joints
  palm_z: -0.0245        # the palm's surface
  flange_z: -0.070       # the mounting flange under the gripper's base (not published: measure yours)
