"""gripper_driver: the suite's contact with the gripper, real or simulated.

ROS-free core: `protocols` (one module per wire protocol), `link` (a serial port that
survives pulled cables), `velocity` (joint-velocity filter for quantised encoders),
`stamp_guard` (sample stamps that advance and are never made up), `joint_completion` (the
joints a gripper does not measure), `grip_command` (the gate for grip_cmd), `backend` (the
node's backend interface), `serial_backend` (protocol + link behind it), `sim` (the grasp
simulator) and `sim_backend` (it, behind the same interface). The ROS node is
`gripper_driver.node`; the pty device emulators are `phri_live.emulators`.
"""
