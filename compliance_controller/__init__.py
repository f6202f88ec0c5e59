"""Active compliance: the interaction wrench becomes an end-effector twist. ROS-free core:
`law` (the control law, its parameters and ranges), `stability` (the envelope the gains must
stay in), `safety` (the supervisor between the wrenches and the arm: rejections, stops,
enable); `node` is the ROS node."""
