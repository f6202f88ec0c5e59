"""Test isolation: every run talks DDS on its own domain, on this machine only."""
import os
import random

# Set before anything imports rclpy, and inherited by every node process a test starts.
os.environ.setdefault('ROS_DOMAIN_ID', str(random.Random(os.getpid()).randint(100, 200)))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
os.environ.setdefault('PYTHONUNBUFFERED', '1')


import pytest  # noqa: E402  (after the environment above, which must come first)


@pytest.fixture(scope='module')
def frame_device(tmp_path_factory):
    """The C reference device of phri_frame_v1, compiled with the sanitizers."""
    from phri_tools.emulators import build_frame_device
    return build_frame_device(tmp_path_factory.mktemp('phri_frame'), sanitize=True)
