"""What the driver, the simulator and the estimator share about a gripper, pure numpy: its
description (`description`: the YAML files of config/grippers, loaded within limits into
validated, typed objects) and its fingers' planar kinematics (`kinematics`)."""
