"""The live tools and executables, on ROS: the `phri` command line (`cli`), `record` and `play`
of live topics, the bag replay through the estimator node (`replay`, `demo`), the live closed
loop (`live_demo`), the pty device emulators (`emulators`) and `pipeline`, the
`gripper_pipeline` executable. The offline work they call lives in `phri_tools`."""
