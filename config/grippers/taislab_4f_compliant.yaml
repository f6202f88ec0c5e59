# TaISLab 4-finger compliant pHRI gripper (Ruiz-Ruiz et al., Machines 2022).
# Parameters from the authors' published estimator (their public repository, see bags/real/README.md).
# Lengths in m, angles in rad, stiffness in N/m.
name: taislab_4f_compliant
finger_type: compliant        # an elastic link S2 drives the distal phalanx
fingers: 4
geometry:
  a: 0.040        # proximal phalanx, O1 to O2
  b: 0.020        # crank of the distal phalanx, O2 to P2 (where both springs attach)
  psi: 1.5707963267948966   # angle between the crank b and the distal phalanx
  e: 0.028        # O1 to the servo axis, at angle -gamma
  d: 0.050        # servo lever
  gamma: 0.9879   # 56.6 deg
  w: 0.010        # phalanx width (does not enter the statics of normal contact forces)
  c1: 0.020       # contact point along the proximal phalanx
  c2: 0.020       # contact point along the distal phalanx
return_spring:    # S1, spans O1 to P2
  stiffness: 60.0
  rest_length: 0.016
elastic_link:     # S2, spans the lever tip P3 to P2
  stiffness: 675.0
  rest_length: 0.057
contact_threshold: 0.035   # a finger touches the limb when theta2 >= this
# Where each finger sits. `side` (+1 or -1) is the sign with which the finger's lateral
# force enters the gripper's X: fingers 1 and 4 close from one side, 2 and 3 from the
# other, as in the authors' sums. `y` is the finger's position along the forearm
# (gripper Y); the two opposing pairs are D = 0.080 m apart.
layout:
  - {side: 1, y: -0.040}
  - {side: -1, y: -0.040}
  - {side: -1, y: 0.040}
  - {side: 1, y: 0.040}
actuator: XC430-W150
measured_joints: [actuator, proximal, distal]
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
# Comfort bound of the grip (docs/grip_controller.md): a finger's normal force on the limb,
# both pads, at most 10 N (5 N a pad: 5.8 mm into the simulated median forearm's 10 mm of
# soft tissue, 9.6 mm into the softest drawn; never onto bone), and the goal PWM at which
# the simulated median forearm carries that at rest (docs/simulator.md: 0.30 N·m, duty 0.46).
comfort:
  max_finger_force: 10.0
  max_grip_pwm: 0.46
# The grasp's own stiffness on the median forearm at the closed grasp, derived from the
# simulator's model of this description (gripper_driver/sim/stiffness.py: springs, servo
# torque limit, soft tissue, no friction; a 2 N / 0.1 N m push each way). The compliance
# controller's stability envelope puts the person in series with it, 1.5x stiffer
# (docs/stability.md).
grasp_stiffness:
  lateral: 687.0    # N/m, along X
  yaw: 1.09         # N m/rad, about Z
# Where the fingers and the mounting flange sit in gripper_link (origin at the grasp
# centre, Z out of the palm toward the limb): the URDF (urdf/) and the simulator read them.
mount:
  finger_base_x: 0.020   # |x| of each finger's proximal joint O1 (a finger of side s is at x = −s·this)
  finger_base_z: -0.030  # z of the proximal joints
  palm_z: -0.0245        # the palm's surface (a median forearm resting on it is centred at z = 0)
  flange_z: -0.080       # the mounting flange under the gripper's base (not published: measure yours)
