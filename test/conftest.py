"""Test isolation: every run talks DDS on its own domain, on this machine only."""
import os
import random

# Set before anything imports rclpy, and inherited by every node process a test starts.
# Under `pytest -n N` (make test) each worker process gets a domain of its own: the run's
# domain plus 1 + its number, so two workers' nodes never meet.
os.environ.setdefault('ROS_DOMAIN_ID', str(random.Random(os.getpid()).randint(100, 190)))
if os.environ.get('PYTEST_XDIST_WORKER', '').startswith('gw'):
    os.environ['ROS_DOMAIN_ID'] = str(int(os.environ['ROS_DOMAIN_ID']) + 1
                                      + int(os.environ['PYTEST_XDIST_WORKER'][2:]))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
os.environ.setdefault('PYTHONUNBUFFERED', '1')


import pytest  # noqa: E402  (after the environment above, which must come first)
from hypothesis import settings  # noqa: E402

# Fuzz tests are derandomised by default (the same examples on every run, so CI and
# `make test` cannot turn red by chance); `make fuzz` runs them with fresh random examples.
settings.register_profile('derandomized', derandomize=True, database=None)
settings.register_profile('random', derandomize=False)
settings.load_profile(os.environ.get('HYPOTHESIS_PROFILE', 'derandomized'))


@pytest.fixture(scope='module')
def frame_device(tmp_path_factory):
    """The C reference device of phri_frame_v1, compiled with the sanitizers."""
    from phri_live.emulators import build_frame_device
    return build_frame_device(tmp_path_factory.mktemp('phri_frame'), sanitize=True)


def pytest_collection_modifyitems(config, items):
    """Marks the tests that run alone (`-m serial`, test/support/selection.py); under
    `make mutation`, a mutant meets only its module's fast tests (test/support/mutation.py)."""
    from test.support.paths import REPO
    from test.support.selection import SERIAL
    for item in items:
        if item.path.is_relative_to(REPO) and item.path.relative_to(REPO).as_posix() in SERIAL:
            item.add_marker(pytest.mark.serial)
    mutant = os.environ.get('MUTANT_UNDER_TEST', '')
    if '__mutmut_' not in mutant:
        return
    from test.support.mutation import tests_for_mutant
    allowed = tests_for_mutant(mutant)
    keep = [item for item in items if any(item.nodeid.startswith(prefix) for prefix in allowed)]
    config.hook.pytest_deselected(items=[item for item in items if item not in keep])
    items[:] = keep
