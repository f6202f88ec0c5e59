"""Helpers for tests that run real nodes over real DDS: a node process, and an in-test
rclpy node with its own context and executor."""
import os
import signal
import subprocess
import sys
import threading
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor

from test.support.paths import REPO


class NodeProcess:
    """A node started as `python -m MODULE --ros-args ...` in its own process."""

    def __init__(self, module: str, params: dict | None = None, namespace: str = '/gripper',
                 extra_args=(), executable=None, env=None):
        """`python -m module`, or the installed `executable` with `env` (e.g. from colcon)."""
        args = [str(executable)] if executable else [sys.executable, '-m', module]
        args += ['--ros-args', '-r', f'__ns:={namespace}']
        for key, value in (params or {}).items():
            args += ['-p', f'{key}:={value}']
        args += list(extra_args)
        if env is None:
            env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get('PYTHONPATH', '')]))
        self.proc = subprocess.Popen(args, cwd=REPO, env=env, stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True)
        self.output: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self):
        for line in self.proc.stdout:
            self.output.append(line)

    def text(self) -> str:
        return ''.join(self.output)

    def wait_for_output(self, needle: str, timeout: float = 15.0) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if needle in self.text():
                return True
            if self.proc.poll() is not None:
                time.sleep(0.2)
                return needle in self.text()
            time.sleep(0.05)
        return False

    def stop(self, timeout: float = 10.0) -> int:
        """Ctrl-C the node and return its exit code."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._reader.join(timeout=2)
        return self.proc.returncode

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stop()


class TestNode:
    """An rclpy node in the test process, with its own context, spun in a thread."""

    __test__ = False    # a helper, not a pytest test class

    def __init__(self, name: str = 'test_probe', namespace: str = '/gripper'):
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(name, namespace=namespace, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self):
        try:
            self.executor.spin()
        except Exception:  # context shut down under us at close()
            pass

    def wait_until(self, predicate, timeout: float = 10.0, period: float = 0.01) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return True
            time.sleep(period)
        return predicate()

    def wait_matched(self, *endpoints, timeout: float = 15.0) -> bool:
        """Every publisher has a matched subscription and every subscription a matched
        publisher: from then on, with VOLATILE durability, nothing sent between them is lost
        to discovery. (Matching is per endpoint: one direction says nothing of the other.)"""
        def matched(e):
            return (e.get_subscription_count() if hasattr(e, 'get_subscription_count')
                    else e.get_publisher_count()) > 0
        return self.wait_until(lambda: all(matched(e) for e in endpoints), timeout)

    def call(self, client, request, timeout: float = 15.0, attempts: int = 1, come_up: float | None = None):
        """The service's answer to `request`, the service found within `come_up` s (default
        `timeout`). A request sent just after discovery can lose its answer (the server's
        reply writer not yet matched to this client): an idempotent request may be sent
        again, up to `attempts` times within `timeout`."""
        wait = timeout if come_up is None else come_up
        assert client.wait_for_service(timeout_sec=wait), f'{client.srv_name} did not come up'
        for _ in range(attempts):
            future = client.call_async(request)
            if self.wait_until(future.done, timeout / attempts):
                return future.result()
        raise AssertionError(f'{client.srv_name} did not answer')

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
        self._thread.join(timeout=5)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


AUTOMATIC_PARAMETERS = {'use_sim_time', 'start_type_description_service'}
# rclpy's own QoS override parameters (`qos_overrides./gripper/joint_states.publisher.depth`):
# they name the resolved topic, so they depend on the namespace, not on the node's defaults.
QOS_OVERRIDES = 'qos_overrides.'


def node_parameters(tn: TestNode, node: str, timeout: float = 15.0) -> dict:
    """Every parameter a running node declared (but rclpy's own), by its parameter services."""
    from rcl_interfaces.srv import GetParameters, ListParameters
    from rclpy.parameter import parameter_value_to_python

    def call(srv, name, request):
        return tn.call(tn.node.create_client(srv, f'{node}/{name}'), request, timeout, attempts=3)
    listed = call(ListParameters, 'list_parameters', ListParameters.Request()).result.names
    listed = sorted(n for n in set(listed) - AUTOMATIC_PARAMETERS if not n.startswith(QOS_OVERRIDES))
    values = call(GetParameters, 'get_parameters', GetParameters.Request(names=listed)).values
    return {name: parameter_value_to_python(value) for name, value in zip(listed, values)}
