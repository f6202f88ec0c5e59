"""Run a node's (or the pipeline's) `main` with time stamps taken inside it, for bench.chain.

    python -m bench.chain_trace OUT_PREFIX EXECUTOR MODULE --ros-args ...

OUT_PREFIX empty: no time stamps. EXECUTOR `events` (the nodes' own) or `single`: a
SingleThreadedExecutor in its place, spun as before by spin_once(timeout_sec=0.1), for the
baseline.

Hooks (installed before the nodes exist, so they work whatever the nodes' code is): the
serial link's read (the CLOCK_REALTIME the read returned), every publish of a contract topic
(before and after), and every subscription callback's entry, each keyed by the message's
header stamp. At exit the events go to OUT_PREFIX.json as {event: [[stamp_ns, time_ns], ...]}.
"""
import atexit
import json
import sys
import threading
import time

from msg_conventions.stamps import stamp_to_ns
from msg_conventions.wire import stamp_of

PUBLISH_EVENTS = {'joint_states': 'js_pub', 'interaction_wrench': 'w_pub', 'twist_cmd': 't_pub'}
CALLBACK_EVENTS = {'joint_states': 'est_cb', 'interaction_wrench': 'ctl_cb'}

events: dict[str, dict[int, int]] = {}
_reading = threading.local()


def _stamp(msg) -> int | None:
    if isinstance(msg, bytes):          # the per-sample topics travel serialised
        return stamp_of(msg)
    header = getattr(msg, 'header', None)
    return None if header is None else stamp_to_ns(header.stamp)


def _record(event: str, stamp, when: int):
    if stamp is not None:
        events.setdefault(event, {}).setdefault(stamp, when)


def install():
    import rclpy.node
    import rclpy.publisher

    from gripper_driver import link

    publish = rclpy.publisher.Publisher.publish

    def traced_publish(self, msg):
        event = PUBLISH_EVENTS.get(self.topic_name.rsplit('/', 1)[-1])
        if event is None:
            return publish(self, msg)
        stamp, start = _stamp(msg), time.time_ns()
        publish(self, msg)
        _record(event + '0', stamp, start)
        _record(event + '1', stamp, time.time_ns())
        if event == 'js_pub':
            _record('read', stamp, getattr(_reading, 'ns', None) or start)

    rclpy.publisher.Publisher.publish = traced_publish

    create_subscription = rclpy.node.Node.create_subscription

    def traced_create_subscription(self, msg_type, topic, callback, *args, **kwargs):
        event = CALLBACK_EVENTS.get(topic.rsplit('/', 1)[-1])
        if event is None:
            return create_subscription(self, msg_type, topic, callback, *args, **kwargs)

        def traced_callback(msg):
            _record(event, _stamp(msg), time.time_ns())
            return callback(msg)
        return create_subscription(self, msg_type, topic, traced_callback, *args, **kwargs)

    rclpy.node.Node.create_subscription = traced_create_subscription

    received = link.SerialLink._received

    def traced_received(self, data, read_ns):
        _reading.ns = time.time_ns()
        received(self, data, read_ns)

    link.SerialLink._received = traced_received


def dump(path: str):
    with open(path, 'w') as out:
        json.dump({name: list(pairs.items()) for name, pairs in events.items()}, out)


def use_single_threaded_executor():
    import rclpy.executors
    import rclpy.experimental
    rclpy.experimental.EventsExecutor = rclpy.executors.SingleThreadedExecutor


def main() -> int:
    out, executor, module = sys.argv[1:4]
    sys.argv = [module, *sys.argv[4:]]
    if executor == 'single':
        use_single_threaded_executor()
    if out:
        install()
        atexit.register(dump, out + '.json')
    node_module = __import__(module, fromlist=['main'])
    return node_module.main()


if __name__ == '__main__':
    sys.exit(main())
