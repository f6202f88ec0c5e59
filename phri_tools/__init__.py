"""Offline tools, free of ROS (bags go through rosbags only): outputs written whole or not at
all (`atomic`), bags (`bagio`; `salvage` for an MCAP cut short), recordings for training and
their reference wrench (`recordings`, `reference`), `synth` bags, the estimate of a whole bag
(`offline`), cross-validation (`crossval`), metrics and tables, plots, the progress bar, the
recordings' sign conversion (`rep103`), the arm's motion in a recording (`arm_motion`) and
`latency` (which line a twist comes from). The live tools are in `phri_live`."""
