"""Interaction-wrench estimation from the gripper's proprioception.

ROS-free core: `analytical` (the compliant gripper's model), `features`, `learned` (learned
and hybrid estimators and their model files), `regressors` (trained regressors as arrays),
`modelcheck` (a model file checked whole at load), `training`, `estimator` (model choice,
sample validation, the tare: offline on a bag, online per sample), `filters` (the outputs'
filters), `contact_forces` (per-finger contact forces for grip control), `limb_pose` (the
forearm in the grasp), `intent` (user-intent metrics). The ROS node is `node`; the gripper's
description and kinematics are `gripper_model`'s.
"""
