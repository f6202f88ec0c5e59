"""The interface contract in code (docs/interface.md).

Pure Python: `names` (topics, frames, joints, wrench axes, QoS depth, diagnostic levels),
`stamps` (stamps as integer nanoseconds), `joints` (JointState <-> numpy), `contact`
(contact_forces <-> numpy), `wire` (the per-sample messages as CDR bytes), `pairing` (stamp
pairing), `frozen` (a sensor whose values stop changing), `share` (installed files),
`untrusted` (reading user files within limits), `params` (the nodes'
parameter specs: parameters.yaml beside each node). `ros` holds the pieces that need rclpy and
the message packages, and is imported only by the nodes and the live tools.
"""
