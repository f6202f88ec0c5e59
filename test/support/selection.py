"""Which test files are core tests (`make check`), and which run alone (`make test`'s serial pass).

    .venv/bin/python -m test.support.selection     # the core test files, one a line

A test file is a core test when neither it nor a test.support module it imports (the
imports read from the source, function-level ones too) touches ROS (rclpy, a message
package, `msg_conventions.ros`, a node module, `phri_live`) or starts a process
(`subprocess`, `multiprocessing`, a pseudo-terminal). Derived from the code, so a new test
file is sorted by what it does, never by a list someone forgets to update.
"""
import ast
from functools import cache
from pathlib import Path

from test.support.paths import REPO
from test.system.test_layering import ROS_MODULES

PROCESSES = {'subprocess', 'multiprocessing', 'pty', 'signal'}

# Test files whose assertions hold only on a machine not loaded by a second test process
# beside them: `make test` runs them after the rest, alone (marker `serial`).
SERIAL = {
    'test/controller/test_controller_node.py': 'the input timeout found within a 5 ms tick; the stop ramp',
    'test/controller/test_controller_closed_loop.py': 'the live loop settles within its derived time',
    'test/controller/test_controller_sim_time.py': 'a player\'s /clock against the wall clock',
    'test/system/test_closed_loop_sim.py': 'the closed loop through three processes, in real time',
    'test/system/test_grip_loop_live.py': 'the grip loop live against the simulated forearm, in real time',
    'test/driver/test_driver_link.py': 'the link reconnects within 2 s',
    'test/driver/test_driver_sim.py': 'the sim backend keeps its 100 Hz steps',
    'test/driver/test_driver_node.py': 'every 200 Hz frame on all three topics, through a pty',
    'test/tools/test_record_play.py': 'play keeps the recorded timing; replayed stamps younger than 0.1 s',
    'test/tools/test_demo.py': 'the live demo closes the loop in real time',
    'test/driver/test_driver_frozen.py': 'a frozen sensor reported within its 0.5 s',
    'test/system/test_pipeline.py': 'one twist per sample through the pipeline, in real time',
    'test/view/test_view_node.py': "the view's markers at 10 Hz or more, a watching client's stream without a pause",
    'test/view/test_view_play.py': 'a bag played in real time, drawn within its time',
}


def _imports(path: Path) -> set[str]:
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.add(node.module)
            found.update(f'{node.module}.{alias.name}' for alias in node.names)
    return found


def _live(module: str) -> bool:
    top = module.split('.')[0]
    return (top in ROS_MODULES or top in PROCESSES or top == 'phri_live' or module == 'msg_conventions.ros'
            or module.endswith('.node'))


@cache
def is_core(path: Path) -> bool:
    """True when the test file at `path` (or a test.support module it uses) touches no ROS
    and starts no process."""
    for module in _imports(path):
        if _live(module):
            return False
        if module.startswith('test.support.') and module != 'test.support.selection':
            support = REPO / (module.replace('.', '/') + '.py')
            if support.exists() and not is_core(support):
                return False
    return True


def core_files() -> list[str]:
    return [p.relative_to(REPO).as_posix() for p in sorted((REPO / 'test').rglob('test_*.py')) if is_core(p)]


if __name__ == '__main__':
    print('\n'.join(core_files()))
