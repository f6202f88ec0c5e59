"""Grip regulation by the friction cone (the grip-control paper's eq. 1 and Table 1):
contact_forces in, grip_cmd out. `regulator` is the ROS-free core, `node` the node."""
