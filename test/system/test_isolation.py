"""Each process that runs tests talks DDS on a domain of its own: under `pytest -n 2` (make
test) the two workers' nodes never meet (test/conftest.py)."""
import os
import subprocess
import sys

from test.support.paths import REPO
from test.support.selection import SERIAL, is_core

PROBE = '''import os
import time

import rclpy


def test_probe():
    worker = os.environ['PYTEST_XDIST_WORKER']
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node(f'probe_{worker}', context=context)
    deadline = time.monotonic() + 3.0
    while time.monotonic() < deadline and f'probe_{worker}' not in node.get_node_names():
        time.sleep(0.05)
    time.sleep(1.0)         # the other worker's node, were it on this domain, is discovered by now
    seen = sorted(n for n in node.get_node_names() if n.startswith('probe_'))
    with open(os.path.join(os.environ['PROBE_OUT'], worker), 'w') as out:
        out.write(f"{os.environ['ROS_DOMAIN_ID']} {' '.join(seen)}")
    node.destroy_node()
    rclpy.shutdown(context=context)
'''


def test_two_workers_run_on_two_domains_and_do_not_see_each_others_nodes(tmp_path):
    (tmp_path / 'conftest.py').write_text('import test.conftest  # noqa: F401  (its environment)\n')
    (tmp_path / 'test_probe.py').write_text(PROBE)
    out = tmp_path / 'out'
    out.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ('ROS_DOMAIN_ID', 'PYTEST_XDIST_WORKER')}
    env.update(PROBE_OUT=str(out), PYTHONPATH=os.pathsep.join([str(REPO), env.get('PYTHONPATH', '')]))
    run = subprocess.run([sys.executable, '-m', 'pytest', '-q', '-p', 'no:cacheprovider', '-n', '2',
                          '--dist', 'each', '--rootdir', str(tmp_path), str(tmp_path)],
                         capture_output=True, text=True, timeout=120, env=env, cwd=tmp_path)
    assert run.returncode == 0, run.stdout + run.stderr
    reports = {f.name: f.read_text().split() for f in out.iterdir()}
    assert sorted(reports) == ['gw0', 'gw1']
    for worker, report in reports.items():
        assert report[1:] == [f'probe_{worker}'], reports     # its own node, not the other's
    domains = {worker: int(report[0]) for worker, report in reports.items()}
    assert domains['gw1'] == domains['gw0'] + 1 and 0 <= domains['gw0'] and domains['gw1'] <= 232


def test_every_file_make_test_runs_alone_exists_and_is_no_core_test():
    for path in SERIAL:
        assert (REPO / path).is_file(), path
        assert not is_core(REPO / path), path        # make check runs core tests on both cores
