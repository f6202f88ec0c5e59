"""The interface contract in code: names, frames, QoS, JointState <-> numpy, stamp pairing,
the nodes' parameter specs.

`names`, `pairing` and `params` are pure Python; `ros` holds the pieces that need rclpy and
the message packages and is imported only by nodes and bag tools.
"""
