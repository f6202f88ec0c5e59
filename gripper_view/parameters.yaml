# The parameters of gripper_view, all read at start (msg_conventions/params.py says the
# fields); what they draw and serve: docs/view.md.
gripper_view:
  gripper:
    description: 'gripper description: its URDF and kinematics'
  prefix:
    type: string
    default_value: ''
    description: "prefix of the URDF's frames (the xacro's prefix:=): the markers are in PREFIXgripper_link"
    read_only: true
  rate:
    type: double
    default_value: 20.0
    description: markers published per second
    read_only: true
    unit: Hz
    validation:
      bounds<>: [10.0, 100.0]
  stale_after:
    type: double
    default_value: 0.5
    description: an input that has not arrived for this long is not drawn
    read_only: true
    unit: s
    validation:
      bounds<>: [0.05, 10.0]
  force_scale:
    type: double
    default_value: 0.005
    description: 'arrow length per newton of force (20 N: 10 cm)'
    read_only: true
    unit: m/N
    validation:
      bounds<>: [0.0001, 0.1]
  torque_scale:
    type: double
    default_value: 3.0
    description: angle of the torque arc per newton metre about Z
    read_only: true
    unit: rad/(N m)
    validation:
      bounds<>: [0.1, 100.0]
  mu:
    type: double
    default_value: 0.5
    description: >-
      a finger is drawn slipping when its tangential load exceeds mu x its normal force
      (the grip controller's mu)
    read_only: true
    validation:
      bounds<>: [0.05, 2.0]
  foxglove_port:
    type: int
    default_value: 8765
    description: port of the Foxglove WebSocket server; 0 turns it off
    read_only: true
    validation:
      bounds<>: [0, 65535]
  foxglove_host:
    type: string
    default_value: 127.0.0.1
    description: 'address the Foxglove server listens on; 0.0.0.0 serves every interface (the lab network)'
    read_only: true
  discovery_period:
    type: double
    default_value: 1.0
    description: "seconds between looks for the namespace's topics to serve"
    read_only: true
    unit: s
    validation:
      bounds<>: [0.1, 60.0]
  publish_description:
    type: bool
    default_value: true
    description: >-
      publish robot_description (transient local) from the URDF; false where
      robot_state_publisher does
    read_only: true
  limb_pose:
    type: bool
    default_value: true
    description: >-
      draw the forearm's estimated pose: while the view subscribes to limb_pose the estimator
      fits it for every sample (docs/limb_pose.md), about half its time again (docs/view.md)
    read_only: true
  diagnostics_period: {}
